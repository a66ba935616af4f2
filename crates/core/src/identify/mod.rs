//! `identify`: the normalised angular-acceleration model estimated from a nominal flight.
//!
//! Model (body FRD, rows roll, pitch, yaw), with s2 = ρV²/(ρ0V0²), s1 = ρV/(ρ0V0):
//! `ẋ_i = s2·(c0_i + Σ_j B_ij δ_j) + s1·(D_i · x) + K_i · (a_y, a_z) + gyro_i(x)`,
//! x the body rate (rad/s), δ_j the deflection (rad) after a servo transport delay (dead time)
//! and a first-order servo lag, (a_y, a_z)
//! the body specific force (m/s²), gyro_i the template's fixed gyroscopic term.
//!
//! Input: a [`Series`] (time s; gyro rad/s; commanded deflections rad per template surface;
//! airspeed m/s; density kg/m³; specific force m/s²; validity mask), a [`Template`] (the
//! normalised airframe: starting and fallback values, servo map) and [`Options`].
//! Output: [`Identified`] (estimates, 1-sigma errors, held-out fit per axis, the terms kept
//! from the template and why), or [`IdentifyError`] — e.g. [`IdentifyError::NotExcited`]
//! naming the axis and the manoeuvre that would fix it.
//!
//! Several flights of one vehicle can be fitted together ([`fit_flights`]): each keeps its own
//! clock, window and split, their rows are stacked into one regression.
//!
//! Method, in order ([`fit`]):
//! 1. data: samples with airspeed ≥ `min_airspeed_fraction`·V0 (in flight; the take-off run
//!    and the ground are below it) inside the optional segment, whose smoothing window holds
//!    only valid, gap-free samples;
//! 2. angular acceleration by the centred Savitzky–Golay differentiator of [`signals`]
//!    (quadratic, 2h+1 samples, no delay offline), every regressor smoothed by the same weights;
//! 3. split: interleaved blocks of `holdout_block_s`, every `holdout_every`-th held out (never
//!    fitted), so every flight phase is in both parts;
//! 4. identifiability on the fit part, per regressor column (shared by the three axes): a column
//!    whose standard deviation is below its excitation floor keeps its template values; among
//!    collinear columns (variance inflation > `max_vif`) the weaker one — smaller std × largest
//!    template coefficient, e.g. the rudder that ArduPlane mixes with the aileron — keeps its
//!    template values (no ridge: the choice is explicit and listed); the kept columns'
//!    template contribution is subtracted from the target;
//! 5. refusal: too few samples, an axis whose rate or whose main surface (largest template
//!    |B_ij|) is not excited → `NotExcited` with one line per axis;
//! 6. servo model: one delay d and one lag τ for all surfaces, the grid (0…`delay_grid_max_s`)
//!    × (0…`lag_grid_max_s`) maximising the fit part's Gaussian likelihood with one unknown
//!    noise variance per axis, i.e. minimising Σ_axes ln(residual variance) (scale-free: the
//!    roll axis that the servo model shapes is not outvoted by a worse-modelled pitch axis), or
//!    the template's largest `delay_s` / `lag_s` when not fitted;
//! 7. per axis, Huber-IRLS least squares ([`regress`]), several flights weighted by their own
//!    residual scales ([`select::weighted_fit`]); held-out residual RMS, R², NRMSE.

mod output;
pub mod params;
pub mod regress;
mod report;
mod select;
pub mod signals;
pub mod template;
#[cfg(test)]
mod tests;

pub use params::IdentifyParams;
pub use report::{AxisFit, FlightHoldout, Identified, KeptTerm, ParamReport};
pub use template::{Normalised, NormalisedSigma, Template, TemplateSurface};

use crate::Vec3;
use signals::Servo;

/// Axis names, body FRD order.
pub const AXES: [&str; 3] = ["roll", "pitch", "yaw"];

/// Time series of one flight, one entry per gyro sample.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Sample time (s), strictly increasing.
    pub time_s: Vec<f64>,
    /// Body rate (rad/s, body FRD).
    pub gyro_rad_s: Vec<Vec3>,
    /// Commanded deflection (rad) per template surface (outer, template order), per sample.
    pub deflection_rad: Vec<Vec<f64>>,
    /// Airspeed (m/s).
    pub airspeed_m_s: Vec<f64>,
    /// Air density (kg/m³).
    pub density_kg_m3: Vec<f64>,
    /// Specific force (m/s², body FRD), as an accelerometer reads it.
    pub specific_force_m_s2: Vec<Vec3>,
    /// False where any of the above is missing or not to be used (e.g. disarmed).
    pub valid: Vec<bool>,
}

impl Series {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// True when there is no sample.
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    fn check(&self, n_surfaces: usize) -> Result<(), IdentifyError> {
        let n = self.len();
        let lens = [
            self.gyro_rad_s.len(),
            self.airspeed_m_s.len(),
            self.density_kg_m3.len(),
            self.specific_force_m_s2.len(),
            self.valid.len(),
        ];
        if lens.iter().any(|&l| l != n)
            || self.deflection_rad.len() != n_surfaces
            || self.deflection_rad.iter().any(|d| d.len() != n)
        {
            return Err(IdentifyError::Series(format!(
                "length mismatch: {n} times, {lens:?} (gyro, airspeed, density, force, valid), \
                 {} deflection series for {n_surfaces} template surfaces",
                self.deflection_rad.len()
            )));
        }
        if self.time_s.windows(2).any(|w| !(w[1] > w[0])) {
            return Err(IdentifyError::Series(
                "time_s must be strictly increasing".into(),
            ));
        }
        Ok(())
    }
}

/// Options of one fit: the `[identify]` parameters and an optional time segment.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Options {
    pub params: IdentifyParams,
    /// Only samples with t0 ≤ time_s ≤ t1 (s, the series' clock) are used.
    pub segment_s: Option<(f64, f64)>,
}

/// Why a log could not be identified.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    #[error("template airframe: `{key}`: {reason}")]
    Template { key: String, reason: String },
    #[error("series: {0}")]
    Series(String),
    #[error(transparent)]
    Params(#[from] crate::params::ParamError),
    #[error("log refused, not enough excitation:\n{}", .0.join("\n"))]
    NotExcited(Vec<String>),
    #[error("least squares failed on the {axis} axis (singular regressors)")]
    Singular { axis: &'static str },
}

/// Identify the normalised model from a nominal flight; see the module documentation.
pub fn fit(
    series: &Series,
    template: &Template,
    options: &Options,
) -> Result<Identified, IdentifyError> {
    fit_flights(std::slice::from_ref(series), template, options)
}

/// Identify one model from several nominal flights of the same vehicle (e.g. one in calm air
/// and one in turbulence, whose gusts excite the sideslip that the calm flight's turns keep
/// collinear with the yaw rate). Each flight keeps its own clock, smoothing window and
/// interleaved fit / held-out split (the segment, when given, applies to every flight's
/// clock); their rows are then stacked into one regression, each flight's rows weighted by the
/// inverse of its own residual scale on that axis (a turbulent flight's gusts, unmodelled, would
/// otherwise outvote a calm flight's clean data: feasible weighted least squares, see
/// [`select::weighted_fit`]). The held-out RMS and R² are reported pooled and per flight; the
/// sigmas are those of the one weighted regression. No window spans two flights.
pub fn fit_flights(
    flights: &[Series],
    template: &Template,
    options: &Options,
) -> Result<Identified, IdentifyError> {
    options.params.validate()?;
    if flights.is_empty() {
        return Err(IdentifyError::Series("no flight given".into()));
    }
    for s in flights {
        s.check(template.surfaces.len())?;
    }
    let p = &options.params;
    let h: Vec<usize> = flights
        .iter()
        .map(|s| p.half_window(signals::median_step(&s.time_s)))
        .collect();
    let tpl_servo = servo_of(template);
    let (base, split) = stacked(flights, template, tpl_servo, &h, options);
    let plan = select::plan(&base, &split, template, p)?;
    let mut best: Option<(Servo, f64)> = None;
    for delay_s in p.delay_grid_s(tpl_servo.delay_s) {
        for lag_s in p.lag_grid_s(tpl_servo.lag_s) {
            let sv = Servo { delay_s, lag_s };
            let (regs, split) = stacked(flights, template, sv, &h, options);
            let cost = select::lag_cost(&regs, &split, &plan, template, p);
            if cost.is_finite() && best.is_none_or(|(_, c)| cost < c) {
                best = Some((sv, cost));
            }
        }
    }
    let servo = best.map_or(tpl_servo, |(s, _)| s);
    let (regs, split) = stacked(flights, template, servo, &h, options);
    report::assemble(&regs, &split, &plan, template, p, servo)
}

/// Every flight's regressors and split (flight k with half window `h[k]`), rows stacked in
/// flight order, split indices offset to match.
fn stacked(
    flights: &[Series],
    template: &Template,
    servo: Servo,
    h: &[usize],
    options: &Options,
) -> (signals::Regressors, select::Split) {
    let mut all = signals::Regressors::default();
    let mut split = select::Split::default();
    for (g, (s, &hk)) in flights.iter().zip(h).enumerate() {
        let r = signals::regressors(s, template, servo, hk);
        let sp = select::split(&r, template, options);
        let off = all.time_s.len();
        split.fit.extend(sp.fit.iter().map(|k| k + off));
        split.hold.extend(sp.hold.iter().map(|k| k + off));
        all.append(r, g);
    }
    (all, split)
}

/// One servo model for all surfaces: the largest delay and the largest lag of the airframe.
fn servo_of(t: &Template) -> Servo {
    let max = |f: fn(&TemplateSurface) -> f64| t.surfaces.iter().map(f).fold(0.0, f64::max);
    Servo {
        delay_s: max(|s| s.delay_s),
        lag_s: max(|s| s.lag_s),
    }
}

/// Residual RMS (rad/s², per axis) of `model` — e.g. an identified airframe — on every
/// in-flight sample of another log (no fitting; the model's own servo delay and lag): the cross-flight
/// check. NaN on an axis when the log has no in-flight sample.
pub fn residual_rms(
    series: &Series,
    model: &Template,
    options: &Options,
) -> Result<[f64; 3], IdentifyError> {
    series.check(model.surfaces.len())?;
    let p = &options.params;
    let h = p.half_window(signals::median_step(&series.time_s));
    let r = signals::regressors(series, model, servo_of(model), h);
    let s = select::split(&r, model, options);
    let rows: Vec<usize> = s.fit.iter().chain(&s.hold).copied().collect();
    let mut out = [f64::NAN; 3];
    for (i, o) in out.iter_mut().enumerate() {
        let sse: f64 = rows
            .iter()
            .map(|&k| {
                let pred: f64 = (0..r.rows[k].len())
                    .map(|c| select::template_coef(model, i, c) * r.rows[k][c])
                    .sum();
                (r.y[k][i] - pred).powi(2)
            })
            .sum();
        if !rows.is_empty() {
            *o = (sse / rows.len() as f64).sqrt();
        }
    }
    Ok(out)
}
