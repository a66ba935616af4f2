//! `mavftc reproduce cao2019` end to end: JSON contract, determinism, the targets.

mod common;

use common::{fresh_path, mavftc};

fn tmp(name: &str) -> std::path::PathBuf {
    fresh_path(&format!("test-{name}"))
}

fn run_json(args: &[&str], out: &std::path::Path) -> serde_json::Value {
    let o = mavftc()
        .args(["reproduce", "cao2019", "--json", "--out"])
        .arg(out)
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = String::from_utf8(o.stdout).unwrap();
    assert_eq!(
        text.trim().lines().count(),
        1,
        "exactly one JSON line: {text}"
    );
    serde_json::from_str(text.trim()).unwrap()
}

fn arr(v: &serde_json::Value, k: &str) -> Vec<f64> {
    v[k].as_array()
        .unwrap_or_else(|| panic!("{k} missing"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn ideal_reproduction_meets_targets_and_has_every_key() {
    let out = tmp("ideal");
    let j = run_json(&[], &out);
    for k in [
        "fault_rmse",
        "track_rmse_ftc",
        "track_rmse_contrast",
        "attitude_rmse_ftc",
        "attitude_rmse_contrast",
        "max_surface_deflection_rad",
        "saturated_fraction",
        "wall_time_s",
        "steps",
    ] {
        assert!(!j[k].is_null(), "missing {k}");
    }
    let f = arr(&j, "fault_rmse");
    let tf = arr(&j, "track_rmse_ftc");
    let tc = arr(&j, "track_rmse_contrast");
    for i in 0..3 {
        assert!(f[i] <= 0.15, "fault RMSE axis {i}: {}", f[i]);
        assert!(tc[i] / tf[i] >= 5.0, "ratio axis {i}: {}", tc[i] / tf[i]);
    }
    for f in [
        "signals.csv",
        "fig2_fault_estimate.svg",
        "fig3_attitude_tracking.svg",
        "fig4_surface_deflections.svg",
        "summary.json",
    ] {
        assert!(out.join(f).exists(), "{f} not written");
    }
}

#[test]
fn real_limits_ftc_not_worse_than_contrast() {
    let out = tmp("real");
    let j = run_json(&["--limits", "real"], &out);
    let tf = arr(&j, "track_rmse_ftc");
    let tc = arr(&j, "track_rmse_contrast");
    for i in 0..3 {
        assert!(
            tf[i] <= tc[i],
            "axis {i}: FTC {} > contrast {}",
            tf[i],
            tc[i]
        );
    }
    assert!(j["saturated_fraction"].as_f64().unwrap() > 0.0);
}

#[test]
fn same_seed_same_csv_other_seed_other_disturbance() {
    let (a, b, c) = (tmp("s1a"), tmp("s1b"), tmp("s2"));
    run_json(&["--seed", "7", "--duration", "4"], &a);
    run_json(&["--seed", "7", "--duration", "4"], &b);
    run_json(&["--seed", "8", "--duration", "4"], &c);
    let ra = std::fs::read(a.join("signals.csv")).unwrap();
    assert_eq!(ra, std::fs::read(b.join("signals.csv")).unwrap());
    assert_ne!(ra, std::fs::read(c.join("signals.csv")).unwrap());
}

fn refused(args: &[&str], file_text: Option<(&str, String)>, expect: &[&str]) {
    let dir = tmp("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let mut cmd = mavftc();
    cmd.args(["reproduce", "cao2019", "--duration", "3", "--out"])
        .arg(dir.join("o"))
        .args(args);
    if let Some((flag, text)) = file_text {
        let f = dir.join("input.toml");
        std::fs::write(&f, text).unwrap();
        cmd.arg(flag).arg(&f);
    }
    let o = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for e in expect {
        assert!(err.contains(e), "expected `{e}` in: {err}");
    }
}

#[test]
fn bad_airframes_and_parameters_are_refused_naming_key_and_file() {
    let af = mavftc::sitl::airframe::CAO2019_TOML;
    refused(
        &[],
        Some(("--airframe", af.replace("izz_kg_m2 = 11.3", ""))),
        &["izz_kg_m2", "input.toml"],
    );
    refused(
        &[],
        Some((
            "--airframe",
            af.replace("ixx_kg_m2 = 2.56", "ixx_kg_m2 = -1.0"),
        )),
        &["mass.ixx_kg_m2", "input.toml"],
    );
    refused(
        &[],
        Some((
            "--airframe",
            af.replace("ixz_kg_m2 = 0.5", "ixz_kg_m2 = 6.0"),
        )),
        &["mass.ixz_kg_m2", "invertible"],
    );
    refused(
        &[],
        Some(("--airframe", af.replace("cl_p = -0.19", "cl_p = nan"))),
        &["aero.cl_p", "finite"],
    );
    let cfg = mavftc::config::Config::default_toml();
    refused(
        &[],
        Some((
            "--config",
            cfg.replace("width_rad_s = 1.0", "width_rad_s = -0.5"),
        )),
        &["observer.width_rad_s", "input.toml"],
    );
    refused(
        &[],
        Some(("--config", cfg.replace("lambda1 = 5.0", ""))),
        &["lambda1", "input.toml"],
    );
    refused(&["--set", "observer.gamma=nan"], None, &["observer.gamma"]);
}
