//! The arena is deterministic: the same suite and seeds give an identical CSV for any number
//! of worker threads; and a tiny suite produces sane figures.

use mavftc::arena::suite::Suite;
use mavftc::arena::{aggregate, csv, run_all, BenchSetup, Method};

const TINY: &str = r#"
name = "tiny"
dt_s = 0.002
fault_duration_s = 3.5
nominal_duration_s = 4.0
nominal_runs = 2
seeds = [5]
onset_s = [2.5]
sigma_rad_s2 = [0.1]
gyro_noise_rad_s = [0.002]
mismatch = [0.0, 0.2]
attitude_input = true

[[fault]]
kind = "hard_over"
magnitudes = [1.0]
elements = [2, 4]

[[fault]]
kind = "gyro_bias"
magnitudes = [0.1]
elements = [1]
"#;

#[test]
fn csv_is_identical_for_any_jobs() {
    let suite = Suite::from_toml_str(TINY, "tiny").unwrap();
    let sc = suite.scenarios();
    let setup = BenchSetup::default();
    let methods = [Method::Rbf, Method::HighGain, Method::Px4];
    let one = csv(&run_all(&setup, &suite, &sc, &methods, 1, false).unwrap());
    let three = csv(&run_all(&setup, &suite, &sc, &methods, 3, false).unwrap());
    assert_eq!(one, three);
    assert_eq!(one.lines().count(), 1 + sc.len() * methods.len());
}

#[test]
fn tiny_suite_detects_the_hard_overs() {
    let suite = Suite::from_toml_str(TINY, "tiny").unwrap();
    let sc = suite.scenarios();
    let rows = run_all(
        &BenchSetup::default(),
        &suite,
        &sc,
        &[Method::Rbf],
        2,
        false,
    )
    .unwrap();
    let a = aggregate(&rows, Method::Rbf);
    eprintln!("{a:?}");
    assert_eq!(a["missed_rate_hard_over"], 0.0);
    assert!(a["detect_median_ms_hard_over"] < 250.0);
    assert_eq!(a["isolation_accuracy_hard_over"], 1.0);
}
