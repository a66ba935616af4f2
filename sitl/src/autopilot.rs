//! The built-in SITL autopilot without its MAVLink face: a scenario file, the simulated
//! seed-000 airframe and a PI rate autopilot flying it. Pure: no I/O besides
//! [`Scenario::load`], no clock (time advances by [`PHYSICS_DT_S`] per [`Autopilot::step`]).
//!
//! Physics: [`Simulator`] with the airframe's real actuators, disturbance bound σ and gyro
//! noise from the [`Scenario`], its faults injected at start.
//!
//! Control law, per body axis (FRD, rad/s): a PI rate controller with feed-forward of ẋ_r and
//! conditional anti-windup (the integral stops on an axis whose demand the mixer could not
//! attain), `v = ẋ_r + kp (x_r − y) + ki ∫(x_r − y)` (rad/s², `y` the measured gyro), mixed to
//! the surfaces by the fixed pseudo-inverse of the nominal B and clipped to the surface limits.
//!
//! Rate reference `x_r`: in [`SitlMode::Auto`] the seed-000 §5 attitude profile scaled by
//! `reference_scale`; in [`SitlMode::Offboard`] the body rates of the last setpoint, or an
//! attitude target tracked with a P law (5 /s on the rotation vector). When no setpoint has
//! arrived for `offboard_timeout_s` the autopilot falls back to AUTO ([`StepSample::fell_back`]).

use crate::disturbance::DisturbanceConfig;
use crate::fault::{FaultSpec, MAX_FAULTS};
use crate::sim::{SimConfig, Simulator};
use crate::turbulence::DrydenConfig;
use crate::{actuator::ActuatorModel, Airframe, Effectiveness, SurfaceVec, Vec3};
use mavftc_core::allocate::pinv::PseudoInverse;
use mavftc_core::allocate::{Allocator, SurfaceBounds};
use mavftc_core::model::ControlModel;
use mavftc_core::reference::cao2019;
use nalgebra::UnitQuaternion;
use serde::Deserialize;
use std::path::Path;

/// Physics step (s).
pub const PHYSICS_DT_S: f64 = 1e-3;

/// A scenario file: simulation settings and timed fault events.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Disturbance bound σ (rad/s²); 0 = none.
    #[serde(default = "default_sigma")]
    pub sigma_rad_s2: f64,
    /// Gyro white-noise standard deviation (rad/s).
    #[serde(default = "default_noise")]
    pub gyro_noise_std_rad_s: f64,
    /// Scale on the seed-000 §5 attitude profile flown in AUTO.
    #[serde(default = "default_scale")]
    pub reference_scale: f64,
    /// ATTITUDE carries the attitude estimated from the simulated gyro, accelerometer and
    /// compass (true, default: as a real autopilot's) or the simulator's truth (false).
    #[serde(default = "default_yes")]
    pub attitude_estimate: bool,
    /// Level of the plant's perturbation from the airframe the companion holds
    /// ([`crate::perturb`]: every derivative, inertia and servo independently), in [0, 0.5];
    /// default 0.1: the SITL flies a vehicle that is not its model.
    #[serde(default = "default_perturbation")]
    pub plant_perturbation: f64,
    /// Dryden turbulence ([`crate::turbulence`]): wind at 6 m, W20 (m/s; 0 = none, 7.7 light).
    #[serde(default)]
    pub turbulence_wind_6m_m_s: f64,
    /// Every servo's command deadband, full width (rad, in [0, 0.05]; default 0 = none;
    /// `Simulator::set_deadband`).
    #[serde(default)]
    pub servo_deadband_rad: f64,
    /// Faults, each with its onset (s of simulation time).
    #[serde(default, rename = "fault")]
    pub faults: Vec<FaultSpec>,
}

fn default_sigma() -> f64 {
    0.1
}
fn default_noise() -> f64 {
    0.002
}
fn default_scale() -> f64 {
    0.3
}
fn default_yes() -> bool {
    true
}
fn default_perturbation() -> f64 {
    0.1
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            sigma_rad_s2: default_sigma(),
            gyro_noise_std_rad_s: default_noise(),
            reference_scale: default_scale(),
            attitude_estimate: true,
            plant_perturbation: default_perturbation(),
            turbulence_wind_6m_m_s: 0.0,
            servo_deadband_rad: 0.0,
            faults: Vec::new(),
        }
    }
}

/// Why a scenario was refused.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("cannot read scenario {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("scenario {path}: {message}")]
    Invalid { path: String, message: String },
}

impl Scenario {
    /// Read and validate a scenario file for airframe `af`.
    pub fn load(path: &Path, af: &Airframe) -> Result<Self, ScenarioError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: p.clone(),
            source,
        })?;
        Self::from_toml(&text, af).map_err(|message| ScenarioError::Invalid { path: p, message })
    }

    /// Parse and validate: σ and the noise finite and ≥ 0, the scale in [0, 1], every fault
    /// valid for `af`'s surface limits, at most `MAX_FAULTS` faults.
    pub fn from_toml(text: &str, af: &Airframe) -> Result<Self, String> {
        let s: Scenario = toml::from_str(text).map_err(|e| e.to_string().trim_end().to_string())?;
        if !(s.sigma_rad_s2.is_finite() && s.sigma_rad_s2 >= 0.0) {
            return Err(format!(
                "sigma_rad_s2 must be finite and >= 0, got {}",
                s.sigma_rad_s2
            ));
        }
        if !(s.gyro_noise_std_rad_s.is_finite() && s.gyro_noise_std_rad_s >= 0.0) {
            return Err(format!(
                "gyro_noise_std_rad_s must be finite and >= 0, got {}",
                s.gyro_noise_std_rad_s
            ));
        }
        if !(s.reference_scale.is_finite() && (0.0..=1.0).contains(&s.reference_scale)) {
            return Err(format!(
                "reference_scale must be in [0, 1], got {}",
                s.reference_scale
            ));
        }
        if !(s.plant_perturbation.is_finite() && (0.0..=0.5).contains(&s.plant_perturbation)) {
            return Err(format!(
                "plant_perturbation must be in [0, 0.5], got {}",
                s.plant_perturbation
            ));
        }
        let w20 = s.turbulence_wind_6m_m_s;
        if !(w20.is_finite() && (0.0..=60.0).contains(&w20)) {
            return Err(format!(
                "turbulence_wind_6m_m_s must be in [0, 60] m/s, got {w20}"
            ));
        }
        let db = s.servo_deadband_rad;
        if !(db.is_finite() && (0.0..=0.05).contains(&db)) {
            return Err(format!(
                "servo_deadband_rad must be in [0, 0.05] rad, got {db}"
            ));
        }
        let limits: Vec<f64> = af.surfaces.iter().map(|x| x.limit_rad).collect();
        for (i, f) in s.faults.iter().enumerate() {
            f.validate(&limits, 0.0)
                .map_err(|e| format!("fault[{i}]: {e}"))?;
        }
        if s.faults.len() > MAX_FAULTS {
            return Err(format!("at most {} faults", MAX_FAULTS));
        }
        Ok(s)
    }
}

/// SITL autopilot options.
#[derive(Debug, Clone)]
pub struct SitlOptions {
    /// Seed of the disturbance and noise generators.
    pub seed: u64,
    pub scenario: Scenario,
    /// Default rate of the telemetry streams of the MAVLink face (Hz).
    pub stream_rate_hz: f64,
    /// Setpoint silence after which OFFBOARD falls back to AUTO (s).
    pub offboard_timeout_s: f64,
    /// Proportional gain of the rate loop (1/s).
    pub kp_1_s: f64,
    /// Integral gain of the rate loop (1/s²).
    pub ki_1_s2: f64,
    /// Rows of the MAVLink face's 50 Hz trace kept (the first ones; 0 = no trace, the
    /// default, so a long run's memory stays flat). The demo asks for its flight's length.
    pub trace_rows: usize,
}

impl Default for SitlOptions {
    fn default() -> Self {
        Self {
            seed: 1,
            scenario: Scenario::default(),
            stream_rate_hz: 250.0,
            offboard_timeout_s: 0.5,
            kp_1_s: 10.0,
            ki_1_s2: 20.0,
            trace_rows: 0,
        }
    }
}

/// Flight mode (custom mode numbers).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SitlMode {
    Auto = 0,
    Offboard = 1,
}

/// Tracking statistics of the true body rates against the scripted reference (rad/s).
#[derive(Debug, Clone, Copy, Default)]
pub struct TrackStats {
    pub samples: u64,
    pub sum_sq: Vec3,
}

impl TrackStats {
    /// Root mean square error per axis (rad/s); zero before any sample.
    pub fn rmse(&self) -> Vec3 {
        (self.sum_sq / self.samples.max(1) as f64).map(f64::sqrt)
    }

    /// Add one sample of true rates `x` against reference `x_ref` (rad/s).
    pub fn add(&mut self, x: &Vec3, x_ref: &Vec3) {
        let err = x - x_ref;
        self.samples += 1;
        self.sum_sq += err.component_mul(&err);
    }
}

/// What one [`Autopilot::step`] started from (state before the physics step).
#[derive(Debug, Clone, Copy)]
pub struct StepSample {
    /// Simulation time at the start of the step (s).
    pub t_s: f64,
    /// True body rates (rad/s, FRD).
    pub rates_rad_s: Vec3,
    /// The scripted (AUTO) reference rates at `t_s` (rad/s, FRD), whatever the mode.
    pub scripted_rad_s: Vec3,
    /// Mode in effect for this step.
    pub mode: SitlMode,
    /// OFFBOARD setpoints had been silent for longer than `offboard_timeout_s`: the
    /// autopilot went back to AUTO in this step.
    pub fell_back: bool,
}

/// The simulated vehicle and its PI rate autopilot.
pub struct Autopilot {
    af: Airframe,
    sim: Simulator,
    b_nominal: Effectiveness,
    mixer: PseudoInverse,
    opts: SitlOptions,
    mode: SitlMode,
    integ: Vec3,
    offboard_rates: Option<Vec3>,
    offboard_att: Option<UnitQuaternion<f64>>,
    last_setpoint_s: f64,
    cmd: SurfaceVec,
    unattained: Vec3,
    setpoint: Vec3,
    ref_att: Vec3,
}

impl Autopilot {
    /// The vehicle at t = 0 on the scaled reference profile, the scenario's faults injected.
    pub fn new(af: Airframe, opts: SitlOptions) -> Self {
        let cfg = SimConfig {
            actuators: ActuatorModel::Real,
            disturbance: (opts.scenario.sigma_rad_s2 > 0.0).then(|| DisturbanceConfig {
                sigma_rad_s2: opts.scenario.sigma_rad_s2,
                ..Default::default()
            }),
            gyro_noise_std_rad_s: opts.scenario.gyro_noise_std_rad_s,
            seed: opts.seed,
            attitude_estimate: opts.scenario.attitude_estimate,
            turbulence: (opts.scenario.turbulence_wind_6m_m_s > 0.0)
                .then(|| DrydenConfig::for_airframe(&af, opts.scenario.turbulence_wind_6m_m_s)),
            ..SimConfig::default()
        };
        // Valid for any draw at a validated level (perturb's `every_draw_is_a_valid_airframe`);
        // the nominal airframe only if that guarantee were ever broken.
        let mut sim = Simulator::perturbed(&af, &cfg, opts.scenario.plant_perturbation, opts.seed)
            .unwrap_or_else(|_| Simulator::new(&af, &cfg));
        if opts.scenario.servo_deadband_rad > 0.0 {
            sim.set_deadband(&SurfaceVec::from_element(opts.scenario.servo_deadband_rad));
        }
        for f in &opts.scenario.faults {
            // Validated by Scenario::from_toml.
            let _ = sim.inject(*f);
        }
        let r0 = cao2019::reference(0.0);
        let (e0, _, _) = cao2019::reference_euler(0.0);
        sim.reset(
            r0.rates_rad_s * opts.scenario.reference_scale,
            e0 * opts.scenario.reference_scale,
        );
        Self {
            b_nominal: *ControlModel::from_airframe(&af).b(),
            af,
            sim,
            mixer: PseudoInverse,
            opts,
            mode: SitlMode::Auto,
            integ: Vec3::zeros(),
            offboard_rates: None,
            offboard_att: None,
            last_setpoint_s: f64::NEG_INFINITY,
            cmd: SurfaceVec::zeros(),
            unattained: Vec3::zeros(),
            setpoint: Vec3::zeros(),
            ref_att: Vec3::zeros(),
        }
    }

    pub fn t_s(&self) -> f64 {
        self.sim.state().t_s
    }

    pub fn mode(&self) -> SitlMode {
        self.mode
    }

    pub fn sim(&self) -> &Simulator {
        &self.sim
    }

    /// The simulator, for fault injection and clearing.
    pub fn sim_mut(&mut self) -> &mut Simulator {
        &mut self.sim
    }

    pub fn airframe(&self) -> &Airframe {
        &self.af
    }

    pub fn options(&self) -> &SitlOptions {
        &self.opts
    }

    /// Surface commands of the last step (rad).
    pub fn command_rad(&self) -> &SurfaceVec {
        &self.cmd
    }

    /// Rate setpoint tracked in the last step (rad/s, FRD).
    pub fn setpoint_rad_s(&self) -> &Vec3 {
        &self.setpoint
    }

    /// Scripted attitude of the last step (Euler ZYX, rad).
    pub fn reference_euler_rad(&self) -> &Vec3 {
        &self.ref_att
    }

    fn scripted(&self, t: f64) -> (Vec3, Vec3, Vec3) {
        let k = self.opts.scenario.reference_scale;
        let r = cao2019::reference(t);
        let (e, _, _) = cao2019::reference_euler(t);
        (r.rates_rad_s * k, r.rates_dot_rad_s2 * k, e * k)
    }

    /// Enter OFFBOARD; refused (false) unless a setpoint arrived within `offboard_timeout_s`.
    pub fn request_offboard(&mut self) -> bool {
        if self.t_s() - self.last_setpoint_s > self.opts.offboard_timeout_s {
            return false;
        }
        self.mode = SitlMode::Offboard;
        true
    }

    pub fn set_auto(&mut self) {
        self.mode = SitlMode::Auto;
    }

    /// A setpoint at the current time: body rates (rad/s, FRD) if given, else an attitude
    /// quaternion (w, x, y, z; normalised here), else only its arrival counts.
    pub fn setpoint(&mut self, rates_rad_s: Option<Vec3>, quat_wxyz: Option<[f32; 4]>) {
        self.last_setpoint_s = self.t_s();
        if let Some(r) = rates_rad_s {
            self.offboard_rates = Some(r);
            self.offboard_att = None;
        } else if let Some(q) = quat_wxyz {
            self.offboard_att = Some(UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                q[0] as f64,
                q[1] as f64,
                q[2] as f64,
                q[3] as f64,
            )));
            self.offboard_rates = None;
        }
    }

    /// One physics step of [`PHYSICS_DT_S`]: the OFFBOARD timeout, the rate law, the mixer
    /// and the simulator.
    pub fn step(&mut self) -> StepSample {
        let t = self.t_s();
        let st = *self.sim.state();
        let (x_script, xd_script, e_script) = self.scripted(t);
        self.ref_att = e_script;
        let fell_back = self.mode == SitlMode::Offboard
            && t - self.last_setpoint_s > self.opts.offboard_timeout_s;
        if fell_back {
            self.mode = SitlMode::Auto;
            self.offboard_rates = None;
            self.offboard_att = None;
        }
        let (x_r, xd_r) = match self.mode {
            SitlMode::Auto => (x_script, xd_script),
            SitlMode::Offboard => match (self.offboard_rates, self.offboard_att) {
                (Some(r), _) => (r, Vec3::zeros()),
                (None, Some(q)) => (
                    (st.attitude.inverse() * q).scaled_axis() * 5.0,
                    Vec3::zeros(),
                ),
                _ => (x_script, xd_script),
            },
        };
        self.setpoint = x_r;
        self.rate_law(&x_r, &xd_r, &st.gyro_rad_s);
        self.sim.step(&self.cmd, PHYSICS_DT_S);
        StepSample {
            t_s: t,
            rates_rad_s: st.rates_rad_s,
            scripted_rad_s: x_script,
            mode: self.mode,
            fell_back,
        }
    }

    /// PI law with feed-forward and conditional anti-windup, mixed and clipped.
    fn rate_law(&mut self, x_r: &Vec3, xd_r: &Vec3, y: &Vec3) {
        let e = x_r - y;
        for i in 0..3 {
            if self.unattained[i].abs() < 1e-9 {
                self.integ[i] += e[i] * PHYSICS_DT_S;
            }
        }
        let v = xd_r + e * self.opts.kp_1_s + self.integ * self.opts.ki_1_s2;
        let lim = *self.sim.limits_rad();
        let a = self.mixer.allocate(
            &v,
            &self.b_nominal,
            &SurfaceBounds {
                lo_rad: -lim,
                hi_rad: lim,
            },
        );
        self.cmd = a.u_rad;
        self.unattained = a.unattained_rad_s2;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenario_keys_are_validated_with_their_ranges() {
        let af = Airframe::cao2019();
        let s = Scenario::from_toml("servo_deadband_rad = 0.004\n", &af).expect("valid");
        assert_eq!(s.servo_deadband_rad, 0.004);
        assert_eq!(
            s.plant_perturbation, 0.1,
            "the default plant is not the model"
        );
        for (text, key) in [
            ("servo_deadband_rad = 0.2\n", "servo_deadband_rad"),
            ("servo_deadband_rad = -0.001\n", "servo_deadband_rad"),
            ("plant_perturbation = 0.6\n", "plant_perturbation"),
            ("turbulence_wind_6m_m_s = 100.0\n", "turbulence_wind_6m_m_s"),
        ] {
            let e = Scenario::from_toml(text, &af).expect_err(text);
            assert!(e.contains(key), "{text}: {e}");
        }
    }
}
