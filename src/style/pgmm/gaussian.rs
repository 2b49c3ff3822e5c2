//! One Gaussian, factored once: its whitening factor and normalising constant, the log
//! density at a point and a stable log-sum-exp (what both EM and synthesis evaluate).

use nalgebra::{Cholesky, DMatrix};

/// A Gaussian's normalising constant and whitening factor `L^-1` (`cov = L L^T`).
#[derive(Clone, Debug)]
pub(super) struct Gaussian {
    pub(super) whiten: DMatrix<f64>,
    pub(super) log_norm: f64,
}

impl Gaussian {
    /// From a positive definite covariance (it has been floored, so Cholesky succeeds; a
    /// jitter is added if rounding makes it fail).
    pub(super) fn new(cov: DMatrix<f64>) -> Self {
        let d = cov.nrows();
        let mut jitter = 0.0;
        let chol = loop {
            let c = &cov + DMatrix::identity(d, d) * jitter;
            if let Some(ch) = Cholesky::new(c) {
                break ch;
            }
            jitter = if jitter == 0.0 {
                1e-12 * (cov.trace() / d as f64).abs().max(1e-300)
            } else {
                jitter * 10.0
            };
        };
        let l = chol.l();
        let log_det: f64 = 2.0 * l.diagonal().iter().map(|v| v.ln()).sum::<f64>();
        let whiten = l
            .solve_lower_triangular(&DMatrix::identity(d, d))
            .unwrap_or_else(|| DMatrix::identity(d, d));
        Gaussian {
            whiten,
            log_norm: -0.5 * (d as f64 * (2.0 * std::f64::consts::PI).ln() + log_det),
        }
    }
}

/// The log density of `g` centred on `mean` at `at`.
pub(super) fn log_density_at(g: &Gaussian, mean: &[f64], at: &[f64]) -> f64 {
    let d = mean.len();
    let mut quad = 0.0;
    for i in 0..d {
        let mut v = 0.0;
        for j in 0..=i {
            v += g.whiten[(i, j)] * (at[j] - mean[j]);
        }
        quad += v * v;
    }
    g.log_norm - 0.5 * quad
}

/// `ln sum exp v`, without overflow (negative infinity for no finite term).
pub(super) fn log_sum_exp(v: &[f64]) -> f64 {
    let m = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !m.is_finite() {
        return m;
    }
    m + v.iter().map(|x| (x - m).exp()).sum::<f64>().ln()
}
