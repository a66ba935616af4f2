//! Text forms of an [`Identified`] model: the normalised airframe TOML (the fixed schema,
//! uncertainty included) and the per-axis fit table.
//!
//! Input: [`Identified`]. Output: strings. Contract: the TOML parses back as a [`Template`]
//! with the same values to 6 significant digits.

use super::{Identified, Template};
use crate::airframe::SpecificForceSource;
use std::fmt::Write;

/// A number with 6 significant digits, always valid TOML (`1.0`, `-0.00123`, `1.5e-9`).
fn num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return "0.0".into();
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-4..6).contains(&mag) {
        return format!("{v:.5e}");
    }
    let s = format!("{:.*}", (5 - mag).max(1) as usize, v);
    let s = s.trim_end_matches('0');
    if s.ends_with('.') {
        format!("{s}0")
    } else {
        s.to_string()
    }
}

fn arr(v: &[f64]) -> String {
    format!(
        "[{}]",
        v.iter().map(|x| num(*x)).collect::<Vec<_>>().join(", ")
    )
}

fn mat<const N: usize>(m: &[[f64; N]; 3]) -> String {
    format!(
        "[{}]",
        m.iter().map(|r| arr(r)).collect::<Vec<_>>().join(", ")
    )
}

/// The `[normalised]` section (and `[normalised.sigma]`) of `n`, appended to `o`.
fn normalised_toml(o: &mut String, n: &super::template::Normalised) {
    let _ = writeln!(o, "[normalised]");
    let _ = writeln!(
        o,
        "reference_airspeed_m_s = {}",
        num(n.reference_airspeed_m_s)
    );
    let _ = writeln!(
        o,
        "reference_density_kg_m3 = {}",
        num(n.reference_density_kg_m3)
    );
    let _ = writeln!(
        o,
        "# rows roll, pitch, yaw (body FRD); angular acceleration (rad/s^2) at V0, rho0"
    );
    let _ = writeln!(
        o,
        "rate_damping_per_s = {}   # d(xdot)/dx; scales with rho V",
        mat(&n.rate_damping_per_s)
    );
    let _ = writeln!(
        o,
        "constant_rad_s2 = {}   # scales with rho V^2",
        arr(&n.constant_rad_s2)
    );
    let _ = writeln!(
        o,
        "specific_force_rad_s2_per_m_s2 = {}   # per body (a_y, a_z) m/s^2; not scaled",
        mat(&n.specific_force_rad_s2_per_m_s2)
    );
    if n.specific_force_source == SpecificForceSource::SteadyFlight {
        let _ = writeln!(
            o,
            "specific_force_source = \"steady_flight\"   # (a_y, a_z) from attitude, gyro and airspeed, not the accelerometer"
        );
    }
    if let Some(i) = n.inertia_shape_kg_m2 {
        let _ = writeln!(
            o,
            "inertia_shape_kg_m2 = {}   # [Ixx, Iyy, Izz, Ixz]",
            arr(&i)
        );
    }
    if let Some(s) = &n.sigma {
        let _ = writeln!(
            o,
            "\n[normalised.sigma]   # 1-sigma standard errors, same shapes"
        );
        let _ = writeln!(o, "rate_damping_per_s = {}", mat(&s.rate_damping_per_s));
        let _ = writeln!(o, "constant_rad_s2 = {}", arr(&s.constant_rad_s2));
        let _ = writeln!(
            o,
            "specific_force_rad_s2_per_m_s2 = {}",
            mat(&s.specific_force_rad_s2_per_m_s2)
        );
    }
}

/// The normalised airframe TOML of `t`.
pub fn template_toml(t: &Template) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "name = {:?}\n", t.name);
    normalised_toml(&mut o, &t.normalised);
    for s in &t.surfaces {
        let c = &s.servo;
        let _ = writeln!(o, "\n[[surface]]\nname = {:?}", s.name);
        let _ = writeln!(
            o,
            "accel_rad_s2_per_rad = {}   # at V0, rho0; scales with rho V^2",
            arr(&s.accel_rad_s2_per_rad)
        );
        if let Some(sg) = s.sigma_accel_rad_s2_per_rad {
            let _ = writeln!(o, "sigma_accel_rad_s2_per_rad = {}", arr(&sg));
        }
        let _ = writeln!(
            o,
            "limit_rad = {}\nrate_limit_rad_s = {}\nlag_s = {}\ndelay_s = {}",
            num(s.limit_rad),
            num(s.rate_limit_rad_s),
            num(s.lag_s),
            num(s.delay_s)
        );
        let _ = writeln!(
            o,
            "servo = {{ channel = {}, min_us = {}, trim_us = {}, max_us = {}, max_deflection_rad = {}, reversed = {} }}",
            c.channel, num(c.min_us), num(c.trim_us), num(c.max_us), num(c.max_deflection_rad), c.reversed
        );
    }
    o
}

fn fitted(f: bool) -> &'static str {
    if f {
        "grid fit"
    } else {
        "template"
    }
}

impl Identified {
    /// The identified airframe in the normalised schema, uncertainty included.
    pub fn to_airframe_toml(&self) -> String {
        let mut o = String::new();
        let _ = writeln!(
            o,
            "# identified by mavftc identify; servo delay {} s ({}), lag {} s ({})",
            num(self.delay_s),
            fitted(self.delay_fitted),
            num(self.lag_s),
            fitted(self.lag_fitted)
        );
        for a in &self.axes {
            let _ = writeln!(o, "# {}: held-out residual RMS {:.4} rad/s^2, R^2 {:.3}, NRMSE {:.3} ({} fit / {} held-out samples)", a.axis, a.rms_holdout_rad_s2, a.r2_holdout, a.nrmse_holdout, a.n_fit, a.n_holdout);
            if a.holdout_by_flight.len() > 1 {
                let cells = per_flight(a, "R^2 ");
                let _ = writeln!(o, "#   {} held out per flight: {cells}", a.axis);
            }
        }
        for k in &self.kept {
            let _ = writeln!(o, "# kept from template: {}: {}", k.term, k.reason);
        }
        o + &template_toml(&self.airframe)
    }

    /// The per-axis fit table and the parameter list, for a terminal.
    pub fn table(&self) -> String {
        let mut o = String::new();
        let _ = writeln!(
            o,
            "servo delay {:.3} s ({}), lag {:.3} s ({})",
            self.delay_s,
            fitted(self.delay_fitted),
            self.lag_s,
            fitted(self.lag_fitted)
        );
        let _ = writeln!(
            o,
            "{:<6} {:>6} {:>6} {:>10} {:>10} {:>8} {:>7} {:>9} {:>7}",
            "axis", "n_fit", "n_hold", "rms_fit", "rms_hold", "R2_hold", "NRMSE", "cond", "outl."
        );
        for a in &self.axes {
            let _ = writeln!(
                o,
                "{:<6} {:>6} {:>6} {:>10.4} {:>10.4} {:>8.3} {:>7.3} {:>9.1} {:>7}",
                a.axis,
                a.n_fit,
                a.n_holdout,
                a.rms_fit_rad_s2,
                a.rms_holdout_rad_s2,
                a.r2_holdout,
                a.nrmse_holdout,
                a.condition_number,
                a.outliers
            );
        }
        if self.axes.iter().any(|a| a.holdout_by_flight.len() > 1) {
            let _ = writeln!(
                o,
                "held out, each flight alone (log order): rms_hold rad/s^2 (R2_hold)"
            );
            for a in &self.axes {
                let cells = per_flight(a, "");
                let _ = writeln!(o, "{:<6} {cells}", a.axis);
            }
        }
        let _ = writeln!(
            o,
            "\n{:<6} {:<10} {:>12} {:>11} {:>12}  source",
            "axis", "term", "value", "sigma", "template"
        );
        for p in &self.params {
            let _ = writeln!(
                o,
                "{:<6} {:<10} {:>12.5} {:>11.5} {:>12.5}  {}",
                p.axis,
                p.term,
                p.value,
                p.sigma,
                p.template,
                if p.identified { "fit" } else { "template" }
            );
        }
        for k in &self.kept {
            let _ = writeln!(o, "kept from template: {}: {}", k.term, k.reason);
        }
        o
    }
}

/// One axis's held-out figures per flight: "flight 1 0.0679 (R^2 0.358), flight 2 …" (the R²
/// label `r2_label` may be empty).
fn per_flight(a: &super::AxisFit, r2_label: &str) -> String {
    let cells: Vec<String> = a
        .holdout_by_flight
        .iter()
        .enumerate()
        .map(|(g, h)| {
            format!(
                "flight {} {:.4} ({r2_label}{:.3})",
                g + 1,
                h.rms_holdout_rad_s2,
                h.r2_holdout
            )
        })
        .collect();
    cells.join(", ")
}
