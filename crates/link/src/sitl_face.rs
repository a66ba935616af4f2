//! The built-in SITL autopilot (`mavftc sitl`): the seed-000 airframe flown by an
//! autopilot of its own, with a MAVLink face. Sans-IO: the caller owns sockets and clocks.
//!
//! Physics at 1 kHz (`PHYSICS_DT_S`): [`Simulator`] with the airframe's real actuators.
//! Autopilot: per axis a PI rate controller with feed-forward of ẋ_r and conditional
//! anti-windup, `v = ẋ_r + kp (x_r − y) + ki ∫(x_r − y)` (rad/s²), mixed to the surfaces by
//! the fixed pseudo-inverse of the nominal B and clipped to the limits. The rate reference
//! `x_r` is, in AUTO (custom mode 0), the seed-000 §5 attitude profile scaled by
//! `reference_scale`; in OFFBOARD (custom mode 1, entered with MAV_CMD_DO_SET_MODE) the body
//! rates of the last SET_ATTITUDE_TARGET (or an attitude target tracked with a P law). If no
//! setpoint arrives for `offboard_timeout_s` the autopilot falls back to AUTO and says so.
//!
//! Telemetry (all at 250 Hz unless changed by MAV_CMD_SET_MESSAGE_INTERVAL): ATTITUDE (true
//! attitude, as a perfect estimator would give; rates = gyro), HIGHRES_IMU (gyro after
//! faults and noise), SERVO_OUTPUT_RAW (commanded outputs through the servo calibration),
//! ATTITUDE_TARGET (the rate setpoint tracked), SYS_STATUS (1 Hz), HEARTBEAT (1 Hz, fixed
//! wing, custom-mode marker), FTC_FAULT_TRUTH (10 Hz: the injected faults).
//!
//! Fault injection: MAV_CMD_INJECT_FAILURE (PX4's units and types, mapped in
//! [`SitlAutopilot::inject_failure`]), MAV_CMD_FTC_INJECT_FAULT (parametric), and scenario
//! files ([`Scenario`]). Every injection is acknowledged (COMMAND_ACK) and reported by
//! STATUSTEXT; a refused one gets MAV_RESULT_DENIED and the reason in STATUSTEXT.

use super::dialect::MavMessage;
use super::mapping::{self, ids, Inbound, TruthSlot};
use mavftc_core::allocate::pinv::PseudoInverse;
use mavftc_core::allocate::{Allocator, SurfaceBounds};
use mavftc_core::model::ControlModel;
use mavftc_core::reference::cao2019;
use mavftc_sitl::actuator::ActuatorModel;
use mavftc_sitl::disturbance::DisturbanceConfig;
use mavftc_sitl::fault::{Fault, FaultSpec, GyroFault, SurfaceFault};
use mavftc_sitl::kinematics::quat_from_euler;
use mavftc_sitl::profile::Profile;
use mavftc_sitl::sim::{SimConfig, Simulator};
use mavftc_sitl::{Airframe, SurfaceVec, Vec3};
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

impl Default for Scenario {
    fn default() -> Self {
        Self {
            sigma_rad_s2: default_sigma(),
            gyro_noise_std_rad_s: default_noise(),
            reference_scale: default_scale(),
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
    pub fn load(path: &Path, af: &Airframe) -> Result<Self, ScenarioError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: p.clone(),
            source,
        })?;
        Self::from_toml(&text, af).map_err(|message| ScenarioError::Invalid { path: p, message })
    }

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
        let limits: Vec<f64> = af.surfaces.iter().map(|x| x.limit_rad).collect();
        for (i, f) in s.faults.iter().enumerate() {
            f.validate(&limits, 0.0)
                .map_err(|e| format!("fault[{i}]: {e}"))?;
        }
        if s.faults.len() > mavftc_sitl::fault::MAX_FAULTS {
            return Err(format!("at most {} faults", mavftc_sitl::fault::MAX_FAULTS));
        }
        Ok(s)
    }
}

/// SITL autopilot options.
#[derive(Debug, Clone)]
pub struct SitlOptions {
    pub seed: u64,
    pub scenario: Scenario,
    pub stream_rate_hz: f64,
    pub offboard_timeout_s: f64,
    pub kp_1_s: f64,
    pub ki_1_s2: f64,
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
        }
    }
}

/// Flight mode (custom mode numbers).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SitlMode {
    Auto = 0,
    Offboard = 1,
}

#[derive(Debug, Clone, Copy)]
struct Stream {
    id: u32,
    period_s: f64,
    next_s: f64,
}

/// Tracking statistics (for the demo and the end-to-end tests).
#[derive(Debug, Clone, Copy, Default)]
pub struct TrackStats {
    pub samples: u64,
    pub sum_sq: Vec3,
}

impl TrackStats {
    pub fn rmse(&self) -> Vec3 {
        (self.sum_sq / self.samples.max(1) as f64).map(f64::sqrt)
    }
}

/// The SITL autopilot.
pub struct SitlAutopilot {
    af: Airframe,
    sim: Simulator,
    b_nominal: mavftc_sitl::Effectiveness,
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
    streams: Vec<Stream>,
    params: Vec<(&'static str, f32)>,
    /// Tracking error of the rate loop's reference (the scripted profile) after t = 2 s.
    pub track: TrackStats,
    pub lockstep_waiting: bool,
    /// Lockstep: the time (ms since boot, as in HIGHRES_IMU.time_usec / 1000) of the IMU
    /// sample being waited on. Only a SET_ATTITUDE_TARGET whose `time_boot_ms` equals it (the
    /// companion stamps each setpoint with the time of the sample it was computed from)
    /// releases the wait; others are applied but do not release it.
    pub lockstep_sample_ms: u32,
    /// (system, component) of the sender of the message being handled (ACK target).
    pub sender: (u8, u8),
    pub setpoints_received: u64,
    /// Trace at 50 Hz: (t, true rates, scripted reference rates, mode).
    pub trace: Vec<(f64, Vec3, Vec3, u8)>,
}

impl SitlAutopilot {
    pub fn new(af: Airframe, opts: SitlOptions) -> Self {
        let cfg = SimConfig {
            actuators: ActuatorModel::Real,
            disturbance: (opts.scenario.sigma_rad_s2 > 0.0).then(|| DisturbanceConfig {
                sigma_rad_s2: opts.scenario.sigma_rad_s2,
                ..Default::default()
            }),
            gyro_noise_std_rad_s: opts.scenario.gyro_noise_std_rad_s,
            seed: opts.seed,
        };
        let mut sim = Simulator::new(&af, &cfg);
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
        let period = 1.0 / opts.stream_rate_hz;
        let streams = [
            ids::ATTITUDE,
            ids::HIGHRES_IMU,
            ids::SERVO_OUTPUT_RAW,
            ids::ATTITUDE_TARGET,
        ]
        .iter()
        .map(|&id| Stream {
            id,
            period_s: period,
            next_s: 0.0,
        })
        .chain([
            Stream {
                id: ids::SYS_STATUS,
                period_s: 1.0,
                next_s: 0.0,
            },
            Stream {
                id: 0,
                period_s: 1.0,
                next_s: 0.0,
            },
            Stream {
                id: 43004,
                period_s: 0.1,
                next_s: 0.0,
            },
        ])
        .collect();
        let params = vec![
            ("FTC_KP", opts.kp_1_s as f32),
            ("FTC_KI", opts.ki_1_s2 as f32),
            ("FTC_OFFB_TO", opts.offboard_timeout_s as f32),
            ("FTC_REF_SCALE", opts.scenario.reference_scale as f32),
        ];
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
            streams,
            params,
            track: TrackStats::default(),
            lockstep_waiting: false,
            lockstep_sample_ms: 0,
            sender: (0, 0),
            setpoints_received: 0,
            trace: Vec::new(),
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

    fn scripted(&self, t: f64) -> (Vec3, Vec3, Vec3) {
        let k = self.opts.scenario.reference_scale;
        let r = cao2019::reference(t);
        let (e, _, _) = cao2019::reference_euler(t);
        (r.rates_rad_s * k, r.rates_dot_rad_s2 * k, e * k)
    }

    /// One physics step of `PHYSICS_DT_S`; emits STATUSTEXT on an offboard-loss failsafe.
    pub fn step(&mut self, out: &mut Vec<MavMessage>) {
        let t = self.t_s();
        let st = *self.sim.state();
        let (x_script, xd_script, e_script) = self.scripted(t);
        self.ref_att = e_script;
        if self.mode == SitlMode::Offboard
            && t - self.last_setpoint_s > self.opts.offboard_timeout_s
        {
            self.mode = SitlMode::Auto;
            self.offboard_rates = None;
            self.offboard_att = None;
            out.push(mapping::status_text(
                4,
                &format!(
                    "SITL: offboard setpoints lost > {:.0} ms, back to AUTO",
                    self.opts.offboard_timeout_s * 1e3
                ),
            ));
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
        let e = x_r - st.gyro_rad_s;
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
        let k = (t / PHYSICS_DT_S).round() as u64;
        if k % 20 == 0 && self.trace.len() < 1_000_000 {
            self.trace
                .push((t, st.rates_rad_s, x_script, self.mode as u8));
        }
        if t >= 2.0 {
            let err = st.rates_rad_s - x_script;
            self.track.samples += 1;
            self.track.sum_sq += err.component_mul(&err);
        }
        self.sim.step(&self.cmd, PHYSICS_DT_S);
    }

    /// Time since boot (ms), truncated from the same µs value the HIGHRES_IMU stream carries.
    fn boot_ms(&self) -> u32 {
        ((self.t_s() * 1e6).round() as u64 / 1000) as u32
    }

    /// Start a lockstep wait for the IMU sample just sent (at the current time).
    pub fn begin_lockstep_wait(&mut self) {
        self.lockstep_waiting = true;
        self.lockstep_sample_ms = self.boot_ms();
    }

    /// Whether the SITL has ever received a setpoint (lockstep starts on the first one).
    pub fn has_setpoint(&self) -> bool {
        self.setpoints_received > 0
    }

    /// The current telemetry, once, whatever is due (heartbeat, IMU, attitude, servos,
    /// target): repeated while lockstep holds t = 0 waiting for a companion.
    pub fn snapshot(&mut self, out: &mut Vec<MavMessage>) {
        let saved: Vec<f64> = self.streams.iter().map(|s| s.next_s).collect();
        for s in self.streams.iter_mut() {
            s.next_s = f64::NEG_INFINITY;
        }
        self.streams_due(out);
        for (s, n) in self.streams.iter_mut().zip(saved) {
            s.next_s = n;
        }
    }

    /// Telemetry due at the current simulation time.
    pub fn streams_due(&mut self, out: &mut Vec<MavMessage>) -> bool {
        let t = self.t_s();
        let mut imu_sent = false;
        let st = *self.sim.state();
        let time_us = (t * 1e6).round() as u64;
        for i in 0..self.streams.len() {
            let s = self.streams[i];
            if s.period_s <= 0.0 || t + 1e-9 < s.next_s {
                continue;
            }
            self.streams[i].next_s =
                s.next_s + s.period_s * ((t - s.next_s) / s.period_s).floor().max(0.0) + s.period_s;
            match s.id {
                ids::ATTITUDE => out.push(mapping::attitude(
                    self.boot_ms(),
                    &st.euler_rad(),
                    &st.gyro_rad_s,
                )),
                ids::HIGHRES_IMU => {
                    out.push(mapping::highres_imu(time_us, &st.gyro_rad_s));
                    imu_sent = true;
                }
                ids::SERVO_OUTPUT_RAW => {
                    let mut pwm = [0u16; 16];
                    for (j, sf) in self.af.surfaces.iter().enumerate() {
                        let ch = sf.servo.channel as usize;
                        if ch >= 1 && ch <= 16 {
                            pwm[ch - 1] = sf.servo.rad_to_us(self.cmd[j]).round() as u16;
                        }
                    }
                    out.push(mapping::servo_output_raw(time_us, &pwm));
                }
                ids::ATTITUDE_TARGET => {
                    let q = quat_from_euler(&self.ref_att).into_inner();
                    out.push(mapping::attitude_target(
                        self.boot_ms(),
                        [q.w as f32, q.i as f32, q.j as f32, q.k as f32],
                        &self.setpoint,
                    ));
                }
                ids::SYS_STATUS => out.push(mapping::sys_status(
                    !self
                        .sim
                        .faults()
                        .iter(t)
                        .any(|(f, g)| g > 0.5 && matches!(f.fault, Fault::Gyro { .. })),
                    10,
                )),
                0 => out.push(mapping::sitl_heartbeat(self.mode as u32, true)),
                43004 => out.push(self.truth()),
                _ => {}
            }
        }
        imu_sent
    }

    fn truth(&self) -> MavMessage {
        let t = self.t_s();
        let mut slots = Vec::with_capacity(4);
        for (f, _) in self.sim.faults().iter(t) {
            if t < f.onset_s {
                continue;
            }
            // (unit, index, FTC_FAULT_KIND, magnitude in the kind's unit)
            let (unit, index, kind, magnitude) = match f.fault {
                Fault::Surface { index, fault } => {
                    let (kind, mag) = match fault {
                        SurfaceFault::Stuck { angle_rad } => (1u8, angle_rad.unwrap_or(f64::NAN)),
                        SurfaceFault::HardOver { positive } => {
                            (2, if positive { 1.0 } else { -1.0 })
                        }
                        SurfaceFault::Float => (3, 0.0),
                        SurfaceFault::LossOfEffectiveness { eta } => (4, eta),
                        SurfaceFault::Bias { bias_rad } => (5, bias_rad),
                    };
                    (0u8, index as u8, kind, mag)
                }
                Fault::Gyro { axis, fault } => {
                    let (kind, mag) = match fault {
                        GyroFault::Bias { bias_rad_s } => (5u8, bias_rad_s),
                        GyroFault::Drift { rate_rad_s2 } => (6, rate_rad_s2),
                        GyroFault::Scale { factor } => (7, factor),
                        GyroFault::Stuck => (8, f64::NAN),
                        GyroFault::Noise { std_rad_s } => (9, std_rad_s),
                    };
                    (1, axis as u8, kind, mag)
                }
                Fault::Additive { .. } => (2, 0, 10, f64::NAN),
            };
            slots.push(TruthSlot {
                unit,
                index,
                kind,
                profile: profile_code(&f.profile),
                onset_s: f.onset_s,
                magnitude,
            });
        }
        mapping::fault_truth((t * 1e6).round() as u64, &slots)
    }

    fn ack(&self, command: u32, result: u8, out: &mut Vec<MavMessage>) {
        if let Some(m) = mapping::command_ack(command, result, self.sender) {
            out.push(m);
        }
    }

    fn refuse(&self, command: u32, why: &str, out: &mut Vec<MavMessage>) {
        self.ack(command, ids::RESULT_DENIED, out);
        out.push(mapping::status_text(4, &format!("SITL: refused: {why}")));
    }

    fn inject(&mut self, command: u32, spec: FaultSpec, out: &mut Vec<MavMessage>) {
        match self.sim.inject(spec) {
            Ok(_) => {
                self.ack(command, ids::RESULT_ACCEPTED, out);
                out.push(mapping::status_text(
                    4,
                    &format!(
                        "SITL t={:.1}s fault: {}",
                        spec.onset_s,
                        short(&self.af, &spec)
                    ),
                ));
            }
            Err(e) => self.refuse(command, &e.to_string(), out),
        }
    }

    /// MAV_CMD_INJECT_FAILURE (PX4 semantics) mapped onto the fault library:
    ///
    /// | unit | type | fault |
    /// |---|---|---|
    /// | SENSOR_GYRO (0), instance 1..3 = axis p/q/r (0 = p) | off | reads 0 (scale 0) |
    /// | | stuck | stuck |
    /// | | garbage | noise 0.5 rad/s |
    /// | | wrong | bias 0.2 rad/s |
    /// | | slow | drift 0.02 rad/s² |
    /// | | intermittent | bias 0.2 rad/s, intermittent 1 s / 50 % |
    /// | SYSTEM_SERVO (102), instance 1..n = surface (0 = first) | off | float |
    /// | | stuck | stuck where it is |
    /// | | garbage | hard-over (positive) |
    /// | | wrong | bias 0.1 rad |
    /// | | slow | loss of effectiveness η = 0.5 |
    /// | | intermittent | stuck, intermittent 1 s / 50 % |
    /// | any | ok | clears every fault |
    ///
    /// `delayed` and other units are answered MAV_RESULT_UNSUPPORTED.
    pub fn inject_failure(&mut self, params: &[f32; 7], out: &mut Vec<MavMessage>) {
        let cmd = ids::CMD_INJECT_FAILURE;
        let (unit, ty, inst) = (params[0], params[1], params[2]);
        if ![unit, ty, inst]
            .iter()
            .all(|x| x.is_finite() && *x >= 0.0 && x.fract() == 0.0)
        {
            return self.refuse(
                cmd,
                "INJECT_FAILURE params must be non-negative integers",
                out,
            );
        }
        let (unit, ty, inst) = (unit as u32, ty as u32, inst as usize);
        if ty == 0 {
            self.sim.clear_faults();
            self.ack(cmd, ids::RESULT_ACCEPTED, out);
            out.push(mapping::status_text(5, "SITL: all faults cleared"));
            return;
        }
        let intermittent = Profile::Intermittent {
            period_s: 1.0,
            duty: 0.5,
        };
        let onset_s = self.t_s();
        let spec = match unit {
            0 => {
                let axis = inst.saturating_sub(1);
                let (fault, profile) = match ty {
                    1 => (GyroFault::Scale { factor: 0.0 }, Profile::Step),
                    2 => (GyroFault::Stuck, Profile::Step),
                    3 => (GyroFault::Noise { std_rad_s: 0.5 }, Profile::Step),
                    4 => (GyroFault::Bias { bias_rad_s: 0.2 }, Profile::Step),
                    5 => (GyroFault::Drift { rate_rad_s2: 0.02 }, Profile::Step),
                    7 => (GyroFault::Bias { bias_rad_s: 0.2 }, intermittent),
                    _ => return self.ack(cmd, ids::RESULT_UNSUPPORTED, out),
                };
                FaultSpec {
                    fault: Fault::Gyro { axis, fault },
                    onset_s,
                    profile,
                }
            }
            102 => {
                let index = inst.saturating_sub(1);
                let (fault, profile) = match ty {
                    1 => (SurfaceFault::Float, Profile::Step),
                    2 => (SurfaceFault::Stuck { angle_rad: None }, Profile::Step),
                    3 => (SurfaceFault::HardOver { positive: true }, Profile::Step),
                    4 => (SurfaceFault::Bias { bias_rad: 0.1 }, Profile::Step),
                    5 => (
                        SurfaceFault::LossOfEffectiveness { eta: 0.5 },
                        Profile::Step,
                    ),
                    7 => (SurfaceFault::Stuck { angle_rad: None }, intermittent),
                    _ => return self.ack(cmd, ids::RESULT_UNSUPPORTED, out),
                };
                FaultSpec {
                    fault: Fault::Surface { index, fault },
                    onset_s,
                    profile,
                }
            }
            _ => return self.ack(cmd, ids::RESULT_UNSUPPORTED, out),
        };
        self.inject(cmd, spec, out);
    }

    /// MAV_CMD_FTC_INJECT_FAULT: unit, index, kind, magnitude, profile, onset delay, profile param.
    pub fn ftc_inject(&mut self, p: &[f32; 7], out: &mut Vec<MavMessage>) {
        let cmd = ids::CMD_FTC_INJECT_FAULT;
        if !p.iter().all(|x| x.is_finite()) {
            return self.refuse(cmd, "FTC_INJECT_FAULT: NaN/Inf parameter", out);
        }
        let (unit, index, kind, mag, prof, delay, pp) = (
            p[0] as u32,
            p[1],
            p[2] as u32,
            p[3] as f64,
            p[4] as u32,
            p[5] as f64,
            p[6] as f64,
        );
        if index < 0.0 || index.fract() != 0.0 {
            return self.refuse(
                cmd,
                "FTC_INJECT_FAULT: index must be a non-negative integer",
                out,
            );
        }
        if delay < 0.0 {
            return self.refuse(cmd, "FTC_INJECT_FAULT: onset delay in the past", out);
        }
        let index = index as usize;
        let w = if pp > 0.0 { pp } else { 1.0 };
        let profile = match prof {
            0 => Profile::Step,
            1 => Profile::Pulse { width_s: w },
            2 => Profile::Oscillatory { omega_rad_s: w },
            3 => Profile::Triangular { period_s: w },
            4 => Profile::Sigmoidal { omega_rad_s: w },
            5 => Profile::Incipient { omega_rad_s: w },
            6 => Profile::Intermittent {
                period_s: w,
                duty: 0.5,
            },
            _ => return self.refuse(cmd, "FTC_INJECT_FAULT: unknown profile", out),
        };
        let fault = match unit {
            0 => Fault::Surface {
                index,
                fault: match kind {
                    1 => SurfaceFault::Stuck {
                        angle_rad: if mag.is_nan() || mag == 0.0 {
                            None
                        } else {
                            Some(mag)
                        },
                    },
                    2 => SurfaceFault::HardOver {
                        positive: mag >= 0.0,
                    },
                    3 => SurfaceFault::Float,
                    4 => SurfaceFault::LossOfEffectiveness { eta: mag },
                    5 => SurfaceFault::Bias { bias_rad: mag },
                    _ => {
                        return self.refuse(
                            cmd,
                            "FTC_INJECT_FAULT: kind not valid for a surface",
                            out,
                        )
                    }
                },
            },
            1 => Fault::Gyro {
                axis: index,
                fault: match kind {
                    5 => GyroFault::Bias { bias_rad_s: mag },
                    6 => GyroFault::Drift { rate_rad_s2: mag },
                    7 => GyroFault::Scale { factor: mag },
                    8 => GyroFault::Stuck,
                    9 => GyroFault::Noise { std_rad_s: mag },
                    _ => {
                        return self.refuse(cmd, "FTC_INJECT_FAULT: kind not valid for a gyro", out)
                    }
                },
            },
            2 => {
                let mut f = [0.0; 3];
                if index > 2 {
                    return self.refuse(cmd, "FTC_INJECT_FAULT: additive axis must be 0..2", out);
                }
                f[index] = mag;
                Fault::Additive {
                    fault: mavftc_sitl::fault::AdditiveFault::Constant { f_rad_s2: f },
                }
            }
            _ => return self.refuse(cmd, "FTC_INJECT_FAULT: unknown unit", out),
        };
        self.inject(
            cmd,
            FaultSpec {
                fault,
                onset_s: self.t_s() + delay,
                profile,
            },
            out,
        );
    }

    /// Handle one message from a GCS or companion.
    pub fn on_message(&mut self, msg: &Inbound, out: &mut Vec<MavMessage>) {
        match msg {
            Inbound::Command {
                command, params, ..
            } => match *command {
                ids::CMD_INJECT_FAILURE => self.inject_failure(params, out),
                ids::CMD_FTC_INJECT_FAULT => self.ftc_inject(params, out),
                ids::CMD_FTC_CLEAR_FAULTS => {
                    self.sim.clear_faults();
                    self.ack(*command, ids::RESULT_ACCEPTED, out);
                    out.push(mapping::status_text(5, "SITL: all faults cleared"));
                }
                ids::CMD_DO_SET_MODE => {
                    let m = params[1];
                    if m == 1.0 {
                        if self.t_s() - self.last_setpoint_s > self.opts.offboard_timeout_s {
                            return self.refuse(
                                *command,
                                "OFFBOARD needs a setpoint stream first",
                                out,
                            );
                        }
                        self.mode = SitlMode::Offboard;
                        self.ack(*command, ids::RESULT_ACCEPTED, out);
                        out.push(mapping::status_text(5, "SITL: mode OFFBOARD"));
                    } else if m == 0.0 {
                        self.mode = SitlMode::Auto;
                        self.ack(*command, ids::RESULT_ACCEPTED, out);
                        out.push(mapping::status_text(5, "SITL: mode AUTO"));
                    } else {
                        self.refuse(*command, "unknown custom mode (0 AUTO, 1 OFFBOARD)", out);
                    }
                }
                ids::CMD_SET_MESSAGE_INTERVAL => {
                    let (id, us) = (params[0], params[1]);
                    if !(id.is_finite() && us.is_finite()) {
                        return self.refuse(*command, "SET_MESSAGE_INTERVAL: NaN", out);
                    }
                    let id = id as u32;
                    match self.streams.iter_mut().find(|s| s.id == id) {
                        Some(s) => {
                            let period = if us < 0.0 {
                                0.0
                            } else if us == 0.0 {
                                1.0 / self.opts.stream_rate_hz
                            } else {
                                (us as f64 * 1e-6).max(1e-3)
                            };
                            // Keep the phase when the period is unchanged, and put a new
                            // period on its own grid, so that a request's wall-clock arrival
                            // does not shift the streams (lockstep determinism).
                            if period != s.period_s {
                                s.period_s = period;
                                if period > 0.0 {
                                    let t = self.sim.state().t_s;
                                    s.next_s = (t / period).ceil() * period;
                                }
                            }
                            self.ack(*command, ids::RESULT_ACCEPTED, out);
                        }
                        None => {
                            self.refuse(*command, "SET_MESSAGE_INTERVAL: message not streamed", out)
                        }
                    }
                }
                c => self.ack(c, ids::RESULT_UNSUPPORTED, out),
            },
            Inbound::SetAttitudeTarget {
                time_us,
                rates_rad_s,
                quat,
                ..
            } => {
                self.last_setpoint_s = self.t_s();
                self.setpoints_received += 1;
                if self.lockstep_waiting && (*time_us / 1000) as u32 == self.lockstep_sample_ms {
                    self.lockstep_waiting = false;
                }
                if let Some(r) = rates_rad_s {
                    self.offboard_rates = Some(*r);
                    self.offboard_att = None;
                } else if let Some(q) = quat {
                    self.offboard_att =
                        Some(UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                            q[0] as f64,
                            q[1] as f64,
                            q[2] as f64,
                            q[3] as f64,
                        )));
                    self.offboard_rates = None;
                }
            }
            Inbound::ParamRequestList => {
                let n = self.params.len() as u16;
                for (i, (id, v)) in self.params.iter().enumerate() {
                    out.push(mapping::param_value(id, *v, i as u16, n));
                }
            }
            Inbound::ParamRequestRead { id, index } => {
                let n = self.params.len() as u16;
                let found = if *index >= 0 {
                    self.params
                        .get(*index as usize)
                        .map(|p| (*index as usize, p))
                } else {
                    self.params.iter().enumerate().find(|(_, p)| p.0 == id)
                };
                if let Some((i, (pid, v))) = found {
                    out.push(mapping::param_value(pid, *v, i as u16, n));
                }
            }
            _ => {}
        }
    }
}

fn profile_code(p: &Profile) -> u8 {
    match p {
        Profile::Step => 0,
        Profile::Pulse { .. } => 1,
        Profile::Oscillatory { .. } => 2,
        Profile::Triangular { .. } => 3,
        Profile::Sigmoidal { .. } => 4,
        Profile::Incipient { .. } => 5,
        Profile::Intermittent { .. } => 6,
    }
}

/// Short human text (fits STATUSTEXT's 50 bytes with its prefix).
pub fn short(af: &Airframe, f: &FaultSpec) -> String {
    let name = |i: usize| af.surfaces.get(i).map(|s| s.name.as_str()).unwrap_or("?");
    match f.fault {
        Fault::Surface { index, fault } => match fault {
            SurfaceFault::Stuck { angle_rad: Some(a) } => {
                format!("{} stuck {a:.2}rad", name(index))
            }
            SurfaceFault::Stuck { angle_rad: None } => format!("{} stuck", name(index)),
            SurfaceFault::HardOver { positive } => {
                format!(
                    "{} hardover{}",
                    name(index),
                    if positive { "+" } else { "-" }
                )
            }
            SurfaceFault::Float => format!("{} float", name(index)),
            SurfaceFault::LossOfEffectiveness { eta } => format!("{} eta {eta:.2}", name(index)),
            SurfaceFault::Bias { bias_rad } => format!("{} bias {bias_rad:.2}rad", name(index)),
        },
        Fault::Gyro { axis, fault } => {
            let a = ["p", "q", "r"][axis.min(2)];
            match fault {
                GyroFault::Bias { bias_rad_s } => format!("gyro {a} bias {bias_rad_s:.3}"),
                GyroFault::Drift { rate_rad_s2 } => format!("gyro {a} drift {rate_rad_s2:.3}"),
                GyroFault::Scale { factor } => format!("gyro {a} scale {factor:.2}"),
                GyroFault::Stuck => format!("gyro {a} stuck"),
                GyroFault::Noise { std_rad_s } => format!("gyro {a} noise {std_rad_s:.3}"),
            }
        }
        Fault::Additive { .. } => "additive moment".into(),
    }
}
