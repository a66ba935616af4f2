//! [`Seed000Diagnoser`]: detection, isolation, classification and magnitude estimation on top
//! of any estimator of seed 000's lumped fault `E f` (the RBF observer, the high-gain
//! observer, ...).
//!
//! Inputs per step: a [`DiagnosisInput`] (f̂ in rad/s², e_m in rad/s, y in rad/s, the commanded
//! deflections in rad, optional Euler attitude in rad) and `dt_s`. Output: a [`Diagnosis`]
//! with every field filled. Body FRD.
//!
//! Pipeline:
//! 0. Nothing is decided for `arm_s` after a reset (estimator convergence).
//! 1. f̂, the damping and gyroscopic parts of A(y) y, and B u_cmd are low-passed (time
//!    constant `filter_tau_s`).
//! 1b. Self-calibration (`self_calibration`, [`super::selfcal`]): the damping and constant-moment
//!    errors learnt in healthy flight are taken off f̂_lp before everything below; the learnt
//!    covariance band replaces the identified band, ρ_A falls to `selfcal_rho_floor`.
//! 2. Detection: [`ResidualDetector`] (structured residual against σ + margin and the
//!    ρ_A, ρ_G, ρ_B model-uncertainty set, plus the ‖e_m‖ > r0 ball test), or, with
//!    `detector = indicator`, seed 003's d(k) on f̂ against β ([`FaultIndicator`]); both
//!    debounced by `hold_s` with release after `clear_s` below `exit_ratio` × threshold.
//! 3. Isolation/classification: when an excursion starts, f̂_lp is frozen as the baseline and
//!    the [`Isolator`] window restarts; it is fed `f̂_lp − baseline` and δ_cmd for the first
//!    `isolation_settle_s` of the excursion, after which its verdict holds until the excursion
//!    (or the detection) ends: later samples carry the model error's drift since the baseline
//!    more than they carry new evidence.
//! 4. Gyro: with attitude, the [`GyroMonitor`] compares the gyro with the attitude's rates; a
//!    gyro detection takes precedence (a gyro bias b also shows in f̂ as ≈ −A(y) b). Without
//!    attitude (or with one that integrates the gyro, which the monitor cannot see through) a
//!    gyro bias is isolated from the residual by the isolator's gyro hypotheses
//!    (`isolation_gyro`, see [`super::isolate`]).
//! 5. Rate-step test (`gyro_step`, [`super::gyro_step`]): a jump of the measured rate that
//!    no moment made is a gyro bias on its axis, whatever the attitude source. With
//!    `noise_adapt` (beside a real autopilot) it runs only on an airframe with identified
//!    uncertainties: it trusts the model's prediction of the commanded moment over 60 ms,
//!    which a template airframe does not earn (README, "PX4"). A bias it holds takes
//!    precedence over the residual's verdict. Without an attitude (the gyro monitor
//!    off: beside an autopilot whose estimate integrates the gyro), while a jump that may
//!    still pass is under way, a residual detection is held (not declared) until the test has
//!    judged it, at most `gyro_step_width_s + gyro_step_after_s` later: the residual sees a
//!    gyro step at once and would blame the surface whose column is nearest, and nothing else
//!    would correct that first blame. With an attitude the detection is declared at once (the
//!    hold costs a surface fault whose onset looks like a jump up to that time). While a residual detection has stood
//!    longer than that, and for `recover_s` after it, the test takes no new bias.
//!
//! Sample rate: every duration (`arm_s`, `filter_tau_s`, `hold_s`, `strong_hold_s`, `clear_s`,
//! `isolation_window_s`, `isolation_settle_s`, `gyro_hold_s`, the `gyro_step_*` times) is in
//! seconds and is
//! accumulated from `dt_s`, so it means the same at 250 Hz and at 25-50 Hz telemetry (a
//! hold shorter than one sample interval acts after one sample); the filters are
//! discretised exactly (`1 − exp(−dt/τ)`). The one per-sample parameter is
//! `indicator_window` (seed 003's d(k) window, in samples). [`Diagnoser::set_condition`]
//! schedules the model terms and the isolator's columns at the measured airspeed.
//!
//! Flags: ACTUATOR | STUCK/HARDOVER/FLOAT/LOSS_OF_EFFECTIVENESS for an isolated surface,
//! ADDITIVE for an unattributed moment fault, GYRO | GYRO_BIAS/GYRO_DRIFT for a gyro axis.

use super::gyro::GyroMonitor;
use super::gyro_step::{GyroStep, GyroStepOut, GyroStepParams, Judging, StepIn};
use super::indicator::{FaultIndicator, IndicatorDebounce};
use super::isolate::{bias_signature_columns, Isolator};
use super::params::{DetectorKind, DiagnosisParams, DiagnosisParamsError, TIME_EPS_S};
use super::residual::{ball_radius, ModelTerms, ResidualDetector};
use super::selfcal::{SelfCal, SelfCalParams};
use super::verdict::{gyro_fault, residual_gyro_fault, step_gyro_fault, surface_flags};
use super::{flags, Diagnoser, Diagnosis, DiagnosisInput, Element, FaultClass};
use crate::estimate::Estimate;
use crate::model::ControlModel;
use crate::params::RbfParams;
use crate::{SurfaceVec, Vec3, MAX_SURFACES};

/// Time constant of the pre-excursion baseline of f̂ (s): slow against a fault's rise
/// (tens of ms), fast against manoeuvre-dependent model-error drift (seconds).
pub const BASELINE_TAU_S: f64 = 0.5;

#[derive(Debug, Clone)]
pub struct Seed000Diagnoser {
    model: ControlModel,
    params: DiagnosisParams,
    residual: ResidualDetector,
    indicator: FaultIndicator,
    isolator: Isolator,
    gyro: GyroMonitor,
    /// The rate-step test (`gyro_step`), None when off.
    gyro_step: Option<GyroStep>,
    /// Whether the diagnoser is calibrating ([`Diagnoser::set_calibrating`]).
    calibrating: bool,
    /// How long the residual's detection has stood declared (s; 0 while it does not).
    detected_s: f64,
    /// Whether the residual's current detection has been declared (a held declaration waits
    /// for the rate-step test only before it is first declared).
    declared: bool,
    /// Whether the residual detected at the previous sample.
    detected_before: bool,
    /// Time left (s) in which the rate-step test takes only reductions: `recover_s` after a
    /// residual detection that was not a step's own.
    other_fault_s: f64,
    primed: bool,
    /// In-flight self-calibration (`self_calibration`), None when off.
    selfcal: Option<SelfCal>,
    /// Time since reset (s), for the arming delay.
    since_reset_s: f64,
    /// Low-passed f̂ less the self-calibration's learnt correction (f̂_lp itself without it):
    /// what the detector and the isolator judge.
    f_lp: Vec3,
    /// Low-passed f̂ as estimated (what the self-calibration learns from).
    f_raw_lp: Vec3,
    /// Low-passed model terms (damping, gyroscopic, control).
    terms_lp: ModelTerms,
    baseline: Vec3,
    in_excursion: bool,
    /// Time since the current excursion began (s).
    excursion_s: f64,
    /// Indicator-mode debounce.
    ind_debounce: IndicatorDebounce,
}

impl Seed000Diagnoser {
    /// `limits_rad`: the surface position limits (rad), one per surface; `observer`: the RBF
    /// observer's P and Qₗ for seed 000's ball radius r0 = 2 λmax(P)/λmin(Qₗ) σ.
    pub fn new(
        model: ControlModel,
        limits_rad: &[f64],
        params: &DiagnosisParams,
        observer: &RbfParams,
    ) -> Result<Self, DiagnosisParamsError> {
        params.validate()?;
        // With self-calibration the learnt covariance carries the damping and control errors;
        // the fixed ρ_A, ρ_B fall to their floor.
        let mut detector_params = *params;
        if params.self_calibration {
            detector_params.rel_error_a = params.selfcal_rho_floor.min(params.rel_error_a);
            if params.selfcal_control {
                detector_params.rel_error_b = params.selfcal_rho_floor.min(params.rel_error_b);
            }
        }
        let r0 = ball_radius(
            &observer.p_matrix(),
            &observer.q_lyapunov(),
            params.sigma_rad_s2,
        );
        Ok(Self {
            model,
            params: *params,
            residual: ResidualDetector::new(
                &detector_params,
                params.ball_factor * r0 + params.ball_noise_rad_s,
            ),
            indicator: FaultIndicator::new(params.indicator_window, params.indicator_var),
            isolator: Isolator::new(model.b(), model.n_surfaces(), limits_rad, params),
            gyro: GyroMonitor::new(params),
            // With the adaptive floor (beside a real autopilot) the test trusts the model's
            // prediction over 60 ms only when the airframe carries identified uncertainties.
            gyro_step: (params.gyro_step && (!params.noise_adapt || model.term_sigma().is_some()))
                .then(|| {
                    GyroStep::new(GyroStepParams {
                        min_rad_s: params.gyro_step_min_rad_s,
                        width_s: params.gyro_step_width_s,
                        after_s: params.gyro_step_after_s,
                        tol: params.gyro_step_tol,
                        adapt: params.noise_adapt,
                        noise_k: params.gyro_step_noise_k,
                        noise_tau_s: params.noise_tau_s,
                        noise_rise_per_s: params.noise_rise_per_s,
                        noise_clip: params.noise_clip,
                    })
                }),
            selfcal: params.self_calibration.then(|| {
                SelfCal::new(
                    &model,
                    SelfCalParams {
                        forgetting_s: params.selfcal_forgetting_s,
                        update_s: params.selfcal_update_s,
                        noise_tau_s: params.noise_tau_s,
                        sigma_rad_s2: params.sigma_rad_s2,
                        rho_a: params.rel_error_a,
                        rho_b: params.rel_error_b,
                        learn_control: params.selfcal_control,
                    },
                )
            }),
            calibrating: false,
            detected_s: 0.0,
            declared: false,
            detected_before: false,
            other_fault_s: 0.0,
            primed: false,
            since_reset_s: 0.0,
            f_lp: Vec3::zeros(),
            f_raw_lp: Vec3::zeros(),
            terms_lp: ModelTerms::default(),
            baseline: Vec3::zeros(),
            in_excursion: false,
            excursion_s: 0.0,
            ind_debounce: IndicatorDebounce::default(),
        })
    }

    /// Low-pass f̂ and the model terms (time constant `filter_tau_s`); the first sample after a
    /// reset primes the filters and the baseline. With self-calibration, the regressors are
    /// low-passed here and f̂_lp is the estimate less its correction, the identified band
    /// replaced by its covariance band; learning from the sample comes later, in
    /// [`Self::freeze`], once the sample is judged.
    fn follow_signals(
        &mut self,
        fault_rad_s2: &Vec3,
        terms: ModelTerms,
        y: &Vec3,
        u: &SurfaceVec,
        dt_s: f64,
    ) {
        let a = if !self.primed {
            self.f_raw_lp = *fault_rad_s2;
            self.terms_lp = terms;
            1.0
        } else {
            let a = if self.params.filter_tau_s > 0.0 {
                1.0 - (-dt_s / self.params.filter_tau_s).exp()
            } else {
                1.0
            };
            self.f_raw_lp += (fault_rad_s2 - self.f_raw_lp) * a;
            self.terms_lp.follow(&terms, a);
            a
        };
        self.f_lp = match &mut self.selfcal {
            Some(cal) => {
                // Learning happens later in the step (`freeze`), once this sample is judged.
                cal.filter(y, u, a);
                self.terms_lp.uncertainty = cal.band();
                self.f_raw_lp - cal.correction()
            }
            None => self.f_raw_lp,
        };
        if !self.primed {
            self.baseline = self.f_lp;
            self.primed = true;
        }
    }

    /// Whether the self-calibration may learn from this sample ([`SelfCal::gate`]), then its
    /// update with this sample's raw low-passed f̂: a sample judged an excursion is not learnt.
    fn freeze(&mut self, armed: bool, quiet: bool, declared: bool, dt_s: f64) {
        let (c, recover_s) = (self.calibrating, self.params.recover_s);
        if let Some(s) = self.selfcal.as_mut() {
            s.gate(armed, c, quiet, declared, recover_s, dt_s);
            s.update(&self.f_raw_lp, dt_s);
        }
    }

    /// The self-calibration, when on (its learnt errors and band, for reports and tests).
    pub fn self_calibration(&self) -> Option<&SelfCal> {
        self.selfcal.as_ref()
    }

    /// The detector in force: (above its threshold this step, debounced detection, the
    /// statistic, its threshold). Both detectors are stepped, whichever is in force.
    fn detect(&mut self, est: &Estimate, dt_s: f64) -> (bool, bool, f64, f64) {
        let r = self
            .residual
            .step(&self.f_lp, &self.terms_lp, &est.residual_rad_s, dt_s);
        let d_ind = self.indicator.push(&est.fault_rad_s2).max();
        match self.params.detector {
            DetectorKind::Residual => (r.above, r.detected, r.f_norm_rad_s2, r.threshold_rad_s2),
            DetectorKind::Indicator => {
                let (a, d) = self.ind_debounce.step(d_ind, &self.params, dt_s);
                (a, d, d_ind, self.params.indicator_beta)
            }
        }
    }

    /// The isolation window follows the excursion (`excursion`: above or detected): it
    /// restarts when one begins and is fed `f̂_lp − baseline` and δ_cmd (rad) for its first
    /// `isolation_settle_s`; outside an excursion the baseline follows f̂_lp slowly.
    fn track_excursion(&mut self, excursion: bool, u: &SurfaceVec, dt_s: f64) {
        if excursion && !self.in_excursion {
            self.in_excursion = true;
            self.excursion_s = 0.0;
            self.isolator.reset();
        } else if !excursion && self.in_excursion {
            self.in_excursion = false;
        }
        if self.in_excursion {
            // Samples until the excursion has lasted `isolation_settle_s`; then the verdict holds.
            if self.excursion_s < self.params.isolation_settle_s - TIME_EPS_S {
                self.isolator.push(&(self.f_lp - self.baseline), u, dt_s);
            }
            self.excursion_s += dt_s;
        } else {
            // Baseline: what f̂ was before the excursion. A slow follower of f̂_lp, so that the
            // rise of the fault just before the threshold crossing is not in it.
            let a = 1.0 - (-dt_s / BASELINE_TAU_S).exp();
            self.baseline += (self.f_lp - self.baseline) * a;
        }
    }

    /// What the rate-step test may take on this sample: a step only once armed and not
    /// calibrating; while the residual's detection has stood longer than the test's width +
    /// hold (so it is not this step's own), and for `recover_s` after it, only one that brings
    /// a held bias back (the motion of a surface fault and of the recovery from it is far from
    /// the model).
    fn step_judging(&self, armed: bool) -> Judging {
        if !armed {
            Judging::Off
        } else if self.calibrating {
            Judging::Calibrating
        } else if self.other_fault_s > 0.0 {
            Judging::Reductions
        } else {
            Judging::All
        }
    }

    /// The rate-step test on this sample (off: nothing held). The model's acceleration over
    /// the interval is taken at the previous sample's rate and this interval's positions.
    fn step_test(
        &mut self,
        y: &Vec3,
        u: &SurfaceVec,
        cols: &crate::Mat3,
        judging: Judging,
        dt_s: f64,
    ) -> GyroStepOut {
        let model = &self.model;
        match &mut self.gyro_step {
            Some(s) => {
                let accel = model.rhs(&s.prev_rate().unwrap_or(*y), u);
                let input = StepIn {
                    y,
                    accel: &accel,
                    control: &(model.b() * u),
                    cols,
                };
                s.step(&input, judging, dt_s)
            }
            None => GyroStepOut::default(),
        }
    }

    /// A detection attributed to the isolator's surface verdict, or, without one (or while a
    /// gyro excursion is pending), to an unknown element as an additive fault.
    fn attribute(&self, out: &mut Diagnosis, gyro_pending: bool) {
        if let Some(g) = self.isolator.gyro_verdict().filter(|_| !gyro_pending) {
            residual_gyro_fault(out, &g);
            return;
        }
        match self.isolator.verdict().filter(|_| !gyro_pending) {
            Some(v) => {
                out.element = Some(Element::Surface(v.surface));
                out.class = Some(v.class);
                out.flags = surface_flags(v.class);
                match v.class {
                    FaultClass::LossOfEffectiveness => {
                        out.magnitude = v.magnitude;
                        out.effectiveness[v.surface] = v.magnitude.clamp(0.0, 1.0);
                    }
                    FaultClass::Float => {
                        out.magnitude = 0.0;
                        out.effectiveness[v.surface] = 0.0;
                        out.stuck_rad[v.surface] = 0.0;
                    }
                    _ => {
                        out.magnitude = v.magnitude;
                        out.effectiveness[v.surface] = 0.0;
                        out.stuck_rad[v.surface] = v.magnitude;
                    }
                }
            }
            None => {
                out.element = Some(Element::Unknown);
                out.class = Some(FaultClass::Additive);
                out.flags = flags::ADDITIVE;
                out.magnitude = (self.f_lp - self.baseline).norm();
            }
        }
    }
}

impl Diagnoser for Seed000Diagnoser {
    fn name(&self) -> &'static str {
        "seed000"
    }

    fn set_calibrating(&mut self, on: bool) {
        self.calibrating = on;
        if self.residual.set_calibrating(on) {
            // Judging starts: the excursion under way during calibration is not a fault's.
            self.in_excursion = false;
            self.baseline = self.f_lp;
        }
    }

    fn set_condition(&mut self, condition: &crate::model::FlightCondition) {
        self.model = self.model.scheduled(condition);
        self.isolator.set_effectiveness(self.model.b());
    }

    fn reset(&mut self) {
        self.residual.reset();
        self.indicator.reset();
        self.isolator.reset();
        self.gyro.reset();
        if let Some(s) = &mut self.gyro_step {
            s.reset();
        }
        self.primed = false;
        if let Some(cal) = &mut self.selfcal {
            cal.reset_filter();
        }
        self.detected_s = 0.0;
        self.declared = false;
        self.detected_before = false;
        self.other_fault_s = 0.0;
        self.since_reset_s = 0.0;
        self.in_excursion = false;
        self.ind_debounce = IndicatorDebounce::default();
    }

    fn step(&mut self, input: &DiagnosisInput, dt_s: f64) -> Diagnosis {
        let est = input.estimate;
        let y = input.gyro_rad_s;
        let u: SurfaceVec = input.surfaces_rad;
        let terms = ModelTerms::of(&self.model, &y, &u);
        self.follow_signals(&est.fault_rad_s2, terms, &y, &u, dt_s);
        self.since_reset_s += dt_s;
        let armed = self.since_reset_s >= self.params.arm_s - TIME_EPS_S;
        // The gyro-bias signature columns at the measured rate (isolator and rate-step test).
        let cols = bias_signature_columns(&self.model, &y);
        let judging = self.step_judging(armed);
        let step = self.step_test(&y, &u, &cols, judging, dt_s);
        if !armed {
            // Not armed: follow the signals, decide nothing, learn nothing.
            self.baseline = self.f_lp;
            self.freeze(false, false, false, dt_s);
            return Diagnosis::default();
        }
        let (above, detected, residual_norm, threshold) = self.detect(est, dt_s);
        // Without an attitude (no gyro monitor), a rate jump that may still pass the rate-step
        // test holds the declaration (not the residual's debounce) until the test has judged
        // it, at most its width + hold later: the residual sees a gyro step at once and would
        // blame a surface. Only before the detection is first declared, and only while the
        // test may take a new bias.
        let begins = detected && !self.detected_before;
        self.detected_before = detected;
        let step_pending = detected
            && !self.declared
            && judging == Judging::All
            && input.attitude_rad.is_none()
            && self
                .gyro_step
                .as_ref()
                .is_some_and(|s| s.pending(&cols, begins));
        let declared = detected && !step_pending;
        self.declared = detected && (declared || self.declared);
        self.detected_s = if declared {
            self.detected_s + dt_s
        } else {
            0.0
        };
        let p = &self.params;
        self.other_fault_s = if self.detected_s > p.gyro_step_width_s + p.gyro_step_after_s {
            p.recover_s
        } else {
            (self.other_fault_s - dt_s).max(0.0)
        };
        // The gyro-bias hypotheses of the isolator, at the measured rate.
        self.isolator.set_gyro_columns(&cols);
        self.track_excursion(above || detected, &u, dt_s);
        let g = input.attitude_rad.map(|e| self.gyro.step(&y, &e, dt_s));
        let gyro_quiet = g.is_none_or(|g| g.above.is_none() && !g.detected);
        let quiet = !(above || detected) && gyro_quiet && step.axis().is_none();
        let fault = declared || g.is_some_and(|g| g.detected) || step.axis().is_some();
        self.freeze(armed, quiet, fault, dt_s);

        let mut out = Diagnosis {
            residual_norm,
            threshold,
            ..Diagnosis::default()
        };
        if let Some(g) = g.filter(|g| g.detected) {
            return gyro_fault(out, &g);
        }
        if let Some(i) = step.axis() {
            return step_gyro_fault(out, i, &step);
        }
        if declared {
            out.detected = true;
            // A gyro excursion under way: wait for the gyro verdict rather than blame a surface.
            let gyro_pending = g.is_some_and(|g| g.above.is_some());
            self.attribute(&mut out, gyro_pending);
        }
        debug_assert!(out.effectiveness.len() == MAX_SURFACES);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimate::Estimate;
    use crate::Airframe;

    fn diag() -> (ControlModel, Seed000Diagnoser) {
        let m = ControlModel::from_airframe(&Airframe::cao2019());
        let d = Seed000Diagnoser::new(
            m,
            &[0.4363; 5],
            &DiagnosisParams::default(),
            &RbfParams::default(),
        )
        .unwrap();
        (m, d)
    }

    #[test]
    fn perfect_estimate_of_a_stuck_rudder() {
        let (m, mut d) = diag();
        let mut first = None;
        let mut last = Diagnosis::default();
        fly_stuck_rudder(
            &m,
            &mut d,
            3500,
            1e-3,
            |_| Vec3::zeros(),
            |t, dg| {
                last = *dg;
                if dg.detected && first.is_none() {
                    first = Some(t - 2.5);
                }
            },
        );
        assert!(first.unwrap() < 0.1, "{first:?}");
        assert_eq!(last.element, Some(Element::Surface(4)));
        assert_eq!(last.class, Some(FaultClass::Stuck));
        assert!((last.stuck_rad[4] - 0.3).abs() < 0.02, "{last:?}");
        assert_eq!(last.flags, flags::ACTUATOR | flags::STUCK);
        assert_eq!(last.effectiveness[4], 0.0);
    }

    /// At 40 Hz and 25 Hz telemetry the same stuck rudder is detected within two samples
    /// of the hold and blamed on the rudder, scheduled at a different airspeed too.
    #[test]
    fn a_stuck_rudder_at_telemetry_rates() {
        for dt in [25e-3, 40e-3] {
            let (m, mut d) = diag();
            let c = crate::model::FlightCondition {
                airspeed_m_s: 12.0,
                density_kg_m3: 1.29,
                specific_force_m_s2: None,
                steady_attitude_rad: None,
            };
            let m = m.scheduled(&c);
            d.set_condition(&c);
            let (mut first, mut last) = (None, Diagnosis::default());
            let steps = (4.0 / dt) as usize;
            fly_stuck_rudder(
                &m,
                &mut d,
                steps,
                dt,
                |_| Vec3::zeros(),
                |t, dg| {
                    last = *dg;
                    if dg.detected && first.is_none() {
                        first = Some(t - 2.5);
                    }
                },
            );
            let first = first.unwrap();
            assert!(first < 0.04 + 2.0 * dt, "dt {dt}: {first}");
            assert_eq!(last.element, Some(Element::Surface(4)), "dt {dt}: {last:?}");
            assert_eq!(last.class, Some(FaultClass::Stuck), "dt {dt}: {last:?}");
        }
    }

    /// Step `d` for `steps` samples of `dt` s on a manoeuvre with the rudder stuck at 0.3 rad from 2.5 s, plus
    /// `extra(t)` in the fault estimate; `each(t, diagnosis)` sees every step.
    fn fly_stuck_rudder(
        m: &ControlModel,
        d: &mut Seed000Diagnoser,
        steps: usize,
        dt: f64,
        extra: impl Fn(f64) -> Vec3,
        mut each: impl FnMut(f64, &Diagnosis),
    ) {
        for k in 0..steps {
            let t = k as f64 * dt;
            let mut u = SurfaceVec::zeros();
            u[4] = 0.05 * (2.0 * t).sin();
            u[0] = -0.05 * (3.0 * t).sin();
            u[1] = -u[0];
            let mut f = extra(t);
            if t >= 2.5 {
                f += m.b().column(4) * (0.3 - u[4]);
            }
            let est = Estimate {
                fault_rad_s2: f,
                ..Default::default()
            };
            let inp = DiagnosisInput {
                t_s: t,
                estimate: &est,
                gyro_rad_s: Vec3::zeros(),
                surfaces_rad: u,
                attitude_rad: None,
            };
            each(t, &d.step(&inp, dt));
        }
    }

    /// The stuck rudder of [`fly_stuck_rudder`]; from 3.8 s a growing roll error, larger than
    /// the rudder's signature by the end (a drifting model error). Returns the diagnosis at
    /// 3.7 s and at the end.
    fn rudder_then_drift(settle_s: f64) -> (Diagnosis, Diagnosis) {
        let (m, mut d) = diag();
        d.params.isolation_settle_s = settle_s;
        let col0 = m.b().column(0).into_owned();
        let drift = |t: f64| {
            if t >= 3.8 {
                col0 * (2.0 * (t - 3.8))
            } else {
                Vec3::zeros()
            }
        };
        let (mut at, mut last) = (Diagnosis::default(), Diagnosis::default());
        fly_stuck_rudder(&m, &mut d, 5000, 1e-3, drift, |t, dg| {
            last = *dg;
            if (t - 3.7).abs() < 0.5e-3 {
                at = *dg;
            }
        });
        (at, last)
    }

    /// After `isolation_settle_s` the verdict holds: a signature that later turns towards
    /// another surface's column (as the model error drifts) does not move the blame.
    #[test]
    fn the_isolation_verdict_settles() {
        let (at, last) = rudder_then_drift(DiagnosisParams::default().isolation_settle_s);
        assert_eq!(at.element, Some(Element::Surface(4)), "{at:?}");
        assert!(last.detected);
        assert_eq!(last.element, Some(Element::Surface(4)), "held: {last:?}");
        assert_eq!(last.class, at.class);
        // Without the settling the late samples move the blame.
        let (_, last) = rudder_then_drift(1e3);
        assert_ne!(last.element, Some(Element::Surface(4)), "{last:?}");
    }

    #[test]
    fn bad_params_are_refused() {
        let m = ControlModel::from_airframe(&Airframe::cao2019());
        let p = DiagnosisParams {
            hold_s: f64::NAN,
            ..Default::default()
        };
        assert!(Seed000Diagnoser::new(m, &[0.4; 5], &p, &RbfParams::default()).is_err());
        let p = DiagnosisParams {
            isolation_settle_s: 0.1,
            isolation_window_s: 0.15,
            ..Default::default()
        };
        assert!(p.validate().is_err(), "settle shorter than the window");
    }
}
