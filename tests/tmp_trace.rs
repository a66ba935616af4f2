use mavftc::arena::flight::{fly, FlightSpec, LoopKind};
use mavftc::config::Config;
use mavftc::diagnose::DiagnosisParams;
use mavftc::estimate::highgain::HighGainParams;
use mavftc::model::Mismatch;
use mavftc::sitl::Airframe;
#[test]
fn trace() {
    let af = Airframe::cao2019();
    let mut cfg = Config::default();
    if let Ok(g) = std::env::var("GAMMA") {
        cfg.observer.gamma = g.parse().unwrap();
    }
    let s = FlightSpec {
        dt_s: 1e-3,
        duration_s: 10.0,
        seed: 11,
        sigma_rad_s2: 0.1,
        gyro_noise_rad_s: std::env::var("NOISE")
            .map(|v| v.parse().unwrap())
            .unwrap_or(0.002),
        mismatch: Mismatch::default(),
        fault: None,
        attitude_input: true,
    };
    let mut tr = Vec::new();
    fly(
        &af,
        &cfg,
        &DiagnosisParams::default(),
        &HighGainParams::default(),
        &s,
        LoopKind::Rbf,
        Some(&mut tr),
    );
    for r in tr.iter().skip(5000).step_by(2).take(40) {
        eprintln!(
            "{:.3} fhat {:.3} {:.3} {:.3} res {:.3} thr {:.3} {}",
            r.t_s, r.f_hat[0], r.f_hat[1], r.f_hat[2], r.residual, r.threshold, r.detected
        );
    }
    let mx = tr
        .iter()
        .filter(|r| r.t_s > 1.0)
        .map(|r| r.residual - r.threshold)
        .fold(f64::NEG_INFINITY, f64::max);
    let fmax = tr
        .iter()
        .filter(|r| r.t_s > 1.0)
        .map(|r| r.f_hat.norm())
        .fold(0.0, f64::max);
    let (i, _) = tr
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.f_hat.norm().partial_cmp(&b.1.f_hat.norm()).unwrap())
        .unwrap();
    for r in tr[i.saturating_sub(300)..(i + 50).min(tr.len())]
        .iter()
        .step_by(10)
    {
        eprintln!(
            "M {:.3} fhat {:.3} {:.3} {:.3} ftrue {:.3} res {:.3} att {:.3}",
            r.t_s,
            r.f_hat[0],
            r.f_hat[1],
            r.f_hat[2],
            r.f_true.norm(),
            r.residual,
            r.euler_err.norm()
        );
    }
    eprintln!("max (res - thr) after 1 s: {mx:.3}; max |fhat| {fmax:.3}");
}
