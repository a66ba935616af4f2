//! Parameters: every tunable with its name, unit, range, default and a doc line.
//!
//! Input: an optional TOML parameter file and `--set section.key=value` overrides. Output: a
//! validated [`Config`], or a [`ConfigError`] naming the key and where it came from; and the
//! documented default file ([`Config::default_toml`]).
//!
//! A parameter file is TOML with one table per section (`[observer]`, `[ftc]`, ...). It must
//! name every key (write one with `mavftc config --print-default`); unknown keys, missing
//! keys, values out of range and NaN are refused with an error naming the key and the file.
//! Any key can be overridden on the command line with `--set section.key=value` (TOML value
//! syntax). Validation happens once, at start-up, before anything runs.
//!
//! Each section is declared once, with [`mavftc_core::param_set!`], by the module it belongs
//! to: `observer` and `ftc` in `mavftc_core::params`, `diagnosis` in
//! `mavftc_core::diagnose::params`, `highgain` in `mavftc_core::estimate::highgain`, and
//! `companion` here. This file only gathers their specs ([`all_params`]), loads, applies the
//! overrides, runs each section's checks and prints the default file.

use mavftc_core::build::{DiagnoserKind, EstimatorKind};
use mavftc_core::diagnose::params::DiagnosisParams;
use mavftc_core::estimate::highgain::HighGainParams;
use mavftc_core::params::ParamValue;
pub use mavftc_core::params::{AllocatorKind, FtcParams, ParamError, ParamSpec, RbfParams};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Every parameter, section by section in file order (`observer`, `ftc`, `companion`,
/// `diagnosis`, `highgain`); each section's type owns its specs.
pub fn all_params() -> impl Iterator<Item = &'static ParamSpec> {
    [
        RbfParams::SPECS,
        FtcParams::SPECS,
        CompanionParams::SPECS,
        DiagnosisParams::SPECS,
        HighGainParams::SPECS,
    ]
    .into_iter()
    .flatten()
}

/// Where the companion's rate reference comes from in `rates`/`attitude` mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceSource {
    /// `script` beside the built-in SITL, `hold` beside any other autopilot: the scripted
    /// manoeuvre is a test profile for the simulator, not something to fly a real aircraft
    /// with (beside ArduPlane in GUIDED it flew the aircraft into the ground).
    Auto,
    /// Seed 000 §5's attitude profile (scaled), started when the companion engages.
    Script,
    /// Hold the attitude measured when the companion engages.
    Hold,
}

impl ParamValue for ReferenceSource {}

/// Which detection floor the companion's diagnoser is built with (`companion.floor`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FloorMode {
    /// `adaptive` beside an external autopilot (ArduPilot, PX4), `fixed` beside the built-in
    /// SITL, whose plant the airframe file describes (decided at the first gyro sample with
    /// a known autopilot).
    Auto,
    /// The `[diagnosis]` parameters as given.
    Fixed,
    /// `diagnosis.noise_adapt` on and the servo-lag allowance `companion.servo_lag_uncertainty_s`:
    /// the floor learns the flight's nominal scatter (gusts, thrust, servo dynamics no model
    /// of a real aircraft holds).
    Adaptive,
}

impl ParamValue for FloorMode {}

/// A file path parameter (a TOML string; empty = none). Holds no number to range-check.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct FilePath(pub String);

impl FilePath {
    /// The path, or `None` when empty.
    pub fn get(&self) -> Option<&Path> {
        (!self.0.is_empty()).then(|| Path::new(&self.0))
    }
}

impl ParamValue for FilePath {}

mavftc_core::param_set! {
    /// Companion (MAVLink edge) parameters: the `[companion]` section.
    ///
    /// `validate`: ranges, then [`CompanionParams::signing_rules`].
    #[derive(Debug, Clone, PartialEq)]
    pub struct CompanionParams in "companion"
        validate: [Self::check_ranges, Self::signing_rules] -> ParamError
    {
        system_id: u8 = 0, "-", [0, 255],
            "our MAVLink system id; 0 = use the autopilot's (the usual companion convention)";
        component_id: u8 = 191, "-", [1, 255],
            "our MAVLink component id (191 = MAV_COMP_ID_ONBOARD_COMPUTER)";
        stream_rate_hz: f64 = 250.0, "Hz", [1, 1000],
            "rate asked of the autopilot for the fast streams (HIGHRES_IMU, ATTITUDE, SERVO_OUTPUT_RAW, ATTITUDE_TARGET, VFR_HUD, PID_TUNING); refused: halved until granted, then refined to the largest granted whole-ms interval";
        slow_stream_rate_hz: f64 = 10.0, "Hz", [0.1, 1000],
            "rate asked for the slow streams (EKF_STATUS_REPORT, EXTENDED_SYS_STATE, NAV_CONTROLLER_OUTPUT, SCALED_PRESSURE, GLOBAL_POSITION_INT)";
        stream_min_rate_hz: f64 = 10.0, "Hz", [0.1, 1000],
            "floor of the stream back-off: a stream refused at every rate down to this one is given up (said once, not an error)";
        statustext_window_s: f64 = 10.0, "s", [0.5, 3600],
            "a repeating STATUSTEXT (telemetry lost/back, link back, the same text again) is said at once the first time, then counted and summarised once per this window";
        status_rate_hz: f64 = 10.0, "Hz", [0.1, 100],
            "rate of FTC_* and NAMED_VALUE_FLOAT reports";
        stale_timeout_s: f64 = 0.2, "s", [0.01, 10],
            "no fresh gyro for this long: stop sending setpoints, report TELEMETRY_LOSS";
        poll_window_us: f64 = 0.0, "µs", [0, 1000],
            "UDP, rates/attitude modes: poll the socket from this long before the next expected gyro datagram (rate learnt from the arrivals of those that produced a setpoint) until this long after it, instead of sleeping in the kernel (0 = never poll); cuts the wake-up latency, costs about 2 × window × gyro rate of one core";
        gap_reset_s: f64 = 0.1, "s", [0.001, 10],
            "a gap between gyro samples longer than this resets the observers' integrators";
        loop_gamma: f64 = 0.01, "-", [1e-6, 1e3],
            "adaptation gain γ of the rate-loop observer (f̂_cl); small, because a fast f̂_cl closes an algebraic loop through the unmodelled inner-loop lag";
        warmup_s: f64 = 1.0, "s", [0, 60],
            "after start or an estimator reset, diagnosis waits this long for the observers to converge";
        min_airspeed_m_s: f64 = 8.0, "m/s", [0, 100],
            "flight-phase gate: the detector judges only at a VFR_HUD airspeed of at least this (and never without VFR_HUD); 0 = no airspeed check. 8 m/s is below the stall speed of small fixed wings (10-15 m/s) and above a taxi or a carried aircraft";
        gyro_check_autopilot_attitude: bool = false, "bool", [0, 1],
            "also compare the gyro with the ATTITUDE of an ArduPilot or PX4 autopilot (their EKF integrates the same gyro, so a bias is hidden and the skew between the two 25-50 Hz streams raises false alarms); the built-in SITL's attitude, independent of its gyro, is always used";
        airspeed_scheduling: bool = true, "bool", [0, 1],
            "schedule the observer's and diagnoser's model at the autopilot's VFR_HUD airspeed, the air density (SCALED_PRESSURE, else ISA sea level) and the sample's specific force: damping ∝ ρV, control and constant moments ∝ ρV² about the airframe's reference V0, ρ0 (off: the model stays at V0, ρ0)";
        steady_specific_force: bool = true, "bool", [0, 1],
            "with a model that needs the accelerometer (a specific-force term) and a link that sends none (no HIGHRES_IMU / SCALED_IMU), judge at the specific force of steady flight along the body x axis, (g sinθ, rV − g sinφ cosθ, −qV − g cosφ cosθ) from ATTITUDE, the gyro and the VFR_HUD airspeed: a turn's load factor, not a sideslip's side force (off: level flight, (0, 0, −g)); with airspeed_scheduling off the model stays at its reference, level flight";
        floor: FloorMode = FloorMode::Auto, "-", [0, 2],
            "diagnoser floor: \"fixed\" ([diagnosis] as given), \"adaptive\" (diagnosis.noise_adapt on, the settling of the flight-phase gate as its calibration, and the servo-lag allowance below) or \"auto\" (adaptive beside ArduPilot/PX4, fixed beside the built-in SITL)";
        servo_lag_uncertainty_s: f64 = 0.05, "s", [0, 1],
            "the adaptive floor's servo-lag allowance (diagnosis.servo_lag_uncertainty_s): a real servo may trail the airframe's servo model by one further lag of this time constant";
        phase_settle_s: f64 = 5.0, "s", [0, 120],
            "flight-phase gate: once armed, in the air, above min_airspeed_m_s and with a healthy EKF, the detector waits this long (autopilot time) before judging: the take-off transient is over and the estimators, restarted then, have converged; not waited when the companion starts with the vehicle already flying";
        min_height_m: f64 = 2.0, "m", [0, 1000],
            "flight-phase gate: the detector judges only this high above home (GLOBAL_POSITION_INT relative_alt, where sent): below it the wheels touch and ground effect changes the moments (a touch-down at 2-3 m/s sink is a fault for a model of free flight); 0 = no height check";
        phase_mode_settle_s: f64 = 1.0, "s", [0, 60],
            "flight-phase gate: after the autopilot changes its flight mode (custom_mode of HEARTBEAT or CURRENT_MODE, which PX4 sends at the change) the detector recalibrates this long (autopilot time) instead of judging the mode change's own transient; a persisting fault is judged when it ends; 0 = judge through mode changes";
        phase_stale_s: f64 = 3.0, "s", [0.1, 60],
            "flight-phase gate: a HEARTBEAT, VFR_HUD, EKF_STATUS_REPORT or EXTENDED_SYS_STATE older than this (autopilot time, by the gyro stream) closes the gate; 3 periods of the autopilots' default 1 Hz streams";
        rate_loop_tau_s: f64 = 0.1, "s", [0.005, 5],
            "time constant τ of the autopilot's closed rate loop model ẋ = (x_sp − x)/τ + f";
        max_rate_rad_s: f64 = 3.0, "rad/s", [0.1, 20],
            "limit on each axis of the corrected rate setpoint sent";
        attitude_lead_s: f64 = 0.2, "s", [0.01, 2],
            "attitude mode: the target is the attitude reached after this time at the corrected rates";
        reference: ReferenceSource = ReferenceSource::Auto, "-", [0, 2],
            "rates/attitude reference: \"script\" (seed-000 §5 profile scaled by reference_scale), \"hold\" (attitude at engagement) or \"auto\" (script beside the built-in SITL, hold beside any other autopilot)";
        reference_scale: f64 = 0.3, "-", [0, 1],
            "scale on the scripted seed-000 §5 attitude profile (1 = the paper's)";
        reference_from_boot: bool = false, "bool", [0, 1],
            "scripted reference time counts from the autopilot's boot (true) or from engagement (false)";
        engage: bool = false, "bool", [0, 1],
            "rates/attitude: once setpoints have gone out for engage_delay_s with the flight-phase gate open (armed, in flight, settled), ask the autopilot for OFFBOARD (PX4 main mode 6, mavftc SITL mode 1); never for ArduPilot";
        engage_delay_s: f64 = 0.5, "s", [0.1, 3600.0],
            "how long (sample time) setpoints stream with the gate open before the OFFBOARD request (PX4 refuses OFFBOARD without a setpoint stream; a longer delay lets the autopilot finish its take-off)";
        estimator: EstimatorKind = EstimatorKind::Rbf, "-", [0, 1],
            "fault estimator on the surface model: \"rbf\" (seed 000's RBF adaptive observer) or \"highgain\" (seed 001's high-gain observer)";
        diagnoser: DiagnoserKind = DiagnoserKind::Seed000, "-", [0, 1],
            "diagnoser: \"seed000\" (structured residual on the estimator's f̂, isolation, gyro monitor) or \"px4_rule\" (PX4's attitude-error rule)";
        hold_gain_1_s: f64 = 2.0, "1/s", [0.1, 20],
            "hold reference: body-rate reference = gain × attitude error";
        hold_heading: bool = false, "bool", [0, 1],
            "hold reference: also hold the heading of the held attitude (multicopter); false (fixed wing): the yaw follows a coordinated turn at the held bank, yaw rate g·tanφ/V at the VFR_HUD airspeed (none: 0)";
        yaw_loop_external: bool = false, "bool", [0, 1],
            "beside PX4/ArduPilot: the law also closes its loop on the yaw rate; false: the yaw-rate setpoint is the reference itself and the autopilot coordinates its yaw (a fixed-wing PX4 in OFFBOARD does not follow body yaw-rate setpoints with FW_ACRO_YAW_EN 0, so a closed yaw loop winds up). The built-in SITL's loop is always closed";
        autopilot_system_id: u8 = 0, "-", [0, 255],
            "the autopilot's MAVLink system id; 0 = the first vehicle whose HEARTBEAT is followed by its gyro telemetry; telemetry of any other system is counted and ignored";
        autopilot_component_id: u8 = 0, "-", [0, 255],
            "the autopilot's MAVLink component id; 0 = that of the first vehicle HEARTBEAT followed by gyro telemetry; telemetry of any other component is counted and ignored";
        pin_confirm_s: f64 = 2.0, "s", [0.1, 60],
            "a vehicle HEARTBEAT makes its sender a candidate autopilot; it is pinned by its first gyro sample within this time, else released (counted)";
        max_sample_age_s: f64 = 0.1, "s", [0.001, 10],
            "servo outputs or attitude whose timestamp is further than this from the gyro sample's are not used: the estimator holds (servo) or the diagnoser holds its diagnosis (attitude); counted";
        signing_key_file: FilePath = FilePath::default(), "path", [0, 0],
            "MAVLink 2 signing key file: 32 raw bytes or 64 hex digits (as MAVLink specifies); empty = no signing. With a key every frame sent is signed and every signed frame received is verified: a wrong signature or a replayed timestamp is refused and counted";
        require_signing: bool = false, "bool", [0, 1],
            "with a signing key: refuse unsigned frames (counted), except those the specification allows unsigned (RADIO_STATUS); needs signing_key_file";
        signing_link_id: u8 = 0, "-", [0, 255],
            "the link id written into the signature of every frame we send";
        channel_map: crate::companion::params::ChannelMapSource = crate::companion::params::ChannelMapSource::Autopilot, "-", [0, 1],
            "surface → output channel map: \"autopilot\" (read from its SERVOn_* / PWM_MAIN_* parameters on pinning; servo outputs unused until known; the airframe's servo entries if it does not answer within param_timeout_s) or \"airframe\" (the airframe's servo entries; never asks)";
        param_timeout_s: f64 = 5.0, "s", [0.5, 120],
            "channel_map = \"autopilot\": no parameter answer within this long of the first request falls back to the airframe's servo entries (said once)";
    }
}

impl CompanionParams {
    /// `require_signing` needs a key.
    pub fn signing_rules(&self) -> Result<(), ParamError> {
        if self.require_signing && self.signing_key_file.get().is_none() {
            return Err(ParamError {
                name: "companion.require_signing",
                reason: "needs companion.signing_key_file (no key to verify with)".into(),
            });
        }
        Ok(())
    }
}

/// The whole parameter set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub observer: RbfParams,
    pub ftc: FtcParams,
    pub companion: CompanionParams,
    pub diagnosis: DiagnosisParams,
    pub highgain: HighGainParams,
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
        let cfg: Config = value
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
        let ranged = |e: ParamError| bad(e.name, e.reason);
        // Every section's ranges first (file order), then the cross-field rules.
        cfg.observer.check_ranges().map_err(ranged)?;
        cfg.ftc.check_ranges().map_err(ranged)?;
        cfg.companion.check_ranges().map_err(ranged)?;
        cfg.diagnosis.check_ranges().map_err(ranged)?;
        cfg.highgain.check_ranges().map_err(ranged)?;
        cfg.diagnosis
            .validate()
            .map_err(|e| bad("diagnosis", e.to_string()))?;
        cfg.highgain
            .validate()
            .map_err(|e| bad("highgain", e.to_string()))?;
        cfg.observer.validate().map_err(ranged)?;
        cfg.ftc.validate().map_err(ranged)?;
        cfg.companion.validate().map_err(ranged)?;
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

    #[test]
    fn ranges_of_every_section_come_before_cross_field_rules() {
        // A non-SPD P (observer rule) and an out-of-range diagnosis value: the range wins.
        let e = Config::load(
            None,
            &[
                "observer.p_matrix=[[1,2,0],[0,1,0],[0,0,1]]".into(),
                "diagnosis.hold_s=-1".into(),
            ],
        )
        .unwrap_err()
        .to_string();
        assert_eq!(
            e,
            "parameter `diagnosis.hold_s` (from defaults): -1 s is outside [0, 10]"
        );
        // A diagnosis rule, wrapped as before.
        let e = Config::load(None, &["diagnosis.degraded_exit=0.5".into()])
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "parameter `diagnosis` (from defaults): parameter `diagnosis.degraded_exit`: \
             must be below degraded_enter (0.2) for hysteresis, got 0.5"
        );
        // Bools and named choices carry a nominal range but no number to check.
        let c = Config::load(
            None,
            &[
                "companion.engage=true".into(),
                "companion.estimator=\"highgain\"".into(),
            ],
        )
        .unwrap();
        assert!(c.companion.engage);
        assert_eq!(c.companion.estimator, EstimatorKind::Highgain);
    }
}
