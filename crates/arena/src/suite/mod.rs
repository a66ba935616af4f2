//! Arena suites: a TOML file describing the scenario matrix, and its expansion into runs.
//!
//! Inputs: the suite file (`arena/suites/<name>.toml`; units in the key names: s, rad, rad/s,
//! rad/s²). Output: the list of [`Scenario`]s in a fixed order (the run index), independent of
//! how many threads fly them.
//!
//! Matrix: for every `[[fault]]` group, `magnitudes × elements × onset_s × manoeuvres ×
//! sigma_rad_s2 × gyro_noise_rad_s × mismatch × seeds`; then `nominal_runs` fault-free flights
//! of `nominal_duration_s` cycling through the mismatch, σ, noise levels and manoeuvres.
//! Magnitudes by kind: `stuck` angle (rad), `hard_over` direction (+1 / −1), `float`
//! (ignored), `loe` the lost fraction of effectiveness (0.5 = "LOE 50 %", η = 0.5),
//! `gyro_bias` (rad/s), `gyro_drift` (rad/s²). Elements are surface indices or gyro axes
//! (0 = p, 1 = q, 2 = r). Manoeuvres: `mavftc_arena::flight::Manoeuvre` (`sines`,
//! `seed000`, `doublets`, `turns`, `mixed`).
//!
//! Mismatch level m, `mismatch_kind = "scalar"` (default): the model's inertia is off by a
//! factor `k_I ∈ [1 − m, 1 + m]`, and its damping and control derivatives by `k_I / r` with
//! `r ∈ [1 − m, 1 + m]`, so that the truth/model ratios of the damping part of `A(x) x` and
//! of `B u` are within ±m (the gyroscopic part is exact under a common inertia factor);
//! factors are drawn uniformly from the run's own seeded RNG. `mismatch_kind =
//! "independent"`: the model is the airframe itself and the *plant* is the airframe
//! perturbed derivative by derivative at level m (`mavftc_sitl::perturb`: every aerodynamic
//! and control derivative, unequal inertia errors with Ixz, servo lag, rate limit, dead time
//! and backlash), so B's columns change direction and the servo model is wrong. A command
//! deadband (`servo_deadband_rad`, full width, every plant servo) is a separate key.

use crate::flight::Manoeuvre;
use mavftc_core::model::Mismatch;
use mavftc_sitl::fault::{Fault, FaultSpec, GyroFault, SurfaceFault};
use mavftc_sitl::profile::Profile;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::path::Path;

mod validate;

/// The shipped suites.
pub const QUICK_TOML: &str = include_str!("../../../../arena/suites/quick.toml");
pub const FULL_TOML: &str = include_str!("../../../../arena/suites/full.toml");
/// The tuning suite of the honest arena.
pub const DEV_TOML: &str = include_str!("../../../../arena/suites/dev.toml");
/// The reporting suite of the honest arena (never tuned on).
pub const EVAL_TOML: &str = include_str!("../../../../arena/suites/eval.toml");

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, PartialOrd, Ord, Hash)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    Stuck,
    HardOver,
    Float,
    Loe,
    GyroBias,
    GyroDrift,
}

impl FaultKind {
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::Stuck => "stuck",
            FaultKind::HardOver => "hard_over",
            FaultKind::Float => "float",
            FaultKind::Loe => "loe",
            FaultKind::GyroBias => "gyro_bias",
            FaultKind::GyroDrift => "gyro_drift",
        }
    }

    pub fn is_gyro(self) -> bool {
        matches!(self, FaultKind::GyroBias | FaultKind::GyroDrift)
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultGroup {
    pub kind: FaultKind,
    pub magnitudes: Vec<f64>,
    pub elements: Vec<usize>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Suite {
    pub name: String,
    pub dt_s: f64,
    pub fault_duration_s: f64,
    pub nominal_duration_s: f64,
    pub nominal_runs: usize,
    pub seeds: Vec<u64>,
    pub onset_s: Vec<f64>,
    pub sigma_rad_s2: Vec<f64>,
    pub gyro_noise_rad_s: Vec<f64>,
    pub mismatch: Vec<f64>,
    pub attitude_input: bool,
    /// How `mismatch` levels are applied (default `scalar`).
    #[serde(default)]
    pub mismatch_kind: MismatchKind,
    /// Reference manoeuvres (default `["sines"]`): fault runs are flown with each; nominal
    /// runs cycle through them.
    #[serde(default = "default_manoeuvres")]
    pub manoeuvres: Vec<Manoeuvre>,
    /// The nominal runs' manoeuvres, when not `manoeuvres` (e.g. `["mixed"]` for long
    /// flights whose manoeuvre changes within the flight).
    #[serde(default)]
    pub nominal_manoeuvres: Option<Vec<Manoeuvre>>,
    /// Companion telemetry rate range [lo, hi] (Hz): each run draws its rate log-uniformly
    /// (default: every physics step, 1/dt_s).
    #[serde(default)]
    pub telemetry_hz: Option<[f64; 2]>,
    /// Dryden turbulence (MIL-F-8785C low altitude, 50 m): range [lo, hi] of the wind speed
    /// at 6 m, W20 (m/s; light 7.7, moderate 15.4, severe 23.2), drawn uniformly per run;
    /// absent = still air besides the bounded disturbance σ.
    #[serde(default)]
    pub turbulence_wind_6m_m_s: Option<[f64; 2]>,
    /// Depth d ∈ [0, 0.9] of the turbulence's slow intensity variation within a flight
    /// (period 600 s; `mavftc_sitl::sim::SimConfig::turbulence_modulation`), default 0.
    #[serde(default)]
    pub turbulence_modulation: f64,
    /// Every plant servo's command deadband, full width (rad; default 0 = none): the servo
    /// holds its command until a new one leaves ±width/2 of it (`Simulator::set_deadband`).
    #[serde(default)]
    pub servo_deadband_rad: f64,
    /// Sensor latency range [lo, hi] (s): each run draws its latency uniformly (default 0).
    #[serde(default)]
    pub sensor_latency_s: Option<[f64; 2]>,
    /// The airframe file the simulator flies instead of the model's (`--airframe`, default the
    /// shipped one): plant and model as two different files. A relative path is taken from
    /// the suite file's folder. The plant perturbation, if any, applies on top of it.
    #[serde(default)]
    pub plant_airframe: Option<std::path::PathBuf>,
    /// The diagnoser's floor (default `fixed`): `adaptive` is the companion's beside a real
    /// autopilot (`companion.floor`: `diagnosis.noise_adapt` on, the servo-lag allowance
    /// `companion.servo_lag_uncertainty_s`), calibrated over `calibration_s`.
    #[serde(default)]
    pub floor: Floor,
    /// Calibration window at the start of every flight (s; default 0): the diagnoser learns
    /// with its output discarded, as during the companion's flight-phase settle; alarms are
    /// not counted and the false-alarm hours start after it. Onsets must come after it.
    #[serde(default)]
    pub calibration_s: f64,
    /// Nominal flight before every fault run's onset (s; default 0): each onset and the fault
    /// runs' duration are moved this much later, so a learning diagnoser (the learnt floor,
    /// `diagnosis.self_calibration`) starts the fault from what it learnt in that flight;
    /// alarms in it are false alarms of that run, like any before the onset.
    #[serde(default)]
    pub warmup_s: f64,
    /// A detection later than this after the onset (s) is scored as a miss (default 3 s).
    #[serde(default = "default_max_delay_s")]
    pub max_delay_s: f64,
    #[serde(rename = "fault", default)]
    pub faults: Vec<FaultGroup>,
}

fn default_max_delay_s() -> f64 {
    3.0
}

fn default_manoeuvres() -> Vec<Manoeuvre> {
    vec![Manoeuvre::Sines]
}

/// The diagnoser's detection floor in a suite.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Floor {
    /// `[diagnosis]` as given.
    #[default]
    Fixed,
    /// Learnt online (the companion's `companion.floor = adaptive`).
    Adaptive,
}

/// How a mismatch level m is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MismatchKind {
    /// Three scalars on the model (inertia, damping, control): B's columns keep their
    /// direction ([`draw_mismatch`]).
    #[default]
    Scalar,
    /// The plant is the airframe perturbed derivative by derivative
    /// (`mavftc_sitl::perturb`); the model is the nominal airframe.
    Independent,
}

/// Why a suite was refused (names the file and the key).
#[derive(Debug, thiserror::Error)]
pub enum SuiteError {
    #[error("cannot read suite {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("suite {origin}: {message}")]
    Parse { origin: String, message: String },
    #[error("suite {origin}: key `{key}`: {reason}")]
    Invalid {
        origin: String,
        key: String,
        reason: String,
    },
}

/// One run of the matrix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scenario {
    pub index: usize,
    /// None for a nominal flight.
    pub kind: Option<FaultKind>,
    pub magnitude: f64,
    pub element: usize,
    pub onset_s: f64,
    pub duration_s: f64,
    pub sigma_rad_s2: f64,
    pub gyro_noise_rad_s: f64,
    pub mismatch_level: f64,
    /// The model's scalar mismatch (identity with [`MismatchKind::Independent`]).
    pub mismatch: Mismatch,
    /// The plant's independent perturbation level (0 with [`MismatchKind::Scalar`]).
    pub plant_perturbation: f64,
    pub manoeuvre: Manoeuvre,
    /// The companion's telemetry rate (Hz) and the telemetry's age (s) in this run.
    pub telemetry_hz: f64,
    pub sensor_latency_s: f64,
    /// Dryden W20 (m/s; 0 = none) and its modulation depth in this run.
    pub turbulence_w20_m_s: f64,
    pub turbulence_modulation: f64,
    /// The plant servos' command deadband (rad, full width).
    pub servo_deadband_rad: f64,
    pub seed: u64,
}

impl Scenario {
    /// The simulator fault, if any.
    pub fn fault(&self) -> Option<FaultSpec> {
        let kind = self.kind?;
        let (i, m) = (self.element, self.magnitude);
        let fault = match kind {
            FaultKind::Stuck => Fault::Surface {
                index: i,
                fault: SurfaceFault::Stuck { angle_rad: Some(m) },
            },
            FaultKind::HardOver => Fault::Surface {
                index: i,
                fault: SurfaceFault::HardOver { positive: m >= 0.0 },
            },
            FaultKind::Float => Fault::Surface {
                index: i,
                fault: SurfaceFault::Float,
            },
            FaultKind::Loe => Fault::Surface {
                index: i,
                fault: SurfaceFault::LossOfEffectiveness { eta: 1.0 - m },
            },
            FaultKind::GyroBias => Fault::Gyro {
                axis: i,
                fault: GyroFault::Bias { bias_rad_s: m },
            },
            FaultKind::GyroDrift => Fault::Gyro {
                axis: i,
                fault: GyroFault::Drift { rate_rad_s2: m },
            },
        };
        Some(FaultSpec {
            fault,
            onset_s: self.onset_s,
            profile: Profile::Step,
        })
    }

    /// Target category: stuck, hard_over, float, loe50 (loss ≥ 50 %), loe20 (smaller losses),
    /// gyro_bias, gyro_drift, nominal.
    pub fn category(&self) -> &'static str {
        match self.kind {
            None => "nominal",
            Some(FaultKind::Loe) if self.magnitude >= 0.5 - 1e-12 => "loe50",
            Some(FaultKind::Loe) => "loe20",
            Some(k) => k.name(),
        }
    }
}

/// Draw the model mismatch of level `m` for a run.
pub fn draw_mismatch(m: f64, seed: u64, index: usize) -> Mismatch {
    if m <= 0.0 {
        return Mismatch::default();
    }
    let mut rng = StdRng::seed_from_u64(
        seed ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x6d69_736d,
    );
    let k_i = 1.0 + m * rng.gen_range(-1.0..=1.0);
    let r_d = 1.0 + m * rng.gen_range(-1.0..=1.0);
    let r_c = 1.0 + m * rng.gen_range(-1.0..=1.0);
    Mismatch {
        inertia: k_i,
        damping: k_i / r_d,
        control: k_i / r_c,
    }
}

impl Suite {
    /// Resolve `--suite`: an existing file, else `arena/suites/<name>.toml` in the working
    /// directory, else a shipped suite.
    pub fn resolve(name_or_file: &str) -> Result<Self, SuiteError> {
        let p = Path::new(name_or_file);
        if p.is_file() {
            return Self::load(p);
        }
        let local = Path::new("arena/suites").join(format!("{name_or_file}.toml"));
        if local.is_file() {
            return Self::load(&local);
        }
        match name_or_file {
            "quick" => Self::from_toml_str(QUICK_TOML, "quick (built in)"),
            "full" => Self::from_toml_str(FULL_TOML, "full (built in)"),
            "dev" => Self::from_toml_str(DEV_TOML, "dev (built in)"),
            "eval" => Self::from_toml_str(EVAL_TOML, "eval (built in)"),
            _ => Err(SuiteError::Io {
                path: name_or_file.to_string(),
                source: std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    "no such file, and not a shipped suite (quick, full, dev, eval)",
                ),
            }),
        }
    }

    pub fn load(path: &Path) -> Result<Self, SuiteError> {
        let text = std::fs::read_to_string(path).map_err(|source| SuiteError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let mut s = Self::from_toml_str(&text, &path.display().to_string())?;
        if let (Some(p), Some(dir)) = (s.plant_airframe.as_mut(), path.parent()) {
            if p.is_relative() {
                *p = dir.join(&*p);
            }
        }
        Ok(s)
    }

    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, SuiteError> {
        let s: Suite = toml::from_str(text).map_err(|e| SuiteError::Parse {
            origin: origin.into(),
            message: e.to_string().trim_end().into(),
        })?;
        s.validate(origin)?;
        Ok(s)
    }

    /// The model mismatch and the plant perturbation of level `mm` for run `index`.
    fn mismatch_of(&self, mm: f64, seed: u64, index: usize) -> (Mismatch, f64) {
        match self.mismatch_kind {
            MismatchKind::Scalar => (draw_mismatch(mm, seed, index), 0.0),
            MismatchKind::Independent => (Mismatch::default(), mm),
        }
    }

    /// The telemetry rate (Hz, log-uniform in its range), latency (s, uniform) and Dryden
    /// W20 (m/s, uniform) of run `index`, from their own seeded stream.
    fn telemetry_of(&self, seed: u64, index: usize) -> (f64, f64, f64) {
        let mut rng = StdRng::seed_from_u64(
            seed ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x7465_6c65,
        );
        let [lo, hi] = self.telemetry_hz.unwrap_or([1.0 / self.dt_s; 2]);
        let hz = if hi > lo {
            (lo.ln() + (hi.ln() - lo.ln()) * rng.gen_range(0.0..=1.0)).exp()
        } else {
            lo
        };
        let [l0, l1] = self.sensor_latency_s.unwrap_or([0.0; 2]);
        let lat = if l1 > l0 { rng.gen_range(l0..=l1) } else { l0 };
        let [w0, w1] = self.turbulence_wind_6m_m_s.unwrap_or([0.0; 2]);
        let w20 = if w1 > w0 { rng.gen_range(w0..=w1) } else { w0 };
        (hz, lat, w20)
    }

    /// One run of the matrix at `index`.
    #[allow(clippy::too_many_arguments)]
    fn scenario(
        &self,
        index: usize,
        fault: Option<(FaultKind, f64, usize, f64)>,
        levels: (f64, f64, f64),
        manoeuvre: Manoeuvre,
        seed: u64,
    ) -> Scenario {
        let (sigma, noise, mm) = levels;
        let (mismatch, plant_perturbation) = self.mismatch_of(mm, seed, index);
        let (telemetry_hz, sensor_latency_s, turbulence_w20_m_s) = self.telemetry_of(seed, index);
        let (kind, magnitude, element, onset_s) = match fault {
            Some((k, m, e, o)) => (Some(k), m, e, o + self.warmup_s),
            None => (None, 0.0, 0, f64::NAN),
        };
        Scenario {
            index,
            kind,
            magnitude,
            element,
            onset_s,
            duration_s: if kind.is_some() {
                self.fault_duration_s + self.warmup_s
            } else {
                self.nominal_duration_s
            },
            sigma_rad_s2: sigma,
            gyro_noise_rad_s: noise,
            mismatch_level: mm,
            mismatch,
            plant_perturbation,
            manoeuvre,
            telemetry_hz,
            sensor_latency_s,
            turbulence_w20_m_s,
            turbulence_modulation: self.turbulence_modulation,
            servo_deadband_rad: self.servo_deadband_rad,
            seed: seed.wrapping_mul(1000).wrapping_add(index as u64),
        }
    }

    /// Expand the matrix (fault runs first, then nominal runs), in a fixed order: for every
    /// fault group `magnitudes × elements × onset_s × manoeuvres × sigma × noise × mismatch ×
    /// seeds`; nominal run i cycles through mismatch, σ, noise and manoeuvres.
    pub fn scenarios(&self) -> Vec<Scenario> {
        let mut out = Vec::new();
        for f in &self.faults {
            for &mag in &f.magnitudes {
                for &el in &f.elements {
                    for &onset in &self.onset_s {
                        for &man in &self.manoeuvres {
                            for &sigma in &self.sigma_rad_s2 {
                                for &noise in &self.gyro_noise_rad_s {
                                    for &mm in &self.mismatch {
                                        for &seed in &self.seeds {
                                            let s = self.scenario(
                                                out.len(),
                                                Some((f.kind, mag, el, onset)),
                                                (sigma, noise, mm),
                                                man,
                                                seed,
                                            );
                                            out.push(s);
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        let nominal_man = self.nominal_manoeuvres.as_ref().unwrap_or(&self.manoeuvres);
        let (ns, nn, nm, nv) = (
            self.sigma_rad_s2.len(),
            self.gyro_noise_rad_s.len(),
            self.mismatch.len(),
            nominal_man.len(),
        );
        for i in 0..self.nominal_runs {
            let levels = (
                self.sigma_rad_s2[(i / nm) % ns],
                self.gyro_noise_rad_s[(i / (nm * ns)) % nn],
                self.mismatch[i % nm],
            );
            let man = nominal_man[(i / (nm * ns * nn)) % nv];
            let seed = self.seeds[i % self.seeds.len()];
            out.push(self.scenario(out.len(), None, levels, man, seed));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_suites_parse_and_expand() {
        let q = Suite::from_toml_str(QUICK_TOML, "quick").unwrap();
        let s = q.scenarios();
        assert!(s.iter().any(|s| s.kind.is_none()));
        assert!(s.iter().enumerate().all(|(i, s)| s.index == i));
        let f = Suite::from_toml_str(FULL_TOML, "full").unwrap();
        let nominal_h: f64 = f
            .scenarios()
            .iter()
            .filter(|s| s.kind.is_none())
            .map(|s| s.duration_s)
            .sum::<f64>()
            / 3600.0;
        assert!(nominal_h >= 100.0, "{nominal_h} h");
    }

    /// The tuning and reporting suites share no seed, onset, magnitude or manoeuvre, and the
    /// eval suite's nominal hours are continuous flights of at least an hour, 100 h in all.
    #[test]
    fn dev_and_eval_are_disjoint_and_eval_flies_long() {
        let d = Suite::from_toml_str(DEV_TOML, "dev").unwrap();
        let e = Suite::from_toml_str(EVAL_TOML, "eval").unwrap();
        assert!(d.seeds.iter().all(|x| !e.seeds.contains(x)));
        assert!(d.onset_s.iter().all(|x| !e.onset_s.contains(x)));
        let man_d: Vec<_> = d
            .manoeuvres
            .iter()
            .chain(d.nominal_manoeuvres.iter().flatten())
            .collect();
        let man_e: Vec<_> = e
            .manoeuvres
            .iter()
            .chain(e.nominal_manoeuvres.iter().flatten())
            .collect();
        assert!(
            man_d.iter().all(|m| !man_e.contains(m)),
            "{man_d:?} {man_e:?}"
        );
        assert!(e.manoeuvres.len() >= 3);
        for fd in &d.faults {
            for fe in e.faults.iter().filter(|f| f.kind == fd.kind) {
                // A hard-over's magnitude is only its direction.
                if fd.kind != FaultKind::HardOver && fd.kind != FaultKind::Float {
                    assert!(fd.magnitudes.iter().all(|m| !fe.magnitudes.contains(m)));
                }
            }
        }
        let nominal: Vec<Scenario> = e
            .scenarios()
            .into_iter()
            .filter(|s| s.kind.is_none())
            .collect();
        assert!(nominal.iter().all(|s| s.duration_s >= 3600.0));
        // The false-alarm exposure starts after the calibration window (metrics: from
        // max(arm_s, calibration_s)); ≥ 100 h of it.
        let arm_s = mavftc_core::diagnose::DiagnosisParams::default().arm_s;
        let armed_s = |s: &Scenario| s.duration_s - e.calibration_s.max(arm_s);
        let hours = nominal.iter().map(armed_s).sum::<f64>() / 3600.0;
        assert!(hours >= 100.0, "{hours} armed h");
        assert_eq!(e.mismatch_kind, MismatchKind::Independent);
        assert!(e.scenarios().iter().all(|s| s.plant_perturbation == 0.2));
    }

    /// The warm-up suites are their base suites with every fault run's onset and duration 60 s
    /// later, and the same draws; a negative warm-up is refused by name.
    #[test]
    fn warm_up_suites_move_only_the_fault_onsets() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../arena/suites");
        for (base, toml) in [("dev", DEV_TOML), ("eval", EVAL_TOML)] {
            let b = Suite::from_toml_str(toml, base).unwrap();
            let w = Suite::load(&root.join(format!("{base}_warm.toml"))).unwrap();
            assert_eq!(w.warmup_s, 60.0);
            let (sb, sw) = (b.scenarios(), w.scenarios());
            assert_eq!(sb.len(), sw.len());
            for (x, y) in sb.iter().zip(&sw) {
                let shift = if x.kind.is_some() { 60.0 } else { 0.0 };
                assert_eq!(y.duration_s, x.duration_s + shift);
                assert!(x.kind.is_none() || y.onset_s == x.onset_s + 60.0);
                assert_eq!((y.seed, y.kind, y.element), (x.seed, x.kind, x.element));
                assert_eq!(y.plant_perturbation, x.plant_perturbation);
            }
        }
        let bad = DEV_TOML.replace(
            "calibration_s = 5.0",
            "calibration_s = 5.0\nwarmup_s = -1.0",
        );
        let e = Suite::from_toml_str(&bad, "bad").unwrap_err().to_string();
        assert!(e.contains("warmup_s"), "{e}");
    }

    /// Every suite file in `arena/suites` (and its `ablation/` folder) parses and validates.
    #[test]
    fn every_suite_file_is_valid() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../arena/suites");
        let mut seen = 0;
        for dir in [root.clone(), root.join("ablation")] {
            for e in std::fs::read_dir(&dir).expect("arena/suites is readable") {
                let p = e.expect("a directory entry").path();
                if p.extension().is_some_and(|x| x == "toml") {
                    Suite::load(&p).unwrap_or_else(|e| panic!("{e}"));
                    seen += 1;
                }
            }
        }
        assert!(seen >= 10, "{seen} suite files");
    }

    #[test]
    fn mismatch_ratios_stay_within_the_level() {
        for i in 0..200 {
            let m = draw_mismatch(0.2, 3, i);
            let r_c = m.inertia / m.control;
            let r_d = m.inertia / m.damping;
            assert!(
                (0.8 - 1e-12..=1.2 + 1e-12).contains(&r_c)
                    && (0.8 - 1e-12..=1.2 + 1e-12).contains(&r_d)
            );
            assert!((0.8..=1.2).contains(&m.inertia));
        }
        assert_eq!(draw_mismatch(0.0, 3, 1), Mismatch::default());
    }

    #[test]
    fn bad_suite_names_the_key() {
        let e = Suite::from_toml_str(&QUICK_TOML.replace("dt_s = 0.001", "dt_s = 1.0"), "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("dt_s") && e.contains("x.toml"), "{e}");
        let e = Suite::from_toml_str(
            &QUICK_TOML.replace(
                "kind = \"loe\"\nmagnitudes = [0.5, 0.2]",
                "kind = \"loe\"\nmagnitudes = [1.5]",
            ),
            "x.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("magnitudes"), "{e}");
    }
}
