//! Hannan-Rissanen fitting: a long autoregression estimates the innovations, then the series
//! is regressed on its own lags and on those estimated innovations.
//!
//! In: one series (a pendulum angle, a character's phase). Out: the regression problem of
//! stage two ([`LagDesign`]: linear columns, kernel-plane points, targets), and the linear
//! ARMA fitted from it by Bayesian linear regression with a weak Gaussian prior. BARMA
//! (`barma.rs`) adds kernels to the same design.

use nalgebra::{DMatrix, DVector};

use super::model::{ArmaModel, KernelPlane, MAX_ORDER, series_amplitude};

/// Why a series cannot be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// The series is too short for the orders asked.
    #[error("series of {len} values is too short for ARMA({p}, {q}): need at least {need}")]
    TooShort {
        /// Length of the series.
        len: usize,
        /// AR order asked.
        p: usize,
        /// MA order asked.
        q: usize,
        /// Minimum length for those orders.
        need: usize,
    },
    /// An order is zero where it must not be, or above [`MAX_ORDER`].
    #[error("order {what} = {value} is outside 1..={MAX_ORDER}")]
    Order {
        /// Which order (`p` or `q`).
        what: &'static str,
        /// The value asked.
        value: usize,
    },
    /// The series holds a NaN or an infinity.
    #[error("series value {index} is not finite")]
    NotFinite {
        /// Index of the first bad value.
        index: usize,
    },
    /// The series is constant: nothing to learn.
    #[error("series is constant")]
    Constant,
    /// The normal equations could not be solved (should not happen with the prior).
    #[error("regression is numerically singular")]
    Singular,
}

/// Orders and prior of a Hannan-Rissanen fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmaOrders {
    /// AR order p (number of lags).
    pub p: usize,
    /// MA order q (number of lagged innovations); may be 0.
    pub q: usize,
}

impl Default for ArmaOrders {
    /// The paper's p = q = 10.
    fn default() -> Self {
        ArmaOrders { p: 10, q: 10 }
    }
}

/// Ridge precision of the weak Gaussian prior, relative to the mean diagonal of `X^T X`:
/// small enough to leave well-determined coefficients alone, large enough to pin down the
/// directions a noise-free, collinear lag matrix leaves undetermined.
pub const RELATIVE_RIDGE: f64 = 1e-10;

/// Stage two of Hannan-Rissanen as a regression problem.
#[derive(Debug, Clone)]
pub struct LagDesign {
    /// Orders of the model.
    pub orders: ArmaOrders,
    /// Linear columns, one row per target: `[1, d_{t-1}..d_{t-p}, a_{t-1}..a_{t-q}]` where
    /// `a` are the stage-one innovation estimates.
    pub linear: DMatrix<f64>,
    /// The kernel plane of the lag vectors, and each row's point in it.
    pub plane: KernelPlane,
    /// Each row's kernel-plane point.
    pub points: Vec<[f64; 2]>,
    /// Targets `d_t`.
    pub target: DVector<f64>,
    /// Smallest and largest series value.
    pub range: [f64; 2],
    /// Amplitude of the series ([`series_amplitude`]).
    pub amplitude: f64,
}

impl LagDesign {
    /// Builds the design for `series` with the given orders; the long AR of stage one has
    /// order `max(2 (p + q), 20)` (capped so that enough rows remain).
    pub fn new(series: &[f64], orders: ArmaOrders) -> Result<LagDesign, FitError> {
        let ArmaOrders { p, q } = orders;
        if p == 0 || p > MAX_ORDER {
            return Err(FitError::Order {
                what: "p",
                value: p,
            });
        }
        if q > MAX_ORDER {
            return Err(FitError::Order {
                what: "q",
                value: q,
            });
        }
        if let Some(index) = series.iter().position(|x| !x.is_finite()) {
            return Err(FitError::NotFinite { index });
        }
        let long = (2 * (p + q)).max(20);
        let start = long + q.max(p);
        let need = start + 4 * (1 + p + q) + 8;
        if series.len() < need {
            return Err(FitError::TooShort {
                len: series.len(),
                p,
                q,
                need,
            });
        }
        let lo = series.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = series.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        if hi - lo <= f64::EPSILON * hi.abs().max(1.0) {
            return Err(FitError::Constant);
        }
        let innovations = long_ar_innovations(series, long)?;
        let rows = series.len() - start;
        let cols = 1 + p + q;
        let mut linear = DMatrix::zeros(rows, cols);
        let mut target = DVector::zeros(rows);
        for r in 0..rows {
            let t = start + r;
            target[r] = series[t];
            linear[(r, 0)] = 1.0;
            for i in 1..=p {
                linear[(r, i)] = series[t - i];
            }
            for i in 1..=q {
                linear[(r, p + i)] = innovations[t - i];
            }
        }
        let lag_rows = linear.columns(1, p).into_owned();
        let plane = principal_plane(&lag_rows);
        let points = (0..rows)
            .map(|r| {
                let lags: Vec<f64> = lag_rows.row(r).iter().cloned().collect();
                plane.project(&lags)
            })
            .collect();
        Ok(LagDesign {
            orders,
            linear,
            plane,
            points,
            target,
            range: [lo, hi],
            amplitude: series_amplitude(series),
        })
    }

    /// Splits a coefficient vector over the linear columns into (intercept, phi, kappa).
    pub fn split_linear(&self, beta: &[f64]) -> (f64, Vec<f64>, Vec<f64>) {
        let p = self.orders.p;
        let phi = beta[1..=p].to_vec();
        // The innovation columns hold +a_{t-i}; the model subtracts kappa_i a_{t-i}.
        let kappa = beta[p + 1..].iter().map(|b| -b).collect();
        (beta[0], phi, kappa)
    }
}

/// Innovation estimates from a least-squares AR(`order`): zero for the first `order` values.
fn long_ar_innovations(series: &[f64], order: usize) -> Result<Vec<f64>, FitError> {
    let rows = series.len() - order;
    let mut x = DMatrix::zeros(rows, order + 1);
    let mut y = DVector::zeros(rows);
    for r in 0..rows {
        let t = order + r;
        y[r] = series[t];
        x[(r, 0)] = 1.0;
        for i in 1..=order {
            x[(r, i)] = series[t - i];
        }
    }
    let beta = ridge_solve(&x, &y, RELATIVE_RIDGE)?;
    let fitted = &x * &beta;
    let mut innovations = vec![0.0; series.len()];
    for r in 0..rows {
        innovations[order + r] = y[r] - fitted[r];
    }
    Ok(innovations)
}

/// The two leading principal directions of the lag vectors, whitened.
fn principal_plane(lags: &DMatrix<f64>) -> KernelPlane {
    let (rows, p) = lags.shape();
    let mean: Vec<f64> = (0..p).map(|j| lags.column(j).mean()).collect();
    let mut centred = lags.clone();
    for (j, m) in mean.iter().enumerate() {
        centred.column_mut(j).add_scalar_mut(-m);
    }
    let cov = centred.transpose() * &centred / rows as f64;
    let eig = cov.symmetric_eigen();
    let mut order: Vec<usize> = (0..p).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let row = |k: usize| -> Vec<f64> {
        let j = order[k.min(p - 1)];
        let scale = eig.eigenvalues[j].max(f64::MIN_POSITIVE).sqrt();
        // Sign convention: the first lag's loading is non-negative, so the plane does not
        // flip between fits of similar data.
        let sign = if eig.eigenvectors[(0, j)] < 0.0 {
            -1.0
        } else {
            1.0
        };
        (0..p)
            .map(|i| sign * eig.eigenvectors[(i, j)] / scale)
            .collect()
    };
    KernelPlane {
        mean,
        rows: [row(0), row(1)],
    }
}

/// Posterior mean of Bayesian linear regression with prior precision
/// `relative * mean(diag(X^T X))` on every coefficient.
pub fn ridge_solve(
    x: &DMatrix<f64>,
    y: &DVector<f64>,
    relative: f64,
) -> Result<DVector<f64>, FitError> {
    let mut gram = x.transpose() * x;
    let m = gram.nrows();
    let mean_diag = gram.diagonal().sum() / m as f64;
    for i in 0..m {
        gram[(i, i)] += relative * mean_diag;
    }
    let rhs = x.transpose() * y;
    let chol = nalgebra::Cholesky::new(gram).ok_or(FitError::Singular)?;
    Ok(chol.solve(&rhs))
}

/// Fits a linear ARMA(p, q) by Hannan-Rissanen: the paper's model with no kernels.
pub fn fit_linear(series: &[f64], orders: ArmaOrders) -> Result<ArmaModel, FitError> {
    let design = LagDesign::new(series, orders)?;
    let beta = ridge_solve(&design.linear, &design.target, RELATIVE_RIDGE)?;
    let residual = &design.target - &design.linear * &beta;
    let innovation_scale = (residual.norm_squared() / residual.len() as f64).sqrt();
    let (intercept, phi, kappa) = design.split_linear(beta.as_slice());
    Ok(ArmaModel {
        intercept,
        phi,
        kappa,
        plane: None,
        kernels: Vec::new(),
        innovation_scale,
        range: design.range,
        amplitude: design.amplitude,
    })
}
