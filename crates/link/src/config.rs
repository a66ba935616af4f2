//! Parameters: every tunable with its name, unit, range, default and a doc line.
//!
//! A parameter file is TOML with one table per section (`[observer]`, `[ftc]`, ...). It must
//! name every key (write one with `mavftc config --print-default`); unknown keys, missing
//! keys, values out of range and NaN are refused with an error naming the key and the file.
//! Any key can be overridden on the command line with `--set section.key=value` (TOML value
//! syntax). Validation happens once, at start-up, before anything runs.

use mavftc_core::p;
pub use mavftc_core::params::{AllocatorKind, FtcParams, ParamSpec, RbfParams};
use mavftc_core::Mat3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Every parameter: this file's and the diagnosis section's.
pub fn all_params() -> impl Iterator<Item = &'static ParamSpec> {
    PARAMS
        .iter()
        .chain(mavftc_core::diagnose::params::DIAG_PARAMS.iter())
        .chain(mavftc_core::estimate::highgain::HIGHGAIN_PARAMS.iter())
}

/// The parameters of this file's sections (the default value is taken from [`Config::default`]).
pub const PARAMS: &[ParamSpec] = &[
    p!("observer.grid_per_axis", "-", 1, 7, "RBF centres per residual axis; N = grid³ nodes (paper: not given)"),
    p!("observer.centre_span_rad_s", "rad/s", 0.0, 100.0, "RBF centres span [-span, span] on each residual axis"),
    p!("observer.width_rad_s", "rad/s", 1e-6, 1e3, "RBF width ζ (same for every node); must be > 0"),
    p!("observer.gamma", "-", 1e-9, 1e6, "RBF weight adaptation gain γ (paper: 0.01)"),
    p!("observer.weight_bound", "-", 1e-6, 1e9, "projection bound M_w on ‖Ŵ‖_F (M_w ≥ ‖Ŵ(0)‖ = 0)"),
    p!("observer.p_matrix", "-", -1e6, 1e6, "Lyapunov matrix P (symmetric positive definite; paper values)"),
    p!("observer.q_lyapunov", "-", -1e6, 1e6, "Lyapunov matrix Qₗ (symmetric positive definite; default 100 P, paper: [[300,20,10],[20,60,0],[10,0,300]])"),
    p!("ftc.lambda1", "1/s", 0.0, 1e4, "proportional gain λ1 of the tracking error (eq. 23; paper 5)"),
    p!("ftc.lambda2", "1/s²", 0.0, 1e6, "integral gain λ2 of the tracking error (eq. 23; paper 5)"),
    p!("ftc.k", "-", 1e-3, 1e3, "robustness level k of u_rc = (k²+1)/(2k²) s̄ (eq. 25; paper 0.5)"),
    p!("ftc.anti_windup", "bool", 0, 1, "freeze the error integrators of an axis while its demand is not attainable"),
    p!("companion.system_id", "-", 0, 255, "our MAVLink system id; 0 = use the autopilot's (the usual companion convention)"),
    p!("companion.component_id", "-", 1, 255, "our MAVLink component id (191 = MAV_COMP_ID_ONBOARD_COMPUTER)"),
    p!("companion.stream_rate_hz", "Hz", 1, 1000, "rate asked of the autopilot for HIGHRES_IMU, ATTITUDE, SERVO_OUTPUT_RAW, ATTITUDE_TARGET"),
    p!("companion.status_rate_hz", "Hz", 0.1, 100, "rate of FTC_* and NAMED_VALUE_FLOAT reports"),
    p!("companion.stale_timeout_s", "s", 0.01, 10, "no fresh gyro for this long: stop sending setpoints, report TELEMETRY_LOSS"),
    p!("companion.poll_window_us", "µs", 0, 1000, "UDP, rates/attitude modes: poll the socket from this long before the next expected gyro datagram (rate learnt from the arrivals of those that produced a setpoint) until this long after it, instead of sleeping in the kernel (0 = never poll); cuts the wake-up latency, costs about 2 × window × gyro rate of one core"),
    p!("companion.gap_reset_s", "s", 0.001, 10, "a gap between gyro samples longer than this resets the observers' integrators"),
    p!("companion.loop_gamma", "-", 1e-6, 1e3, "adaptation gain γ of the rate-loop observer (f̂_cl); small, because a fast f̂_cl closes an algebraic loop through the unmodelled inner-loop lag"),
    p!("companion.warmup_s", "s", 0, 60, "after start or an estimator reset, diagnosis waits this long for the observers to converge"),
    p!("companion.rate_loop_tau_s", "s", 0.005, 5, "time constant τ of the autopilot's closed rate loop model ẋ = (x_sp − x)/τ + f"),
    p!("companion.max_rate_rad_s", "rad/s", 0.1, 20, "limit on each axis of the corrected rate setpoint sent"),
    p!("companion.attitude_lead_s", "s", 0.01, 2, "attitude mode: the target is the attitude reached after this time at the corrected rates"),
    p!("companion.reference", "-", 0, 1, "rates/attitude reference: \"script\" (seed-000 §5 profile scaled by reference_scale) or \"hold\" (attitude at engagement)"),
    p!("companion.reference_scale", "-", 0, 1, "scale on the scripted seed-000 §5 attitude profile (1 = the paper's)"),
    p!("companion.reference_from_boot", "bool", 0, 1, "scripted reference time counts from the autopilot's boot (true) or from engagement (false)"),
    p!("companion.engage", "bool", 0, 1, "rates/attitude: after 0.5 s of setpoints, ask the autopilot for OFFBOARD (PX4 main mode 6, mavftc SITL mode 1); never for ArduPilot"),
    p!("companion.estimator", "-", 0, 1, "fault estimator on the surface model: \"rbf\" (seed 000's RBF adaptive observer) or \"highgain\" (seed 001's high-gain observer)"),
    p!("companion.diagnoser", "-", 0, 1, "diagnoser: \"seed000\" (structured residual on the estimator's f̂, isolation, gyro monitor) or \"px4_rule\" (PX4's attitude-error rule)"),
    p!("companion.hold_gain_1_s", "1/s", 0.1, 20, "hold reference: body-rate reference = gain × attitude error"),
    p!("ftc.allocator", "-", 0, 1, "\"pinv\" (B⁺ then clip), \"redistributed\" (clip and re-allocate the rest), \"prioritised\" (redistributed; roll/pitch before yaw when unattainable)"),
];

/// Where the companion's rate reference comes from in `rates`/`attitude` mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceSource {
    /// Seed 000 §5's attitude profile (scaled), started when the companion engages.
    Script,
    /// Hold the attitude measured when the companion engages.
    Hold,
}

/// Companion (MAVLink edge) parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompanionParams {
    pub system_id: u8,
    pub component_id: u8,
    pub stream_rate_hz: f64,
    pub status_rate_hz: f64,
    pub stale_timeout_s: f64,
    pub gap_reset_s: f64,
    pub poll_window_us: f64,
    pub warmup_s: f64,
    pub loop_gamma: f64,
    pub rate_loop_tau_s: f64,
    pub max_rate_rad_s: f64,
    pub attitude_lead_s: f64,
    pub reference: ReferenceSource,
    pub reference_scale: f64,
    pub hold_gain_1_s: f64,
    pub reference_from_boot: bool,
    pub engage: bool,
    pub estimator: mavftc_core::build::EstimatorKind,
    pub diagnoser: mavftc_core::build::DiagnoserKind,
}

impl Default for CompanionParams {
    fn default() -> Self {
        Self {
            system_id: 0,
            component_id: 191,
            stream_rate_hz: 250.0,
            status_rate_hz: 10.0,
            stale_timeout_s: 0.2,
            gap_reset_s: 0.1,
            poll_window_us: 0.0,
            warmup_s: 1.0,
            loop_gamma: 0.01,
            rate_loop_tau_s: 0.1,
            max_rate_rad_s: 3.0,
            attitude_lead_s: 0.2,
            reference: ReferenceSource::Script,
            reference_scale: 0.3,
            hold_gain_1_s: 2.0,
            reference_from_boot: false,
            engage: false,
            estimator: mavftc_core::build::EstimatorKind::Rbf,
            diagnoser: mavftc_core::build::DiagnoserKind::Seed000,
        }
    }
}

/// The whole parameter set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub observer: RbfParams,
    pub ftc: FtcParams,
    pub companion: CompanionParams,
    pub diagnosis: mavftc_core::diagnose::params::DiagnosisParams,
    pub highgain: mavftc_core::estimate::highgain::HighGainParams,
}

/// Why a parameter set was refused.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read parameter file {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("parameter file {origin}: {message}")]
    Parse { origin: String, message: String },
    #[error("parameter `{key}` (from {origin}): {reason}")]
    Invalid {
        key: String,
        origin: String,
        reason: String,
    },
    #[error("--set {arg}: {reason}")]
    Override { arg: String, reason: String },
}

fn lookup<'a>(v: &'a toml::Value, dotted: &str) -> Option<&'a toml::Value> {
    dotted.split('.').try_fold(v, |v, k| v.get(k))
}

fn numbers(v: &toml::Value, out: &mut Vec<f64>) {
    match v {
        toml::Value::Float(f) => out.push(*f),
        toml::Value::Integer(i) => out.push(*i as f64),
        toml::Value::Boolean(b) => out.push(if *b { 1.0 } else { 0.0 }),
        toml::Value::Array(a) => a.iter().for_each(|x| numbers(x, out)),
        _ => {}
    }
}

fn is_spd(m: &Mat3) -> bool {
    (m - m.transpose()).norm() <= 1e-12 * m.norm() && m.cholesky().is_some()
}

impl Config {
    /// Load from an optional file, then apply `key=value` overrides, then validate.
    pub fn load(file: Option<&Path>, overrides: &[String]) -> Result<Self, ConfigError> {
        let (mut value, origin) = match file {
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
                    path: path.to_path_buf(),
                    source,
                })?;
                let v: toml::Value = toml::from_str(&text).map_err(|e| ConfigError::Parse {
                    origin: path.display().to_string(),
                    message: e.to_string().trim_end().to_string(),
                })?;
                (v, path.display().to_string())
            }
            None => (Self::default_value(), "defaults".to_string()),
        };
        for arg in overrides {
            apply_override(&mut value, arg)?;
        }
        Self::from_value(value, &origin)
    }

    fn default_value() -> toml::Value {
        // Serialising plain data structs to TOML cannot fail.
        toml::Value::try_from(Self::default()).expect("default config serialises")
    }

    fn from_value(value: toml::Value, origin: &str) -> Result<Self, ConfigError> {
        let cfg: Config =
            value
                .clone()
                .try_into()
                .map_err(|e: toml::de::Error| ConfigError::Parse {
                    origin: origin.to_string(),
                    message: e.to_string().trim_end().to_string(),
                })?;
        let bad = |key: &str, reason: String| ConfigError::Invalid {
            key: key.into(),
            origin: origin.into(),
            reason,
        };
        for spec in all_params() {
            let Some(v) = lookup(&value, spec.name) else {
                continue;
            };
            let mut xs = Vec::new();
            numbers(v, &mut xs);
            for x in xs {
                if !x.is_finite() {
                    return Err(bad(spec.name, format!("must be finite, got {x}")));
                }
                if x < spec.min || x > spec.max {
                    return Err(bad(
                        spec.name,
                        format!("{x} {} is outside [{}, {}]", spec.unit, spec.min, spec.max),
                    ));
                }
            }
        }
        cfg.diagnosis
            .validate()
            .map_err(|e| bad("diagnosis", e.to_string()))?;
        cfg.highgain
            .validate()
            .map_err(|e| bad("highgain", e.to_string()))?;
        if !is_spd(&cfg.observer.p_matrix()) {
            return Err(bad(
                "observer.p_matrix",
                "must be symmetric positive definite".into(),
            ));
        }
        if !is_spd(&cfg.observer.q_lyapunov()) {
            return Err(bad(
                "observer.q_lyapunov",
                "must be symmetric positive definite".into(),
            ));
        }
        cfg.diagnosis
            .validate()
            .map_err(|e| bad("diagnosis", e.to_string()))?;
        if cfg.observer.grid_per_axis == 0 {
            return Err(bad("observer.grid_per_axis", "must be >= 1".into()));
        }
        Ok(cfg)
    }

    /// The documented default parameter file.
    pub fn default_toml() -> String {
        let v = Self::default_value();
        let mut out = String::from(
            "# mavftc parameters. Every key is required; override any on the command line with\n\
             # --set section.key=value. Units and ranges are given above each key.\n",
        );
        let mut sections: Vec<&str> = Vec::new();
        for spec in all_params() {
            let sec = spec.name.split_once('.').map(|x| x.0).unwrap_or("");
            if !sections.contains(&sec) {
                sections.push(sec);
            }
        }
        for sec in sections {
            out.push_str(&format!("\n[{sec}]\n"));
            for spec in all_params().filter(|p| p.name.split_once('.').map(|x| x.0) == Some(sec)) {
                let key = &spec.name[sec.len() + 1..];
                let val = lookup(&v, spec.name)
                    .map(|x| x.to_string())
                    .unwrap_or_default();
                out.push_str(&format!(
                    "# {} [{}; range {} .. {}]\n{key} = {val}\n",
                    spec.doc, spec.unit, spec.min, spec.max
                ));
            }
        }
        out
    }
}

fn apply_override(value: &mut toml::Value, arg: &str) -> Result<(), ConfigError> {
    let err = |reason: String| ConfigError::Override {
        arg: arg.to_string(),
        reason,
    };
    let (key, raw) = arg
        .split_once('=')
        .ok_or_else(|| err("expected section.key=value".into()))?;
    let key = key.trim();
    if !all_params().any(|p| p.name == key) {
        return Err(err(format!(
            "unknown parameter `{key}` (see `mavftc config --print-default`)"
        )));
    }
    let parsed: toml::Value = toml::from_str::<toml::Table>(&format!("v = {}", raw.trim()))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .or_else(|| Some(toml::Value::String(raw.trim().to_string())))
        .ok_or_else(|| err("cannot parse value".into()))?;
    let (sec, k) = key
        .split_once('.')
        .ok_or_else(|| err("expected section.key".into()))?;
    let table = value
        .as_table_mut()
        .and_then(|t| t.get_mut(sec))
        .and_then(|s| s.as_table_mut())
        .ok_or_else(|| err(format!("section [{sec}] missing from the parameter file")))?;
    table.insert(k.to_string(), parsed);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_default_leaf_has_a_spec_and_back() {
        let v = Config::default_value();
        let mut leaves = Vec::new();
        for (sec, t) in v.as_table().unwrap() {
            for k in t.as_table().unwrap().keys() {
                leaves.push(format!("{sec}.{k}"));
            }
        }
        for l in &leaves {
            assert!(all_params().any(|p| &p.name == l), "no ParamSpec for {l}");
        }
        for p in all_params() {
            assert!(
                leaves.iter().any(|l| l == p.name),
                "ParamSpec {} has no field",
                p.name
            );
        }
    }

    #[test]
    fn default_file_round_trips() {
        let dir = std::env::temp_dir().join(format!("mavftc-cfg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("p.toml");
        std::fs::write(&f, Config::default_toml()).unwrap();
        assert_eq!(Config::load(Some(&f), &[]).unwrap(), Config::default());
        // Missing key → refused, naming key and file.
        std::fs::write(&f, Config::default_toml().replace("gamma = 10.0", "")).unwrap();
        let e = Config::load(Some(&f), &[]).unwrap_err().to_string();
        assert!(e.contains("gamma") && e.contains("p.toml"), "{e}");
        // Width <= 0 → refused.
        std::fs::write(
            &f,
            Config::default_toml().replace("width_rad_s = 1.0", "width_rad_s = 0.0"),
        )
        .unwrap();
        let e = Config::load(Some(&f), &[]).unwrap_err().to_string();
        assert!(
            e.contains("observer.width_rad_s") && e.contains("p.toml"),
            "{e}"
        );
        // NaN → refused.
        std::fs::write(
            &f,
            Config::default_toml().replace("gamma = 10.0", "gamma = nan"),
        )
        .unwrap();
        let e = Config::load(Some(&f), &[]).unwrap_err().to_string();
        assert!(e.contains("observer.gamma") && e.contains("finite"), "{e}");
    }

    #[test]
    fn overrides_apply_and_are_checked() {
        let c = Config::load(
            None,
            &["observer.gamma=0.01".into(), "ftc.allocator=pinv".into()],
        )
        .unwrap();
        assert_eq!(c.observer.gamma, 0.01);
        assert_eq!(c.ftc.allocator, AllocatorKind::Pinv);
        assert!(Config::load(None, &["observer.nope=1".into()]).is_err());
        let e = Config::load(None, &["observer.width_rad_s=-1".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("width_rad_s"), "{e}");
        let e = Config::load(
            None,
            &["observer.p_matrix=[[1,2,0],[0,1,0],[0,0,1]]".into()],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("positive definite"), "{e}");
    }
}
