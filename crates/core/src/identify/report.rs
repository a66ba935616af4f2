//! The identified model and its honest report: estimates with 1-sigma errors, held-out fit
//! per axis, correlations and condition number, the terms kept from the template and why;
//! written as the normalised airframe TOML ([`Identified::to_airframe_toml`]).
//!
//! Input: the final regressors, split and plan, the template, the lag τ (s). Output:
//! [`Identified`]. Units: rad/s² for residuals, the model's units for parameters. Held-out
//! statistics: RMS of (measured − predicted) angular acceleration on the held-out rows, R² =
//! 1 − SSE/SST (SST about the held-out mean), NRMSE = RMS / std of the measured values; over
//! all flights pooled and, for each flight alone, RMS and R² ([`FlightHoldout`]).

use super::select::{column_name, matrix, target, template_coef, weighted_fit, Plan, Split};
use super::signals::{Regressors, Servo};
use super::{regress, IdentifyError, IdentifyParams, NormalisedSigma, Template, AXES};
use nalgebra::DVector;
use serde::Serialize;

/// One axis's fit.
#[derive(Debug, Clone, Serialize)]
pub struct AxisFit {
    pub axis: &'static str,
    pub n_fit: usize,
    pub n_holdout: usize,
    pub rms_fit_rad_s2: f64,
    pub rms_holdout_rad_s2: f64,
    pub r2_holdout: f64,
    pub nrmse_holdout: f64,
    /// Std of the measured angular acceleration on the held-out rows (rad/s²).
    pub std_holdout_rad_s2: f64,
    /// Held-out residual RMS (rad/s²) and R² of each flight alone, in the order given (one
    /// entry for a single flight, equal to the pooled figures).
    pub holdout_by_flight: Vec<FlightHoldout>,
    /// Condition number of the column-normalised weighted regressors.
    pub condition_number: f64,
    /// Fit rows down-weighted by the Huber step (|e| > k·σ).
    pub outliers: usize,
    /// Free terms, in the order of `correlation`.
    pub terms: Vec<String>,
    pub correlation: Vec<Vec<f64>>,
}

/// One flight's held-out figures on one axis.
#[derive(Debug, Clone, Serialize)]
pub struct FlightHoldout {
    pub n_holdout: usize,
    pub rms_holdout_rad_s2: f64,
    pub r2_holdout: f64,
}

/// One parameter.
#[derive(Debug, Clone, Serialize)]
pub struct ParamReport {
    pub axis: &'static str,
    pub term: String,
    pub value: f64,
    pub sigma: f64,
    pub template: f64,
    pub identified: bool,
}

/// A column kept at its template values (all axes).
#[derive(Debug, Clone, Serialize)]
pub struct KeptTerm {
    pub term: String,
    pub reason: String,
}

/// Result of [`super::fit`].
#[derive(Debug, Clone, Serialize)]
pub struct Identified {
    /// The template with the identified values and sigmas written in.
    pub airframe: Template,
    pub lag_s: f64,
    pub lag_fitted: bool,
    /// Servo transport delay (s) written to every surface.
    pub delay_s: f64,
    pub delay_fitted: bool,
    pub axes: Vec<AxisFit>,
    pub params: Vec<ParamReport>,
    pub kept: Vec<KeptTerm>,
}

fn set(
    af: &mut Template,
    sig: &mut NormalisedSigma,
    ssig: &mut [[f64; 3]],
    i: usize,
    c: usize,
    v: f64,
    s: f64,
) {
    let ns = af.surfaces.len();
    let n = &mut af.normalised;
    match c {
        0..=2 => (n.rate_damping_per_s[i][c], sig.rate_damping_per_s[i][c]) = (v, s),
        3 => (n.constant_rad_s2[i], sig.constant_rad_s2[i]) = (v, s),
        c if c < 4 + ns => (af.surfaces[c - 4].accel_rad_s2_per_rad[i], ssig[c - 4][i]) = (v, s),
        c => {
            let j = c - 4 - ns;
            (
                n.specific_force_rad_s2_per_m_s2[i][j],
                sig.specific_force_rad_s2_per_m_s2[i][j],
            ) = (v, s)
        }
    }
}

fn template_sigma(tpl: &Template, i: usize, c: usize, rel: f64) -> f64 {
    let ns = tpl.surfaces.len();
    let given = match c {
        0..=2 => tpl.normalised.sigma.map(|s| s.rate_damping_per_s[i][c]),
        3 => tpl.normalised.sigma.map(|s| s.constant_rad_s2[i]),
        c if c < 4 + ns => tpl.surfaces[c - 4].sigma_accel_rad_s2_per_rad.map(|s| s[i]),
        c => tpl
            .normalised
            .sigma
            .map(|s| s.specific_force_rad_s2_per_m_s2[i][c - 4 - ns]),
    };
    given.unwrap_or(rel * template_coef(tpl, i, c).abs())
}

fn rms(e: &DVector<f64>) -> f64 {
    if e.is_empty() {
        f64::NAN
    } else {
        (e.norm_squared() / e.len() as f64).sqrt()
    }
}

/// Held-out RMS and R² of the held-out rows whose flight is `g` (`flight_of` per held-out row).
fn flight_holdout(
    eh: &DVector<f64>,
    yh: &DVector<f64>,
    flight_of: &[usize],
    g: usize,
) -> FlightHoldout {
    let idx: Vec<usize> = (0..eh.len()).filter(|&a| flight_of[a] == g).collect();
    let e = DVector::from_iterator(idx.len(), idx.iter().map(|&a| eh[a]));
    let y = DVector::from_iterator(idx.len(), idx.iter().map(|&a| yh[a]));
    let m = if y.is_empty() { 0.0 } else { y.mean() };
    let sst: f64 = y.iter().map(|v| (v - m) * (v - m)).sum();
    FlightHoldout {
        n_holdout: idx.len(),
        rms_holdout_rad_s2: rms(&e),
        r2_holdout: 1.0 - e.norm_squared() / sst,
    }
}

/// Held-out and fit statistics of one axis.
fn axis_fit(
    axis: &'static str,
    f: &regress::LsFit,
    ef: &DVector<f64>,
    eh: &DVector<f64>,
    yh: &DVector<f64>,
    terms: &[String],
    flight_of_hold: &[usize],
) -> AxisFit {
    let n_flights = flight_of_hold.iter().map(|g| g + 1).max().unwrap_or(1);
    let m = yh.mean();
    let sst: f64 = yh.iter().map(|v| (v - m) * (v - m)).sum();
    let std_h = (sst / yh.len().max(1) as f64).sqrt();
    AxisFit {
        axis,
        n_fit: ef.len(),
        n_holdout: eh.len(),
        rms_fit_rad_s2: rms(ef),
        rms_holdout_rad_s2: rms(eh),
        r2_holdout: 1.0 - eh.norm_squared() / sst,
        nrmse_holdout: rms(eh) / std_h,
        std_holdout_rad_s2: std_h,
        holdout_by_flight: (0..n_flights)
            .map(|g| flight_holdout(eh, yh, flight_of_hold, g))
            .collect(),
        condition_number: f.condition,
        outliers: f.weights.iter().filter(|w| **w < 1.0).count(),
        terms: terms.to_vec(),
        correlation: f.correlation(),
    }
}

/// Name, sigmas, delay and lag of the identified airframe.
fn finish(af: &mut Template, tpl: &Template, sig: NormalisedSigma, ssig: &[[f64; 3]], sv: Servo) {
    let how = match tpl.normalised.specific_force_source {
        crate::airframe::SpecificForceSource::Accelerometer => "identified",
        crate::airframe::SpecificForceSource::SteadyFlight => {
            "identified, steady-flight specific force"
        }
    };
    af.name = format!("{} ({how})", tpl.name.trim_end_matches(" (template)"));
    af.normalised.sigma = Some(sig);
    for (k, srf) in af.surfaces.iter_mut().enumerate() {
        srf.sigma_accel_rad_s2_per_rad = Some(ssig[k]);
        srf.lag_s = sv.lag_s;
        srf.delay_s = sv.delay_s;
    }
}

/// Fit every axis with the plan and collect the report.
pub fn assemble(
    r: &Regressors,
    s: &Split,
    plan: &Plan,
    tpl: &Template,
    p: &IdentifyParams,
    servo: Servo,
) -> Result<Identified, IdentifyError> {
    let ns = tpl.surfaces.len();
    let mut af = tpl.clone();
    let mut sig = NormalisedSigma {
        rate_damping_per_s: [[0.0; 3]; 3],
        constant_rad_s2: [0.0; 3],
        specific_force_rad_s2_per_m_s2: [[0.0; 2]; 3],
    };
    let mut ssig = vec![[0.0; 3]; ns];
    let (xf, xh) = (
        matrix(r, &s.fit, &plan.free),
        matrix(r, &s.hold, &plan.free),
    );
    let terms: Vec<String> = plan.free.iter().map(|&c| column_name(tpl, c)).collect();
    let flight_of_hold: Vec<usize> = s.hold.iter().map(|&k| r.flight[k]).collect();
    let (mut axes, mut params) = (Vec::new(), Vec::new());
    for (i, axis) in AXES.iter().enumerate() {
        let yf = target(r, &s.fit, plan, tpl, i);
        let yh = target(r, &s.hold, plan, tpl, i);
        let f = weighted_fit(r, &s.fit, &xf, &yf, p).ok_or(IdentifyError::Singular { axis })?;
        let th = DVector::from_vec(f.theta.clone());
        let (ef, eh) = (&yf - &xf * &th, &yh - &xh * &th);
        axes.push(axis_fit(axis, &f, &ef, &eh, &yh, &terms, &flight_of_hold));
        for (a, &c) in plan.free.iter().enumerate() {
            let sd = f.cov[(a, a)].max(0.0).sqrt();
            set(&mut af, &mut sig, &mut ssig, i, c, f.theta[a], sd);
            params.push(ParamReport {
                axis,
                term: column_name(tpl, c),
                value: f.theta[a],
                sigma: sd,
                template: template_coef(tpl, i, c),
                identified: true,
            });
        }
        for (c, _) in &plan.kept {
            let (v, sd) = (
                template_coef(tpl, i, *c),
                template_sigma(tpl, i, *c, p.kept_relative_sigma),
            );
            set(&mut af, &mut sig, &mut ssig, i, *c, v, sd);
            params.push(ParamReport {
                axis,
                term: column_name(tpl, *c),
                value: v,
                sigma: sd,
                template: v,
                identified: false,
            });
        }
    }
    finish(&mut af, tpl, sig, &ssig, servo);
    let kept = plan
        .kept
        .iter()
        .map(|(c, why)| KeptTerm {
            term: column_name(tpl, *c),
            reason: why.clone(),
        })
        .collect();
    Ok(Identified {
        airframe: af,
        lag_s: servo.lag_s,
        lag_fitted: p.fit_lag,
        delay_s: servo.delay_s,
        delay_fitted: p.fit_delay,
        axes,
        params,
        kept,
    })
}
