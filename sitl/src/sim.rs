//! The simulated vehicle: plant + actuators + faults + disturbance + gyro.
//!
//! One [`Simulator::step`] of `dt_s` (s): surface commands (rad) → command-side faults →
//! the servos' command deadband (if set) → actuators → backlash (if set) → position-side
//! faults → effective deflections; the plant (eq. 3) is integrated
//! by RK4 with the deflections, the additive fault `E f` and the disturbance `r` held at
//! their values over the step (faults evaluated at mid-step, the disturbance at the step's
//! start); the attitude (body → NED quaternion) is propagated with the mean of the start
//! and end rates; then the gyro is sampled: true rates → gyro faults → white noise.
//! Then the accelerometer and magnetometer are sampled at the true state ([`crate::imu`]) and
//! the attitude estimator ([`crate::ahrs`]) steps on the measured gyro, accelerometer and
//! compass: [`SimState::attitude_est`] is what an autopilot would report; with
//! `SimConfig::attitude_estimate` false it is the truth (for reproductions of the paper).
//! Everything is deterministic for a given seed, configuration and sequence of steps.

use crate::actuator::{ActuatorBank, ActuatorModel};
use crate::ahrs::{Ahrs, AhrsInput, AhrsParams};
use crate::disturbance::{gauss, Disturbance, DisturbanceConfig};
use crate::fault::{FaultError, FaultSet, FaultSpec};
use crate::imu::{Imu, ImuConfig};
use crate::kinematics;
use crate::perturb::Backlash;
use crate::plant::Plant;
use crate::turbulence::{Dryden, DrydenConfig};
use crate::{Airframe, SurfaceVec, Vec3};
use nalgebra::UnitQuaternion;
use rand::rngs::StdRng;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

/// Simulation options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    pub actuators: ActuatorModel,
    /// Disturbance; `None` = no disturbance.
    pub disturbance: Option<DisturbanceConfig>,
    /// White gyro noise standard deviation per axis (rad/s).
    pub gyro_noise_std_rad_s: f64,
    /// Seed of every random process of this vehicle.
    pub seed: u64,
    /// Report the attitude estimated from the measured sensors (true) or the truth (false).
    #[serde(default = "yes")]
    pub attitude_estimate: bool,
    /// Accelerometer and magnetometer.
    #[serde(default)]
    pub imu: ImuConfig,
    /// Attitude-estimator gains.
    #[serde(default)]
    pub ahrs: AhrsParams,
    /// Continuous Dryden turbulence ([`crate::turbulence`]); `None` = still air.
    #[serde(default)]
    pub turbulence: Option<DrydenConfig>,
    /// Depth d ∈ [0, 1) of the turbulence's slow intensity variation: the gust is scaled by
    /// `1 + d sin(2π t / TURBULENCE_PERIOD_S + φ)` (φ from the seed); 0 = stationary.
    #[serde(default)]
    pub turbulence_modulation: f64,
}

/// Period of the turbulence intensity variation (s).
pub const TURBULENCE_PERIOD_S: f64 = 600.0;

fn yes() -> bool {
    true
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            actuators: ActuatorModel::Real,
            disturbance: None,
            gyro_noise_std_rad_s: 0.0,
            seed: 0,
            attitude_estimate: true,
            imu: ImuConfig::default(),
            ahrs: AhrsParams::default(),
            turbulence: None,
            turbulence_modulation: 0.0,
        }
    }
}

/// What the simulator exposes after each step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimState {
    /// Simulation time (s).
    pub t_s: f64,
    /// True body rates (rad/s, FRD).
    pub rates_rad_s: Vec3,
    /// Gyro measurement (rad/s, FRD), after gyro faults and noise.
    pub gyro_rad_s: Vec3,
    /// True attitude body → NED (for scoring; not what an autopilot reports).
    pub attitude: UnitQuaternion<f64>,
    /// Estimated attitude body → NED (the truth when the estimator is off).
    pub attitude_est: UnitQuaternion<f64>,
    /// Measured specific force (m/s², FRD).
    pub accel_m_s2: Vec3,
    /// Actual surface positions (rad).
    pub surfaces_rad: SurfaceVec,
    /// Effective (aerodynamic) deflections (rad).
    pub effective_rad: SurfaceVec,
    /// The additive fault applied over the last step (rad/s²).
    pub additive_fault_rad_s2: Vec3,
    /// The disturbance applied over the last step (rad/s²).
    pub disturbance_rad_s2: Vec3,
}

impl SimState {
    /// True Euler ZYX angles (rad).
    pub fn euler_rad(&self) -> Vec3 {
        kinematics::euler_from_quat(&self.attitude)
    }

    /// Estimated Euler ZYX angles (rad): what the autopilot reports.
    pub fn euler_est_rad(&self) -> Vec3 {
        kinematics::euler_from_quat(&self.attitude_est)
    }
}

#[derive(Debug, Clone)]
pub struct Simulator {
    plant: Plant,
    actuators: ActuatorBank,
    faults: FaultSet,
    disturbance: Option<Disturbance>,
    noise_std_rad_s: f64,
    rng: StdRng,
    imu: Imu,
    ahrs: Option<Ahrs>,
    backlash: Backlash,
    /// The servos' command deadband: the same hysteresis as backlash, on the command before
    /// the servo (a servo ignores a command change inside its deadband).
    deadband: Backlash,
    /// The gust generator, the modulation depth and phase (rad).
    turbulence: Option<(Dryden, f64, f64)>,
    limits_rad: SurfaceVec,
    limit_list: Vec<f64>,
    state: SimState,
}

impl Simulator {
    /// A simulator at rest at t = 0 with level attitude; see [`Self::reset`].
    pub fn new(af: &Airframe, cfg: &SimConfig) -> Self {
        let actuators = ActuatorBank::new(af, cfg.actuators);
        Self {
            plant: Plant::new(af),
            limits_rad: actuators.limits_rad(),
            limit_list: af
                .surfaces
                .iter()
                .map(|s| {
                    if cfg.actuators == ActuatorModel::Ideal {
                        f64::INFINITY
                    } else {
                        s.limit_rad
                    }
                })
                .collect(),
            actuators,
            faults: FaultSet::new(),
            disturbance: cfg
                .disturbance
                .filter(|d| d.sigma_rad_s2 > 0.0)
                .map(|d| Disturbance::new(&d, cfg.seed)),
            noise_std_rad_s: cfg.gyro_noise_std_rad_s,
            rng: StdRng::seed_from_u64(cfg.seed ^ 0x6779_726f_6e6f_6973),
            imu: Imu::new(&cfg.imu, cfg.seed),
            backlash: Backlash::new(SurfaceVec::zeros()),
            deadband: Backlash::new(SurfaceVec::zeros()),
            turbulence: cfg.turbulence.map(|t| {
                // φ from the seed; the gust stream has its own seed.
                let phase = (cfg.seed % 6283) as f64 * 1e-3;
                (
                    Dryden::new(&t, cfg.seed ^ 0x6472_7964_656e),
                    cfg.turbulence_modulation,
                    phase,
                )
            }),
            ahrs: cfg
                .attitude_estimate
                .then(|| Ahrs::new(&cfg.ahrs, UnitQuaternion::identity())),
            state: SimState {
                t_s: 0.0,
                rates_rad_s: Vec3::zeros(),
                gyro_rad_s: Vec3::zeros(),
                attitude: UnitQuaternion::identity(),
                attitude_est: UnitQuaternion::identity(),
                accel_m_s2: Vec3::new(0.0, 0.0, -crate::imu::G_M_S2),
                surfaces_rad: SurfaceVec::zeros(),
                effective_rad: SurfaceVec::zeros(),
                additive_fault_rad_s2: Vec3::zeros(),
                disturbance_rad_s2: Vec3::zeros(),
            },
        }
    }

    /// A simulator flying `af` perturbed at `level` with `seed` ([`crate::perturb`]: the
    /// drawn airframe and its backlash); level 0 flies `af` itself.
    pub fn perturbed(
        af: &Airframe,
        cfg: &SimConfig,
        level: f64,
        seed: u64,
    ) -> Result<Self, crate::AirframeError> {
        let p = crate::perturb::perturb(af, level, seed)?;
        let mut sim = Self::new(&p.airframe, cfg);
        sim.set_backlash(&p.backlash_rad);
        Ok(sim)
    }

    /// Set the initial rates (rad/s) and attitude (Euler ZYX, rad); the gyro reads the rates
    /// and the attitude estimator is aligned at the true attitude.
    pub fn reset(&mut self, rates_rad_s: Vec3, euler_rad: Vec3) {
        self.state.rates_rad_s = rates_rad_s;
        self.state.gyro_rad_s = rates_rad_s;
        self.state.attitude = kinematics::quat_from_euler(&euler_rad);
        self.state.attitude_est = self.state.attitude;
        if let Some(a) = self.ahrs.as_mut() {
            a.reset(self.state.attitude);
        }
    }

    /// Give the surfaces mechanical play after the servo (rad per surface; module
    /// [`crate::perturb`]); surface faults act on the positions after the play.
    pub fn set_backlash(&mut self, width_rad: &SurfaceVec) {
        self.backlash = Backlash::new(*width_rad);
        self.backlash.reset(self.actuators.positions());
    }

    /// Give the servos a command deadband (full width, rad per surface; 0 = none): a servo
    /// holds its command until the new one leaves ±width/2 of it. Surface faults on the
    /// command act before it (a command-side hard-over lands width/2 short of the limit, as
    /// on a real servo).
    pub fn set_deadband(&mut self, width_rad: &SurfaceVec) {
        self.deadband = Backlash::new(*width_rad);
        self.deadband.reset(self.actuators.positions());
    }

    /// The attitude estimator, when on.
    pub fn ahrs(&self) -> Option<&Ahrs> {
        self.ahrs.as_ref()
    }

    /// Schedule a fault after validating it against this airframe and the current time.
    pub fn inject(&mut self, spec: FaultSpec) -> Result<usize, FaultError> {
        spec.validate(&self.limit_list, self.state.t_s)?;
        self.faults.insert(spec)
    }

    /// Remove every fault.
    pub fn clear_faults(&mut self) {
        self.faults.clear();
    }

    /// The faults scheduled or active.
    pub fn faults(&self) -> &FaultSet {
        &self.faults
    }

    /// Position limits in force (rad; +∞ when ideal).
    pub fn limits_rad(&self) -> &SurfaceVec {
        &self.limits_rad
    }

    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    pub fn actuators(&self) -> &ActuatorBank {
        &self.actuators
    }

    pub fn state(&self) -> &SimState {
        &self.state
    }

    /// Advance by `dt_s` (s) with surface commands `cmd_rad` (rad).
    #[inline]
    pub fn step(&mut self, cmd_rad: &SurfaceVec, dt_s: f64) -> &SimState {
        let t0 = self.state.t_s;
        let mut cmd = *cmd_rad;
        if !self.faults.is_empty() {
            self.faults
                .apply_to_commands(t0, &mut cmd, &self.limits_rad);
        }
        if self.deadband.any() {
            cmd = self.deadband.step(&cmd);
        }
        let mut pos = self.actuators.step(&cmd, dt_s);
        if self.backlash.any() {
            pos = self.backlash.step(&pos);
        }
        let eff = if self.faults.is_empty() {
            pos
        } else {
            let eff = self.faults.apply_to_positions(t0, &mut pos);
            self.actuators.set_positions(&pos);
            eff
        };
        let f = if self.faults.is_empty() {
            Vec3::zeros()
        } else {
            self.faults.additive(t0 + 0.5 * dt_s)
        };
        let r = match &mut self.disturbance {
            Some(d) => {
                let r = d.value();
                d.advance(dt_s);
                r
            }
            None => Vec3::zeros(),
        };
        if let Some((d, depth, phase)) = self.turbulence.as_mut() {
            let g = d.step(dt_s);
            let w = std::f64::consts::TAU * t0 / TURBULENCE_PERIOD_S + *phase;
            let k = 1.0 + *depth * w.sin();
            self.plant
                .set_gust(&(g.linear_m_s * k), &(g.rates_rad_s * k));
        }
        let x0 = self.state.rates_rad_s;
        let x1 = self.plant.rk4(&x0, &eff, &(f + r), dt_s);
        self.state.attitude = kinematics::propagate(&self.state.attitude, &((x0 + x1) * 0.5), dt_s);
        self.state.t_s = t0 + dt_s;
        self.state.rates_rad_s = x1;
        let mut gyro = x1;
        if !self.faults.is_empty() {
            self.faults
                .apply_to_gyro(self.state.t_s, &mut gyro, &mut self.rng);
        }
        if self.noise_std_rad_s > 0.0 {
            for i in 0..3 {
                gyro[i] += self.noise_std_rad_s * gauss(&mut self.rng);
            }
        }
        self.state.gyro_rad_s = gyro;
        self.estimate_attitude(dt_s);
        self.state.surfaces_rad = pos;
        self.state.effective_rad = eff;
        self.state.additive_fault_rad_s2 = f;
        self.state.disturbance_rad_s2 = r;
        &self.state
    }
}

impl Simulator {
    /// Sample the accelerometer and compass at the new true state and step the estimator on
    /// the measured gyro.
    #[inline]
    fn estimate_attitude(&mut self, dt_s: f64) {
        let v_b = self.plant.velocity_body();
        let st = &mut self.state;
        let s = self.imu.sample(&st.rates_rad_s, &st.attitude, &v_b);
        st.accel_m_s2 = s.accel_m_s2;
        st.attitude_est = match self.ahrs.as_mut() {
            Some(a) => *a.step(
                &AhrsInput {
                    gyro_rad_s: st.gyro_rad_s,
                    accel_m_s2: s.accel_m_s2,
                    mag_unit: s.mag_unit,
                    velocity_body_m_s: v_b,
                },
                dt_s,
            ),
            None => st.attitude,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fault::{Fault, SurfaceFault};
    use crate::profile::Profile;
    use crate::turbulence::DrydenConfig;

    #[test]
    fn deterministic_for_a_seed() {
        let af = Airframe::cao2019();
        let cfg = SimConfig {
            disturbance: Some(DisturbanceConfig::default()),
            gyro_noise_std_rad_s: 0.01,
            seed: 5,
            ..Default::default()
        };
        let run = |cfg: &SimConfig| {
            let mut s = Simulator::new(&af, cfg);
            let mut cmd = SurfaceVec::zeros();
            cmd[0] = 0.05;
            for _ in 0..2000 {
                s.step(&cmd, 1e-3);
            }
            *s.state()
        };
        assert_eq!(run(&cfg), run(&cfg));
        assert_ne!(
            run(&cfg).gyro_rad_s,
            run(&SimConfig { seed: 6, ..cfg }).gyro_rad_s
        );
    }

    #[test]
    fn stuck_surface_ignores_commands() {
        let af = Airframe::cao2019();
        let mut s = Simulator::new(&af, &SimConfig::default());
        s.inject(FaultSpec {
            fault: Fault::Surface {
                index: 4,
                fault: SurfaceFault::Stuck {
                    angle_rad: Some(0.1),
                },
            },
            onset_s: 0.0,
            profile: Profile::Step,
        })
        .unwrap();
        let mut cmd = SurfaceVec::zeros();
        cmd[4] = -0.3;
        for _ in 0..100 {
            s.step(&cmd, 1e-3);
        }
        assert_eq!(s.state().surfaces_rad[4], 0.1);
        assert!(
            s.state().rates_rad_s[2] > 0.0,
            "positive rudder gives positive yaw acceleration"
        );
    }

    /// Fly 20 s level with zero commands; (RMS roll rate rad/s, RMS attitude-estimate error rad).
    fn still_flight(cfg: &SimConfig, backlash: Option<f64>) -> (f64, f64) {
        let af = Airframe::cao2019();
        let mut s = Simulator::new(&af, cfg);
        if let Some(w) = backlash {
            s.set_backlash(&SurfaceVec::from_element(w));
        }
        let (mut p2, mut e2, n) = (0.0, 0.0, 20_000);
        let mut cmd = SurfaceVec::zeros();
        for k in 0..n {
            cmd[0] = 0.01 * ((k as f64) * 1e-3 * 6.0).sin();
            let st = s.step(&cmd, 1e-3);
            p2 += st.rates_rad_s[0].powi(2);
            e2 += st.attitude.angle_to(&st.attitude_est).powi(2);
        }
        ((p2 / n as f64).sqrt(), (e2 / n as f64).sqrt())
    }

    /// Turbulence moves the vehicle; the estimator's error is that of a filter, not zero; the
    /// truth switch gives the truth; backlash swallows a command smaller than its play.
    #[test]
    fn turbulence_estimate_and_backlash_are_applied() {
        let calm = SimConfig {
            seed: 4,
            ..SimConfig::default()
        };
        let gusty = SimConfig {
            turbulence: Some(DrydenConfig {
                airspeed_m_s: 10.3,
                ..DrydenConfig::default()
            }),
            ..calm
        };
        let (p_calm, e_calm) = still_flight(&calm, None);
        let (p_gust, e_gust) = still_flight(&gusty, None);
        assert!(
            p_gust > 3.0 * p_calm,
            "gusts move the roll rate: {p_gust} vs {p_calm}"
        );
        assert!(
            e_calm > 0.0 && e_gust > 0.0,
            "the estimate is a filter's, not the truth: {e_calm} / {e_gust}"
        );
        let truth = SimConfig {
            attitude_estimate: false,
            ..gusty
        };
        assert!(
            still_flight(&truth, None).1 < 1e-6,
            "the truth switch reports the truth"
        );
        // ±0.01 rad commands inside a 0.03 rad play: the surface never moves, no roll at all.
        let (p_play, _) = still_flight(&calm, Some(0.03));
        assert!(p_play < 1e-9 && p_calm > 1e-4, "{p_play} vs {p_calm}");
    }

    /// A command deadband holds the command until it leaves ±width/2: a small command is
    /// swallowed, a large one arrives short by width/2 and the surface then follows.
    #[test]
    fn a_deadband_swallows_small_commands_and_trims_large_ones() {
        let af = Airframe::cao2019();
        let cfg = SimConfig {
            actuators: ActuatorModel::Ideal,
            ..SimConfig::default()
        };
        let mut s = Simulator::new(&af, &cfg);
        s.set_deadband(&SurfaceVec::from_element(0.02));
        let mut cmd = SurfaceVec::zeros();
        cmd[1] = 0.008;
        s.step(&cmd, 1e-3);
        assert_eq!(s.actuators().positions()[1], 0.0, "inside the band");
        cmd[1] = 0.05;
        s.step(&cmd, 1e-3);
        assert!((s.actuators().positions()[1] - 0.04).abs() < 1e-12);
        cmd[1] = 0.045;
        s.step(&cmd, 1e-3);
        assert!(
            (s.actuators().positions()[1] - 0.04).abs() < 1e-12,
            "a step back inside"
        );
    }

    #[test]
    fn bad_fault_is_refused_and_sim_keeps_running() {
        let af = Airframe::cao2019();
        let mut s = Simulator::new(&af, &SimConfig::default());
        let bad = FaultSpec {
            fault: Fault::Surface {
                index: 9,
                fault: SurfaceFault::Float,
            },
            onset_s: 0.0,
            profile: Profile::Step,
        };
        assert!(s.inject(bad).is_err());
        s.step(&SurfaceVec::zeros(), 1e-3);
        assert!(s.faults().is_empty());
    }
}
