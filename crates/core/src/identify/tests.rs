//! Synthetic-truth tests: a series flown by a known normalised model (seeded inputs and noise)
//! must be recovered within 5 %; a series without surface excitation must be refused.

use super::*;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

const TEMPLATE: &str = r#"
name = "synthetic"
[normalised]
reference_airspeed_m_s = 25.0
reference_density_kg_m3 = 1.225
rate_damping_per_s = [[-8.0, 0.0, 1.5], [0.0, -6.0, 0.0], [-0.5, 0.0, -2.0]]
constant_rad_s2 = [0.2, -0.5, 0.1]
specific_force_rad_s2_per_m_s2 = [[0.3, 0.0], [0.0, 0.15], [-0.4, 0.0]]
inertia_shape_kg_m2 = [1.0, 1.5, 2.2, 0.1]
[[surface]]
name = "aileron"
accel_rad_s2_per_rad = [40.0, 0.0, -3.0]
limit_rad = 0.4
rate_limit_rad_s = 5.0
lag_s = 0.0
servo = { channel = 1, min_us = 1100.0, trim_us = 1500.0, max_us = 1900.0, max_deflection_rad = 0.4, reversed = false }
[[surface]]
name = "elevator"
accel_rad_s2_per_rad = [0.0, -30.0, 0.0]
limit_rad = 0.4
rate_limit_rad_s = 5.0
lag_s = 0.0
servo = { channel = 2, min_us = 1100.0, trim_us = 1500.0, max_us = 1900.0, max_deflection_rad = 0.4, reversed = false }
[[surface]]
name = "rudder"
accel_rad_s2_per_rad = [2.0, 0.0, -15.0]
limit_rad = 0.4
rate_limit_rad_s = 5.0
lag_s = 0.0
servo = { channel = 4, min_us = 1100.0, trim_us = 1500.0, max_us = 1900.0, max_deflection_rad = 0.4, reversed = false }
"#;

fn truth() -> Template {
    Template::from_toml_str(TEMPLATE).unwrap()
}

/// True servo transport delay (s) and lag (s) of [`fly`].
const TRUE_DELAY_S: f64 = 0.04;
const TRUE_LAG_S: f64 = 0.06;

/// Fly `model` for `secs` at 1 kHz with a true servo delay and lag, sampled at 40 Hz.
fn fly(model: &Template, secs: f64, excite: bool, seed: u64) -> Series {
    fly_gusty(model, secs, excite, seed, 0.0)
}

/// As [`fly`], with an unmodelled angular-acceleration disturbance on every axis: uniform in
/// ±`gust_rad_s2`, redrawn every 0.1 s (a stand-in for turbulence the model does not see).
fn fly_gusty(model: &Template, secs: f64, excite: bool, seed: u64, gust_rad_s2: f64) -> Series {
    let mut rng = StdRng::seed_from_u64(seed);
    let (dt, every, tau) = (0.001, 25, TRUE_LAG_S);
    let delay_steps = (TRUE_DELAY_S / dt).round() as usize;
    let mut history: Vec<[f64; 3]> = Vec::new();
    let n = &model.normalised;
    let mut x = Vec3::zeros();
    let (mut cmd, mut act) = ([0.0f64; 3], [0.0f64; 3]);
    let mut next_switch = [0.0f64; 3];
    let mut gust = Vec3::zeros();
    let mut s = Series {
        deflection_rad: vec![Vec::new(); 3],
        ..Series::default()
    };
    let steps = (secs / dt) as usize;
    for k in 0..steps {
        let t = k as f64 * dt;
        for j in 0..3 {
            if excite && t >= next_switch[j] - 1e-9 {
                cmd[j] = rng.gen_range(-0.08..0.08);
                // Switch on the 40 Hz sample grid, as a logged command is seen.
                next_switch[j] = t + 0.025 * rng.gen_range(12..48) as f64;
            }
        }
        if gust_rad_s2 > 0.0 && k % 100 == 0 {
            gust = Vec3::from_fn(|_, _| rng.gen_range(-gust_rad_s2..gust_rad_s2));
        }
        history.push(cmd);
        let late = history[k.saturating_sub(delay_steps)];
        for j in 0..3 {
            act[j] += (1.0 - (-dt / tau).exp()) * (late[j] - act[j]);
        }
        let v = 25.0 + 4.0 * (0.05 * t).sin();
        let rho = 1.2;
        let (s1, s2) = (rho * v / (1.225 * 25.0), rho * v * v / (1.225 * 625.0));
        let f = Vec3::new(
            0.0,
            1.0 * (0.7 * t).sin() + 0.5 * (2.3 * t).cos(),
            -9.8 + 2.0 * (0.4 * t).sin() + (1.9 * t).cos(),
        );
        let mut xd = model.gyro_accel(&x) + gust;
        for i in 0..3 {
            let d: f64 = (0..3).map(|j| n.rate_damping_per_s[i][j] * x[j]).sum();
            let b: f64 = (0..3)
                .map(|j| model.surfaces[j].accel_rad_s2_per_rad[i] * act[j])
                .sum();
            let kk = n.specific_force_rad_s2_per_m_s2[i];
            xd[i] += s2 * (n.constant_rad_s2[i] + b) + s1 * d + kk[0] * f[1] + kk[1] * f[2];
        }
        if k % every == 0 {
            s.time_s.push(t);
            s.gyro_rad_s
                .push(x + Vec3::from_fn(|_, _| rng.gen_range(-0.002..0.002)));
            for j in 0..3 {
                s.deflection_rad[j].push(cmd[j]);
            }
            s.airspeed_m_s.push(v + rng.gen_range(-0.2..0.2));
            s.density_kg_m3.push(rho);
            s.specific_force_m_s2
                .push(f + Vec3::from_fn(|_, _| rng.gen_range(-0.05..0.05)));
            s.valid.push(true);
        }
        x += xd * dt;
    }
    s
}

fn within(got: f64, want: f64, what: &str) {
    let tol = 0.05 * want.abs().max(0.5);
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got}, want {want} ± {tol}"
    );
}

#[test]
fn recovers_a_known_model_within_5_percent() {
    let model = truth();
    let series = fly(&model, 240.0, true, 7);
    let mut tpl = model.clone();
    // Start from a wrong template: the fit must not lean on it.
    for s in &mut tpl.surfaces {
        s.accel_rad_s2_per_rad.iter_mut().for_each(|v| *v *= 0.7);
    }
    tpl.normalised.rate_damping_per_s[0][0] = -4.0;
    let id = fit(&series, &tpl, &Options::default()).unwrap();
    eprintln!("{}", id.table());
    assert!(id.kept.is_empty(), "{:?}", id.kept);
    assert!((id.lag_s - TRUE_LAG_S).abs() < 0.021, "lag {}", id.lag_s);
    assert!(
        (id.delay_s - TRUE_DELAY_S).abs() < 0.011,
        "delay {}",
        id.delay_s
    );
    assert!(id.airframe.surfaces.iter().all(|s| s.delay_s == id.delay_s));
    let got = &id.airframe;
    for i in 0..3 {
        for j in 0..3 {
            within(
                got.surfaces[j].accel_rad_s2_per_rad[i],
                model.surfaces[j].accel_rad_s2_per_rad[i],
                &format!("B[{i}][{j}]"),
            );
            within(
                got.normalised.rate_damping_per_s[i][j],
                model.normalised.rate_damping_per_s[i][j],
                &format!("D[{i}][{j}]"),
            );
        }
        within(
            got.normalised.constant_rad_s2[i],
            model.normalised.constant_rad_s2[i],
            &format!("c0[{i}]"),
        );
        assert!(id.axes[i].r2_holdout > 0.9, "{:?}", id.axes[i]);
    }
    // The written file reads back as a template with the same values.
    let back = Template::from_toml_str(&id.to_airframe_toml()).unwrap();
    within(
        back.surfaces[0].accel_rad_s2_per_rad[0],
        got.surfaces[0].accel_rad_s2_per_rad[0],
        "round trip",
    );
    assert!(
        back.normalised.sigma.is_some() && back.surfaces[2].sigma_accel_rad_s2_per_rad.is_some()
    );
}

#[test]
fn a_log_without_surface_excitation_is_refused_naming_axis_and_manoeuvre() {
    let model = truth();
    let series = fly(&model, 120.0, false, 3);
    let err = fit(&series, &model, &Options::default()).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, IdentifyError::NotExcited(_)), "{msg}");
    assert!(
        msg.contains("roll: aileron not excited") && msg.contains("fly aileron doublets"),
        "{msg}"
    );
    assert!(
        msg.contains("pitch: elevator not excited") && msg.contains("yaw: rudder not excited"),
        "{msg}"
    );
}

#[test]
fn collinear_surfaces_keep_the_weaker_from_the_template() {
    let model = truth();
    let mut series = fly(&model, 200.0, true, 11);
    // A mix like ArduPlane's KFF_RDDRMIX: the rudder command is half the aileron's.
    series.deflection_rad[2] = series.deflection_rad[0].iter().map(|a| 0.5 * a).collect();
    let id = fit(&series, &model, &Options::default()).unwrap();
    assert!(
        id.kept
            .iter()
            .any(|k| k.term == "rudder" && k.reason.contains("collinear with aileron")),
        "{:?}",
        id.kept
    );
}

#[test]
fn params_reject_an_empty_lag_grid() {
    let p = IdentifyParams {
        lag_grid_max_s: 0.0,
        ..IdentifyParams::default()
    };
    assert!(p.validate().is_err());
    assert_eq!(IdentifyParams::default().lag_grid_s(0.1).len(), 21);
}

#[test]
fn two_flights_identify_a_column_that_one_of_them_leaves_collinear() {
    let model = truth();
    // Flight 1 mixes the rudder with the aileron (collinear alone); flight 2 moves it freely.
    let mut mixed = fly(&model, 150.0, true, 21);
    mixed.deflection_rad[2] = mixed.deflection_rad[0].iter().map(|a| 0.5 * a).collect();
    let alone = fit(&mixed, &model, &Options::default()).unwrap();
    assert!(
        alone.kept.iter().any(|k| k.term == "rudder"),
        "{:?}",
        alone.kept
    );
    let free = fly(&model, 150.0, true, 22);
    let both = fit_flights(&[mixed, free], &model, &Options::default()).unwrap();
    assert!(both.kept.is_empty(), "{:?}", both.kept);
    for i in 0..3 {
        within(
            both.airframe.surfaces[2].accel_rad_s2_per_rad[i],
            model.surfaces[2].accel_rad_s2_per_rad[i],
            &format!("rudder B[{i}]"),
        );
    }
    assert_eq!(both.axes[0].n_fit + both.axes[0].n_holdout, {
        let n = |s: &Identified| s.axes[0].n_fit + s.axes[0].n_holdout;
        n(&alone) + n(&fit(&fly(&model, 150.0, true, 22), &model, &Options::default()).unwrap())
    });
}

#[test]
fn a_turbulent_flight_is_weighted_below_a_calm_one() {
    let model = truth();
    let calm = fly(&model, 120.0, true, 31);
    let rough = fly_gusty(&model, 120.0, true, 32, 3.0);
    let both = fit_flights(&[calm.clone(), rough.clone()], &model, &Options::default()).unwrap();
    let calm_only = fit(&calm, &model, &Options::default()).unwrap();
    let rough_only = fit(&rough, &model, &Options::default()).unwrap();
    let sigma = |id: &Identified| id.airframe.surfaces[0].sigma_accel_rad_s2_per_rad.unwrap()[0];
    // Weighted by each flight's own residual scale, the pair is at least as precise as the calm
    // flight alone (within 10 %: the rough flight adds little but must not spoil it) and far more
    // precise than the rough one alone; the estimate stays within 5 % of the truth.
    assert!(
        sigma(&both) <= 1.1 * sigma(&calm_only),
        "{} vs {}",
        sigma(&both),
        sigma(&calm_only)
    );
    assert!(sigma(&both) < 0.5 * sigma(&rough_only));
    within(
        both.airframe.surfaces[0].accel_rad_s2_per_rad[0],
        model.surfaces[0].accel_rad_s2_per_rad[0],
        "aileron B[0]",
    );
}

#[test]
fn no_flight_is_an_error() {
    assert!(matches!(
        fit_flights(&[], &truth(), &Options::default()),
        Err(IdentifyError::Series(_))
    ));
}
