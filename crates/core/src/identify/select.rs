//! Which samples and which regressor columns a fit uses, and the refusal of a log that does
//! not excite the model.
//!
//! Input: [`Regressors`], the template, [`Options`]. Output: [`Split`] (fit / held-out row
//! indices) and [`Plan`] (free columns; kept columns with their reason), or
//! [`IdentifyError::NotExcited`]. Column order as in [`super::signals`]: p, q, r (scaled by
//! s1), constant (s2), each surface (s2·δ), a_y, a_z. Contract: the constant is always free;
//! a kept column is kept on all three axes at its template values.

use super::regress;
use super::signals::{n_columns, Regressors};
use super::{IdentifyError, IdentifyParams, Options, Template, AXES};
use nalgebra::{DMatrix, DVector};

/// Row indices of the fit and held-out parts.
#[derive(Debug, Clone, Default)]
pub struct Split {
    pub fit: Vec<usize>,
    pub hold: Vec<usize>,
}

/// Free and kept columns.
#[derive(Debug, Clone)]
pub struct Plan {
    pub free: Vec<usize>,
    pub kept: Vec<(usize, String)>,
}

/// Name of column `c` (e.g. `p`, `constant`, `aileron`, `a_y`).
pub fn column_name(tpl: &Template, c: usize) -> String {
    let ns = tpl.surfaces.len();
    match c {
        0..=2 => ["p", "q", "r"][c].to_string(),
        3 => "constant".into(),
        c if c < 4 + ns => tpl.surfaces[c - 4].name.clone(),
        c => ["a_y", "a_z"][c - 4 - ns].to_string(),
    }
}

/// Template coefficient of column `c` on axis `i`.
pub fn template_coef(tpl: &Template, i: usize, c: usize) -> f64 {
    let n = &tpl.normalised;
    let ns = tpl.surfaces.len();
    match c {
        0..=2 => n.rate_damping_per_s[i][c],
        3 => n.constant_rad_s2[i],
        c if c < 4 + ns => tpl.surfaces[c - 4].accel_rad_s2_per_rad[i],
        c => n.specific_force_rad_s2_per_m_s2[i][c - 4 - ns],
    }
}

/// In-flight rows inside the segment, split into interleaved fit / held-out blocks.
pub fn split(r: &Regressors, tpl: &Template, o: &Options) -> Split {
    let p = &o.params;
    let floor = p.min_airspeed_fraction * tpl.normalised.reference_airspeed_m_s;
    let inside = |t: f64| o.segment_s.is_none_or(|(a, b)| t >= a && t <= b);
    let used: Vec<usize> = (0..r.time_s.len())
        .filter(|&k| r.airspeed_m_s[k] >= floor && inside(r.time_s[k]))
        .filter(|&k| r.y[k].iter().chain(&r.rows[k]).all(|v| v.is_finite()))
        .collect();
    let mut s = Split::default();
    let Some(&first) = used.first() else { return s };
    for k in used {
        let block = ((r.time_s[k] - r.time_s[first]) / p.holdout_block_s).floor() as usize;
        if block % p.holdout_every == p.holdout_every - 1 {
            s.hold.push(k);
        } else {
            s.fit.push(k);
        }
    }
    s
}

fn std_dev(v: impl Iterator<Item = f64> + Clone) -> f64 {
    let n = v.clone().count().max(1) as f64;
    let m = v.clone().sum::<f64>() / n;
    (v.map(|x| (x - m) * (x - m)).sum::<f64>() / n).sqrt()
}

fn column_std(r: &Regressors, rows: &[usize], c: usize) -> f64 {
    std_dev(rows.iter().map(|&k| r.rows[k][c]))
}

/// Decide the free columns; refuse a log that does not excite some axis.
pub fn plan(
    r: &Regressors,
    s: &Split,
    tpl: &Template,
    p: &IdentifyParams,
) -> Result<Plan, IdentifyError> {
    let ns = tpl.surfaces.len();
    let nc = n_columns(ns);
    if s.fit.len() < p.min_samples {
        let floor = p.min_airspeed_fraction * tpl.normalised.reference_airspeed_m_s;
        return Err(IdentifyError::NotExcited(vec![format!(
            "all axes: only {} in-flight fit samples (airspeed >= {floor:.1} m/s, min {}); \
             fly longer at cruise speed",
            s.fit.len(),
            p.min_samples
        )]));
    }
    let floor_of = |c: usize| match c {
        0..=2 => p.min_rate_excitation_rad_s,
        3 => 0.0,
        c if c < 4 + ns => p.min_surface_excitation_rad,
        _ => p.min_accel_excitation_m_s2,
    };
    let sd: Vec<f64> = (0..nc).map(|c| column_std(r, &s.fit, c)).collect();
    let mut kept: Vec<(usize, String)> = Vec::new();
    let mut free: Vec<usize> = Vec::new();
    for c in 0..nc {
        if c != 3 && sd[c] < floor_of(c) {
            kept.push((
                c,
                format!("not excited (std {:.3e} < {:.3e})", sd[c], floor_of(c)),
            ));
        } else {
            free.push(c);
        }
    }
    refuse_unexcited(tpl, &sd, p)?;
    drop_collinear(r, s, tpl, p, &sd, &mut free, &mut kept);
    Ok(Plan { free, kept })
}

/// The surface with the largest template effect on axis i.
pub fn main_surface(tpl: &Template, i: usize) -> usize {
    let b = tpl.b_row(i);
    (0..b.len())
        .max_by(|&a, &c| b[a].abs().total_cmp(&b[c].abs()))
        .unwrap_or(0)
}

fn refuse_unexcited(tpl: &Template, sd: &[f64], p: &IdentifyParams) -> Result<(), IdentifyError> {
    let mut msgs = Vec::new();
    for (i, axis) in AXES.iter().enumerate() {
        let m = main_surface(tpl, i);
        let name = &tpl.surfaces[m].name;
        if sd[i] < p.min_rate_excitation_rad_s {
            msgs.push(format!(
                "{axis}: {axis} rate not excited (std {:.4} rad/s < {}); fly {name} doublets",
                sd[i], p.min_rate_excitation_rad_s
            ));
        }
        if sd[4 + m] < p.min_surface_excitation_rad {
            msgs.push(format!(
                "{axis}: {name} not excited (std {:.5} rad < {}); fly {name} doublets",
                sd[4 + m],
                p.min_surface_excitation_rad
            ));
        }
    }
    msgs.dedup();
    if msgs.is_empty() {
        Ok(())
    } else {
        Err(IdentifyError::NotExcited(msgs))
    }
}

/// Fit rows as a matrix of the given columns.
pub fn matrix(r: &Regressors, rows: &[usize], cols: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), cols.len(), |a, b| r.rows[rows[a]][cols[b]])
}

fn drop_collinear(
    r: &Regressors,
    s: &Split,
    tpl: &Template,
    p: &IdentifyParams,
    sd: &[f64],
    free: &mut Vec<usize>,
    kept: &mut Vec<(usize, String)>,
) {
    loop {
        let x = matrix(r, &s.fit, free);
        let v = regress::vif(&x);
        let strength = |c: usize| {
            sd[c]
                * (0..3)
                    .map(|i| template_coef(tpl, i, c).abs())
                    .fold(0.0, f64::max)
        };
        let over: Vec<usize> = (0..free.len())
            .filter(|&a| free[a] != 3 && v[a] > p.max_vif)
            .collect();
        let Some(&weak) = over
            .iter()
            .min_by(|&&a, &&b| strength(free[a]).total_cmp(&strength(free[b])))
        else {
            return;
        };
        let c = free[weak];
        let partner = (0..free.len())
            .filter(|&b| b != weak && free[b] != 3)
            .max_by(|&a, &b| corr(&x, weak, a).abs().total_cmp(&corr(&x, weak, b).abs()))
            .map(|b| column_name(tpl, free[b]))
            .unwrap_or_else(|| "the others".into());
        let cname = column_name(tpl, c);
        kept.push((
            c,
            format!(
                "collinear with {partner} (VIF {:.0} > {}); fly {cname} inputs with {partner} held to break it",
                v[weak], p.max_vif
            ),
        ));
        free.remove(weak);
    }
}

fn corr(x: &DMatrix<f64>, a: usize, b: usize) -> f64 {
    let (ca, cb) = (x.column(a), x.column(b));
    let (ma, mb) = (ca.mean(), cb.mean());
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for k in 0..x.nrows() {
        let (u, w) = (ca[k] - ma, cb[k] - mb);
        sab += u * w;
        saa += u * u;
        sbb += w * w;
    }
    if saa > 0.0 && sbb > 0.0 {
        sab / (saa * sbb).sqrt()
    } else {
        0.0
    }
}

/// Targets of axis i on `rows`, minus the kept columns' template contribution.
pub fn target(
    r: &Regressors,
    rows: &[usize],
    plan: &Plan,
    tpl: &Template,
    i: usize,
) -> DVector<f64> {
    DVector::from_iterator(
        rows.len(),
        rows.iter().map(|&k| {
            let fixed: f64 = plan
                .kept
                .iter()
                .map(|(c, _)| template_coef(tpl, i, *c) * r.rows[k][*c])
                .sum();
            r.y[k][i] - fixed
        }),
    )
}

/// One axis's robust fit on the fit rows `rows`, flights weighted alike: with one flight the
/// Huber IRLS of [`regress::fit`]; with several, a first fit gives each flight's robust residual
/// scale σ_g (1.4826·MAD), and the fit is redone with flight g's rows scaled by 1/σ_g, the
/// scales re-estimated from each pass's residuals ([`FLIGHT_WEIGHT_ITERATIONS`] passes; feasible
/// weighted least squares for noise whose variance differs between flights, e.g. calm air and
/// turbulence). A flight without residual scale (no fit row, or all residuals 0) gets weight 0.
/// θ and its covariance are those of the weighted fit (the covariance is invariant to a common
/// scale of the weights). None when singular.
pub fn weighted_fit(
    r: &Regressors,
    rows: &[usize],
    x: &DMatrix<f64>,
    y: &DVector<f64>,
    p: &IdentifyParams,
) -> Option<regress::LsFit> {
    let mut f = regress::fit(x, y, p.huber_k, p.irls_iterations)?;
    let n_flights = r.n_flights();
    if n_flights <= 1 {
        return Some(f);
    }
    for _ in 0..FLIGHT_WEIGHT_ITERATIONS {
        // Residuals in the original units, whatever the weights of the previous pass.
        let e = y - x * DVector::from_vec(f.theta.clone());
        let scale: Vec<f64> = (0..n_flights)
            .map(|g| {
                let eg: Vec<f64> = (0..rows.len())
                    .filter(|&a| r.flight[rows[a]] == g)
                    .map(|a| e[a])
                    .collect();
                let s = regress::mad_sigma(&eg);
                if s > 0.0 && s.is_finite() {
                    1.0 / s
                } else {
                    0.0
                }
            })
            .collect();
        let w = DVector::from_iterator(rows.len(), rows.iter().map(|&k| scale[r.flight[k]]));
        let xw = DMatrix::from_fn(x.nrows(), x.ncols(), |a, b| w[a] * x[(a, b)]);
        let yw = y.component_mul(&w);
        f = regress::fit(&xw, &yw, p.huber_k, p.irls_iterations)?;
    }
    Some(f)
}

/// Passes of the flight weighting: the first pass's residual scales are those of an unweighted
/// fit, which a turbulent flight spoils for the calm one too; the scales settle in 2-3 passes.
const FLIGHT_WEIGHT_ITERATIONS: usize = 4;

/// Servo-lag cost: Σ over axes and flights g of (n_g / n)·ln(residual variance of flight g)
/// on the fit part (one flight: ln of the residual variance).
pub fn lag_cost(r: &Regressors, s: &Split, plan: &Plan, tpl: &Template, p: &IdentifyParams) -> f64 {
    let x = matrix(r, &s.fit, &plan.free);
    let n_flights = r.n_flights();
    (0..3)
        .map(|i| {
            let y = target(r, &s.fit, plan, tpl, i);
            let Some(f) = weighted_fit(r, &s.fit, &x, &y, p) else {
                return f64::INFINITY;
            };
            let e = &y - &x * DVector::from_vec(f.theta);
            let n = e.len().max(1) as f64;
            // Σ ln(residual variance): the Gaussian log-likelihood with each axis's (and each
            // flight's) noise variance profiled out, so a relative improvement counts alike on
            // every axis (a sum of variances lets the worst-modelled axis choose the servo).
            (0..n_flights)
                .map(|g| {
                    let (mut ss, mut ng) = (0.0, 0usize);
                    for (a, &k) in s.fit.iter().enumerate() {
                        if r.flight[k] == g {
                            ss += e[a] * e[a];
                            ng += 1;
                        }
                    }
                    if ng == 0 {
                        0.0
                    } else {
                        ng as f64 / n * (ss / ng as f64).max(f64::MIN_POSITIVE).ln()
                    }
                })
                .sum::<f64>()
        })
        .sum()
}
