//! Identification on the built-in SITL with known truth (`mavftc_core::identify` on a flight
//! of `mavftc_sitl::Simulator`, the physics `mavftc sitl` flies).
//!
//! The truth is the seed-000 airframe file `sitl/airframes/cao2019.toml`, whose normalised
//! form (`Airframe::to_normalised`: I⁻¹ q̄ S [b C_l, c C_m, b C_n] per unit deflection, the
//! rate damping I⁻¹ q̄ S [b, c, b]·C_·p,q,r·(b or c)/2V, at V = 10 m/s, ρ = 1.29 kg/m³) is what
//! the fit must recover. The flight is open loop: each of the five surfaces (left and right
//! aileron, left and right elevator, rudder) flies its own doublets, with independent random
//! amplitudes, lengths and gaps, so no two surface columns are collinear in the data even
//! where the allocation of a closed-loop flight would move them together (the paired surfaces
//! of this airframe are always moved as pairs by the FTC's allocation, which is why a
//! closed-loop flight cannot separate them). The SITL's real actuators (20 ms lag, 300 °/s
//! rate limit) and gyro noise (0.003 rad/s) are on. Doublet amplitudes are 0.05-0.15 rad, so
//! a reversal of up to 0.3 rad is rate-limited for up to 57 ms, which the identified servo
//! model (a delay and a first-order lag) does not describe; it costs little (with the gyro
//! noise off, every figure is within 0.35 %: the damping's 1-4 % shortfall is the noise in
//! its regressor, errors in variables). Sampled at 50 Hz, a tlog's rate. Seeded: the same
//! figures every run.

use mavftc::airframe::Airframe;
use mavftc::identify::{fit, IdentifyError, Options, Series, Template};
use mavftc::sitl::sim::{SimConfig, Simulator};
use mavftc::sitl::{SurfaceVec, Vec3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

const SIM_DT_S: f64 = 0.002;

/// A figure's variant from the environment (the README's other seeds and the noise-free
/// run): `MAVFTC_IDENTIFY_SITL_SEED`, `MAVFTC_IDENTIFY_SITL_NOISE` (rad/s); unset = the test's.
fn env_f64(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}
/// Log sample period (s): 50 Hz.
const LOG_EVERY: usize = 10;

fn truth() -> (Airframe, Template) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/sitl/airframes/cao2019.toml");
    let af = Airframe::load(std::path::Path::new(path)).expect("cao2019.toml");
    let text = toml::to_string(&af.to_normalised().expect("dimensional")).expect("toml");
    (
        af,
        Template::from_toml_str(&text).expect("normalised template"),
    )
}

/// One surface's doublet schedule: (start s, half-period s, amplitude rad), non-overlapping.
fn doublets(rng: &mut StdRng, secs: f64) -> Vec<(f64, f64, f64)> {
    let mut out = Vec::new();
    let mut t = rng.gen_range(0.5..2.0);
    while t < secs - 3.0 {
        let half = rng.gen_range(0.25..0.9);
        let amp = rng.gen_range(0.05..0.15) * if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
        out.push((t, half, amp));
        t += 2.0 * half + rng.gen_range(0.3..2.5);
    }
    out
}

fn doublet_value(sched: &[(f64, f64, f64)], t: f64) -> f64 {
    for &(t0, half, amp) in sched {
        if t >= t0 && t < t0 + half {
            return amp;
        }
        if t >= t0 + half && t < t0 + 2.0 * half {
            return -amp;
        }
    }
    0.0
}

/// Fly `secs` open loop; `excite` false holds every surface at trim (0 rad).
fn fly(af: &Airframe, secs: f64, excite: bool, seed: u64) -> Series {
    let cfg = SimConfig {
        gyro_noise_std_rad_s: env_f64("MAVFTC_IDENTIFY_SITL_NOISE", 0.003),
        seed,
        ..SimConfig::default()
    };
    let mut sim = Simulator::new(af, &cfg);
    let n_s = af.surfaces.len();
    let mut rng = StdRng::seed_from_u64(seed);
    let plan: Vec<_> = (0..n_s).map(|_| doublets(&mut rng, secs)).collect();
    let flight = af.flight.as_ref().expect("[flight]");
    let (v, rho) = (flight.airspeed_m_s, flight.air_density_kg_m3);
    let mut s = Series {
        deflection_rad: vec![Vec::new(); n_s],
        ..Series::default()
    };
    let steps = (secs / SIM_DT_S) as usize;
    let mut cmd = SurfaceVec::zeros();
    for k in 0..steps {
        let t = k as f64 * SIM_DT_S;
        if k % LOG_EVERY == 0 {
            // A logged sample: the gyro as measured now, the command being sent now (held
            // over the next log period, as an autopilot's servo output is).
            for j in 0..n_s {
                cmd[j] = if excite {
                    doublet_value(&plan[j], t)
                } else {
                    0.0
                };
            }
            let st = sim.state();
            s.time_s.push(t);
            s.gyro_rad_s.push(st.gyro_rad_s);
            for j in 0..n_s {
                s.deflection_rad[j].push(cmd[j]);
            }
            s.airspeed_m_s.push(v);
            s.density_kg_m3.push(rho);
            s.specific_force_m_s2.push(st.accel_m_s2);
            s.valid.push(true);
        }
        sim.step(&cmd, SIM_DT_S);
    }
    s
}

#[test]
fn a_doublet_rich_sitl_flight_recovers_the_airframe_within_5_percent() {
    let (af, tpl) = truth();
    let seed = env_f64("MAVFTC_IDENTIFY_SITL_SEED", 20261222.0) as u64;
    let series = fly(&af, 300.0, true, seed);
    // Start from a wrong template (every control derivative 30 % low, damping halved): the fit
    // must not lean on it.
    let mut start = tpl.clone();
    for s in &mut start.surfaces {
        s.accel_rad_s2_per_rad.iter_mut().for_each(|v| *v *= 0.7);
    }
    for i in 0..3 {
        start.normalised.rate_damping_per_s[i][i] *= 0.5;
    }
    let id = fit(&series, &start, &Options::default()).expect("excited flight");
    eprintln!("{}", id.table());
    // The SITL's accelerometer reads a_z ≈ −g − V q in level flight (the kinematics of a
    // pitching aircraft at constant airspeed), so a_z is collinear with the pitch rate and its
    // term is kept from the template, where it is 0 as in the truth; nothing else is kept.
    assert!(
        id.kept.iter().all(|k| k.term == "a_z"),
        "terms kept from the template: {:?}",
        id.kept
    );
    let got = &id.airframe;
    for (j, (g, w)) in got.surfaces.iter().zip(&tpl.surfaces).enumerate() {
        let (g, w) = (
            Vec3::from(g.accel_rad_s2_per_rad),
            Vec3::from(w.accel_rad_s2_per_rad),
        );
        let err = (g - w).norm() / w.norm();
        eprintln!(
            "surface {j} {}: truth {w:?} identified {g:?}, error {:.2} %",
            tpl.surfaces[j].name,
            100.0 * err
        );
        // The column as a vector within 5 % of its length, and its largest entry (the axis the
        // surface is for) within 5 % of itself.
        assert!(
            err <= 0.05,
            "surface {}: column error {:.3}",
            tpl.surfaces[j].name,
            err
        );
        let main = w.iamax();
        let rel = (g[main] - w[main]).abs() / w[main].abs();
        assert!(
            rel <= 0.05,
            "surface {} axis {main}: {} vs {}",
            tpl.surfaces[j].name,
            g[main],
            w[main]
        );
    }
    let (dg, dw) = (
        &got.normalised.rate_damping_per_s,
        &tpl.normalised.rate_damping_per_s,
    );
    for i in 0..3 {
        let rel = (dg[i][i] - dw[i][i]).abs() / dw[i][i].abs();
        eprintln!(
            "damping D[{i}][{i}]: truth {:.4} identified {:.4}, error {:.2} %",
            dw[i][i],
            dg[i][i],
            100.0 * rel
        );
        assert!(
            rel <= 0.05,
            "damping D[{i}][{i}]: {} vs {}",
            dg[i][i],
            dw[i][i]
        );
        assert!(id.axes[i].r2_holdout > 0.9, "{:?}", id.axes[i]);
    }
    // The servo: the SITL's 20 ms lag (no transport delay beyond the log's sample-and-hold).
    assert!((0.01..=0.035).contains(&id.lag_s), "lag {}", id.lag_s);
}

#[test]
fn a_sitl_flight_without_excitation_is_refused_naming_the_axes_and_the_manoeuvre() {
    let (af, tpl) = truth();
    let series = fly(&af, 120.0, false, 7);
    let err = fit(&series, &tpl, &Options::default()).unwrap_err();
    let msg = err.to_string();
    eprintln!("{msg}");
    assert!(matches!(err, IdentifyError::NotExcited(_)), "{msg}");
    for axis in ["roll", "pitch", "yaw"] {
        assert!(
            msg.contains(&format!("{axis}: ")) && msg.contains("not excited"),
            "{msg}"
        );
    }
    assert!(msg.contains("doublets"), "{msg}");
}
