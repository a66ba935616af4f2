//! The post-mortem of one run (`mavftc bench --trace RUN`): every step of one run flown by
//! one method, as CSV.
//!
//! Input: the setup, the suite, one of its scenarios and a method. Output: the CSV text (one
//! row per step, SI units, body FRD), or the error of a flight that cannot be flown.

use crate::flight::FlightError;
use crate::method::{BenchSetup, Method};
use crate::runner::fly_scenario;
use crate::suite::{Scenario, Suite};
use std::fmt::Write as _;

/// Every step of one run flown by one method, as CSV (SI units, body FRD): true rates, f̂, the
/// true lumped term (plant minus model), the fault's own part, the diagnoser's statistic and
/// threshold (`f_norm` > `threshold` is above; for the residual detector ‖f̂_lp‖ and
/// ‖f̂_lp‖ − residual + σ + margin), attitude errors and the surface positions.
pub fn trace_csv(
    setup: &BenchSetup,
    suite: &Suite,
    s: &Scenario,
    m: Method,
) -> Result<String, FlightError> {
    let mut tr = Vec::new();
    fly_scenario(setup, suite, s, m.loop_kind(), Some(&mut tr))?;
    let mut out = String::from(
        "t_s,p_rad_s,q_rad_s,r_rad_s,fhat_p,fhat_q,fhat_r,lumped_p,lumped_q,lumped_r,\
         ftrue_p,ftrue_q,ftrue_r,f_norm,threshold,detected,err_roll_rad,err_pitch_rad,err_yaw_rad",
    );
    for j in 0..setup.airframe.surfaces.len() {
        let _ = write!(out, ",u{j}_rad");
    }
    out.push('\n');
    for r in &tr {
        let _ = write!(
            out,
            "{:.4},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.t_s,
            r.rates[0],
            r.rates[1],
            r.rates[2],
            r.f_hat[0],
            r.f_hat[1],
            r.f_hat[2],
            r.lumped_true[0],
            r.lumped_true[1],
            r.lumped_true[2],
            r.f_true[0],
            r.f_true[1],
            r.f_true[2],
            r.residual,
            r.threshold,
            u8::from(r.detected),
            r.euler_err[0],
            r.euler_err[1],
            r.euler_err[2]
        );
        for j in 0..setup.airframe.surfaces.len() {
            let _ = write!(out, ",{}", r.surfaces[j]);
        }
        out.push('\n');
    }
    Ok(out)
}
