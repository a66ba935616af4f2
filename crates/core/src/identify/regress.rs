//! Robust weighted least squares for one axis, with the statistics the report needs.
//!
//! Input: rows X (n × p, the free columns only), targets y (rad/s²), Huber threshold k (in
//! robust standard deviations) and an iteration count. Output: [`LsFit`]: θ, the covariance
//! of θ, the final weights, the robust residual scale (rad/s²), the condition number of the
//! column-normalised weighted normal matrix and the correlation matrix of θ.
//!
//! Method: iteratively reweighted least squares with Huber weights w = min(1, kσ/|e|), σ =
//! 1.4826·MAD of the residuals, started from ordinary least squares. Covariance: σ_w²·(XᵀWX)⁻¹
//! with σ_w² the weighted residual variance, inflated by (1+ρ1)/(1−ρ1) for the residuals'
//! lag-1 autocorrelation ρ1 (AR(1) effective sample size; smoothed, sampled dynamics leave
//! correlated residuals, so the plain formula would be optimistic). Columns are scaled to unit
//! norm before solving (the returned values are unscaled).

use nalgebra::{DMatrix, DVector};

/// Result of one axis fit.
#[derive(Debug, Clone)]
pub struct LsFit {
    pub theta: Vec<f64>,
    pub cov: DMatrix<f64>,
    pub weights: Vec<f64>,
    pub sigma: f64,
    pub condition: f64,
}

impl LsFit {
    /// Correlation matrix of θ.
    pub fn correlation(&self) -> Vec<Vec<f64>> {
        let p = self.theta.len();
        let sd: Vec<f64> = (0..p).map(|i| self.cov[(i, i)].max(0.0).sqrt()).collect();
        (0..p)
            .map(|i| {
                (0..p)
                    .map(|j| {
                        let d = sd[i] * sd[j];
                        if d > 0.0 {
                            self.cov[(i, j)] / d
                        } else {
                            0.0
                        }
                    })
                    .collect()
            })
            .collect()
    }
}

/// Robust standard deviation: 1.4826 × the median absolute value (0 for no sample).
pub fn mad_sigma(e: &[f64]) -> f64 {
    let mut a: Vec<f64> = e.iter().map(|v| v.abs()).collect();
    if a.is_empty() {
        return 0.0;
    }
    let mid = a.len() / 2;
    // The element a full sort would put at `mid` (exact order statistic, no full sort).
    let (_, m, _) = a.select_nth_unstable_by(mid, f64::total_cmp);
    1.4826 * *m
}

/// The rows of X with every column divided by its scale, row-major (n × p).
fn scaled_rows(x: &DMatrix<f64>, scale: &DVector<f64>) -> Vec<f64> {
    let p = x.ncols();
    let mut out = Vec::with_capacity(x.nrows() * p);
    for k in 0..x.nrows() {
        out.extend((0..p).map(|j| x[(k, j)] / scale[j]));
    }
    out
}

/// Solve the weighted normal equations of the scaled rows `xs` (row-major, p columns);
/// None when singular.
fn solve(
    xs: &[f64],
    p: usize,
    y: &DVector<f64>,
    w: &[f64],
    scale: &DVector<f64>,
) -> Option<(DVector<f64>, DMatrix<f64>)> {
    let mut a = DMatrix::<f64>::zeros(p, p);
    let mut b = DVector::<f64>::zeros(p);
    // Σ w_k r_k r_kᵀ (its lower triangle, the only part the Cholesky factorisation reads) and
    // Σ w_k y_k r_k over the scaled rows r_k, accumulated in place.
    let mut wr = vec![0.0; p];
    for ((&wk, r), &yk) in w.iter().zip(xs.chunks_exact(p)).zip(y.iter()) {
        for (q, &rj) in wr.iter_mut().zip(r) {
            *q = wk * rj;
        }
        let wy = wk * yk;
        for j in 0..p {
            for i in j..p {
                a[(i, j)] += wr[i] * r[j];
            }
            b[j] += wy * r[j];
        }
    }
    let inv = a.clone().cholesky()?.inverse();
    let th = &inv * b;
    Some((th.component_div(scale), inv))
}

/// Robust fit of y ≈ X θ.
pub fn fit(x: &DMatrix<f64>, y: &DVector<f64>, huber_k: f64, iterations: usize) -> Option<LsFit> {
    let (n, p) = (x.nrows(), x.ncols());
    if n <= p {
        return None;
    }
    let scale = DVector::from_fn(p, |j, _| x.column(j).norm().max(1e-300));
    let mut w = vec![1.0; n];
    let xs = scaled_rows(x, &scale);
    let (mut th, mut inv) = solve(&xs, p, y, &w, &scale)?;
    for _ in 0..iterations {
        let e = y - x * &th;
        let s = mad_sigma(e.as_slice());
        if s <= 0.0 {
            break;
        }
        for k in 0..n {
            let a = e[k].abs();
            w[k] = if a <= huber_k * s {
                1.0
            } else {
                huber_k * s / a
            };
        }
        (th, inv) = solve(&xs, p, y, &w, &scale)?;
    }
    let e = y - x * &th;
    let sw: f64 = w.iter().sum();
    let var =
        w.iter().zip(e.iter()).map(|(w, e)| w * e * e).sum::<f64>() / (sw - p as f64).max(1.0);
    let rho1 = lag1(e.as_slice()).clamp(0.0, 0.99);
    let infl = (1.0 + rho1) / (1.0 - rho1);
    // inv is the inverse of the scaled normal matrix: unscale both sides.
    let cov = DMatrix::from_fn(p, p, |i, j| {
        inv[(i, j)] / (scale[i] * scale[j]) * var * infl
    });
    Some(LsFit {
        theta: th.iter().copied().collect(),
        cov,
        weights: w,
        sigma: mad_sigma(e.as_slice()),
        condition: condition(&inv),
    })
}

/// Condition number (2-norm) of the scaled matrix whose normal-matrix inverse is `inv`.
fn condition(inv: &DMatrix<f64>) -> f64 {
    let ev = inv.clone().symmetric_eigenvalues();
    let (lo, hi) = ev
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), v| (l.min(*v), h.max(*v)));
    if lo > 0.0 {
        (hi / lo).sqrt()
    } else {
        f64::INFINITY
    }
}

fn lag1(e: &[f64]) -> f64 {
    let n = e.len();
    if n < 3 {
        return 0.0;
    }
    let m = e.iter().sum::<f64>() / n as f64;
    let c0: f64 = e.iter().map(|v| (v - m) * (v - m)).sum();
    let c1: f64 = e.windows(2).map(|w| (w[0] - m) * (w[1] - m)).sum();
    if c0 > 0.0 {
        c1 / c0
    } else {
        0.0
    }
}

/// Variance inflation factor of every column of X (with the others, constant included in X).
pub fn vif(x: &DMatrix<f64>) -> Vec<f64> {
    let p = x.ncols();
    (0..p)
        .map(|j| {
            let yj = x.column(j).into_owned();
            let others: Vec<usize> = (0..p).filter(|&i| i != j).collect();
            let xo = x.select_columns(&others);
            let xo = if others.is_empty() {
                DMatrix::from_element(x.nrows(), 1, 1.0)
            } else {
                xo
            };
            let Some(f) = fit(&xo, &yj, 1e9, 0) else {
                return f64::INFINITY;
            };
            let e = &yj - &xo * DVector::from_vec(f.theta);
            let m = yj.mean();
            let sst: f64 = yj.iter().map(|v| (v - m) * (v - m)).sum();
            let sse = e.norm_squared();
            // A column that does not vary (the constant) is measured against zero.
            let sst = if sst > 1e-12 * yj.norm_squared() {
                sst
            } else {
                yj.norm_squared()
            };
            if sse > 0.0 {
                sst / sse
            } else {
                f64::INFINITY
            }
        })
        .collect()
}
