//! BARMA: the linear ARMA of `fit` plus ERBF kernels over the lag vector, fitted by the
//! RJMCMC sampler of [`crate::regress`] (paper A, eqs. 7-10; DESIGN 4.4).
//!
//! The kernels live on the kernel plane (two whitened principal directions of the lag
//! vectors, see [`super::model`]): for a second-order motion such as a pendulum, the lag
//! vectors fill a two-dimensional sheet (angle and angular velocity), and the
//! amplitude-dependent period is a smooth function on that sheet. The ERBF prior orients
//! each kernel along the trajectory through its centre, so kernels stretch along the data
//! manifold and interpolate between the windings of a decaying swing.
//!
//! The sampler wants linearly independent flat-prior columns, and the lags of a smooth,
//! noise-free series are nearly collinear; the linear block is therefore re-expressed in its
//! well-determined principal directions (eigenvalues above [`LINEAR_RANK_TOLERANCE`] of the
//! largest), and the coefficients mapped back afterwards.
//!
//! The Rao-Blackwellised posterior mean uses every kernel the chain ever visited; the
//! compact fitted form keeps the `compact_kernels` that contribute most and re-solves the
//! coefficients conditional on them (the posterior mean given those kernels and the chain's
//! mean coefficient precision), so a forecast step evaluates a few dozen kernels.

use nalgebra::{DMatrix, DVector};

use crate::regress::{
    AxisPrior, BasisFamily, ErbfFamily, GammaPrior, InputPoints, RegressError, RegressionData,
    SamplerDiagnostics, SamplerSettings, kmeans_kernels, sample,
};
use crate::seeded_rng::seeded_rng;

use super::fit::{ArmaOrders, FitError, LagDesign};
use super::model::{ArmaModel, MAX_KERNELS, PlaneKernel};

/// Linear directions whose eigenvalue (of the column-normalised Gram matrix) is below this
/// fraction of the largest are dropped: the data do not determine them.
pub const LINEAR_RANK_TOLERANCE: f64 = 1e-10;

/// Why a BARMA fit failed.
#[derive(Debug, thiserror::Error)]
pub enum BarmaError {
    /// The series or orders are unusable.
    #[error(transparent)]
    Fit(#[from] FitError),
    /// The sampler refused the problem.
    #[error("kernel regression: {0}")]
    Regress(#[from] RegressError),
    /// No model passed the stability check, not even the stationary linear ARMA.
    #[error("no stable model: {0}")]
    Unstable(String),
}

/// How to fit a BARMA model.
#[derive(Debug, Clone, PartialEq)]
pub struct BarmaSettings {
    /// AR and MA orders (paper: p = q = 10).
    pub orders: ArmaOrders,
    /// The RJMCMC chain (iterations, `k_max`, priors, seed). Its noise prior's rate is
    /// multiplied by the variance of the series, so the defaults mean the same for a phase
    /// in [0, 1] and an angle in radians.
    pub sampler: SamplerSettings,
    /// ERBF semi-axis prior, as fractions of the kernel plane's bounding-box diagonal.
    pub axis_prior: AxisPrior,
    /// Kernels the chain starts from (k-means of the kernel-plane points).
    pub initial_kernels: usize,
    /// Most kernels kept in the compact fitted form (at most [`MAX_KERNELS`]).
    pub compact_kernels: usize,
}

impl Default for BarmaSettings {
    fn default() -> Self {
        BarmaSettings {
            orders: ArmaOrders::default(),
            sampler: SamplerSettings {
                k_max: 40,
                // A vague prior on the noise precision whose rate is far below the misfit
                // of any real fit: a noise-free pendulum has residuals near 1e-6 of its
                // amplitude, and a rate of 0.05 (pixel units) would swamp them.
                noise_prior: GammaPrior {
                    shape: 0.05,
                    rate: 0.05 * 1e-14,
                },
                ..SamplerSettings::default()
            },
            axis_prior: AxisPrior {
                min_fraction: 0.05,
                max_fraction: 0.6,
                ratio_min: 0.2,
            },
            initial_kernels: 10,
            compact_kernels: 40,
        }
    }
}

/// A fitted BARMA model and what the fit did.
#[derive(Debug, Clone)]
pub struct BarmaFit {
    /// The compact fitted form.
    pub model: ArmaModel,
    /// The chain's diagnostics (posterior mean of k, acceptance rates, noise estimate).
    pub diagnostics: SamplerDiagnostics,
    /// Distinct kernels the chain visited after burn-in (the full posterior mean's size).
    pub kernels_visited: usize,
    /// In-sample one-step RMS error of the full posterior mean.
    pub posterior_rms: f64,
    /// In-sample one-step RMS error of the compact form.
    pub compact_rms: f64,
    /// Linear directions kept out of `1 + p + q`.
    pub linear_rank: usize,
}

/// Fits BARMA to `series` (Hannan-Rissanen stage one, then RJMCMC kernel regression).
pub fn fit_barma(series: &[f64], settings: &BarmaSettings) -> Result<BarmaFit, BarmaError> {
    let design = LagDesign::new(series, settings.orders)?;
    let n = design.target.len();
    let (basis, reduced) = independent_directions(&design.linear);
    let mut flat = Vec::with_capacity(2 * n);
    for z in &design.points {
        flat.extend_from_slice(z);
    }
    let inputs = InputPoints::from_rows(2, flat)
        .ok_or_else(|| RegressError::Shape("kernel-plane points".into()))?;
    let family = ErbfFamily::new(&inputs, plane_diagonal(&design.points), settings.axis_prior);
    let target = DMatrix::from_column_slice(n, 1, design.target.as_slice());
    let data = RegressionData::new(inputs.clone(), reduced.clone(), target)?;
    let mut sampler = settings.sampler.clone();
    let variance = design.target.variance().max(f64::MIN_POSITIVE);
    sampler.noise_prior.rate *= variance;
    let mut rng = seeded_rng(sampler.seed ^ 0x00BA_12AA);
    let initial = kmeans_kernels(&inputs, settings.initial_kernels, &family, &mut rng);
    let posterior = sample(&family, &data, &initial, &sampler)?;

    let full_prediction = posterior.mean(&family, &inputs, &reduced)?;
    let posterior_rms = rms(&design.target, &full_prediction.column(0).into_owned());

    // Compact form: the kernels that contribute most to the posterior mean.
    let weights = posterior.kernel_mean(0);
    let mut column = vec![0.0; n];
    let mut ranked: Vec<(f64, usize)> = posterior
        .kernels()
        .iter()
        .enumerate()
        .map(|(j, k)| {
            family.eval_column(k, &inputs, &mut column);
            let norm = column.iter().map(|v| v * v).sum::<f64>().sqrt();
            (weights[j].abs() * norm, j)
        })
        .collect();
    ranked.sort_by(|a, b| b.0.total_cmp(&a.0));
    let kept: Vec<usize> = ranked
        .iter()
        .take(settings.compact_kernels.min(MAX_KERNELS))
        .filter(|(c, _)| *c > 0.0)
        .map(|&(_, j)| j)
        .collect();
    let m0 = reduced.ncols();
    let mut x = DMatrix::zeros(n, m0 + kept.len());
    x.columns_mut(0, m0).copy_from(&reduced);
    for (i, &j) in kept.iter().enumerate() {
        family.eval_column(&posterior.kernels()[j], &inputs, &mut column);
        x.column_mut(m0 + i).copy_from_slice(&column);
    }
    let precision = posterior.diagnostics.mean_precision;
    let coefficients = conditional_mean(&x, &design.target, m0, precision)?;
    let compact_rms = rms(&design.target, &(&x * &coefficients));

    let linear = &basis * coefficients.rows(0, m0);
    let (intercept, phi, kappa) = design.split_linear(linear.as_slice());
    let kernels = kept
        .iter()
        .enumerate()
        .map(|(i, &j)| {
            let k = &posterior.kernels()[j];
            plane_kernel(k.centre, k.angle, k.major, k.minor, coefficients[m0 + i])
        })
        .collect();
    let model = ArmaModel {
        intercept,
        phi,
        kappa,
        plane: Some(design.plane.clone()),
        kernels,
        innovation_scale: compact_rms,
        range: design.range,
        amplitude: design.amplitude,
    };
    Ok(BarmaFit {
        model,
        kernels_visited: posterior.kernels().len(),
        diagnostics: posterior.diagnostics,
        posterior_rms,
        compact_rms,
        linear_rank: m0,
    })
}

/// The well-determined directions of the linear columns: `(B, X B)` where the columns of
/// `X B` are orthogonal with eigenvalues above the tolerance.
fn independent_directions(x: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
    let m = x.ncols();
    let norms: Vec<f64> = (0..m)
        .map(|j| x.column(j).norm().max(f64::MIN_POSITIVE))
        .collect();
    let mut scaled = x.clone();
    for (j, norm) in norms.iter().enumerate() {
        scaled.column_mut(j).scale_mut(1.0 / norm);
    }
    let eig = (scaled.transpose() * &scaled).symmetric_eigen();
    let largest = eig.eigenvalues.max();
    let keep: Vec<usize> = (0..m)
        .filter(|&j| eig.eigenvalues[j] > LINEAR_RANK_TOLERANCE * largest)
        .collect();
    let mut basis = DMatrix::zeros(m, keep.len());
    for (c, &j) in keep.iter().enumerate() {
        for i in 0..m {
            basis[(i, c)] = eig.eigenvectors[(i, j)] / norms[i];
        }
    }
    let reduced = x * &basis;
    (basis, reduced)
}

/// Posterior mean of the coefficients given the columns of `x`: the first `flat` columns
/// with a flat prior, the rest with prior precision `precision` (in units of the noise).
fn conditional_mean(
    x: &DMatrix<f64>,
    y: &DVector<f64>,
    flat: usize,
    precision: f64,
) -> Result<DVector<f64>, RegressError> {
    let mut gram = x.transpose() * x;
    for j in flat..gram.nrows() {
        gram[(j, j)] += precision;
    }
    let rhs = x.transpose() * y;
    let chol = gram
        .cholesky()
        .ok_or_else(|| RegressError::Shape("compact kernel columns are dependent".into()))?;
    Ok(chol.solve(&rhs))
}

/// The compact-form kernel of an ERBF (centre, major-axis angle, semi-axes).
fn plane_kernel(centre: [f64; 2], angle: f64, major: f64, minor: f64, weight: f64) -> PlaneKernel {
    let (sin, cos) = angle.sin_cos();
    let ia = 1.0 / (major * major);
    let ib = 1.0 / (minor * minor);
    PlaneKernel {
        centre,
        precision: [
            cos * cos * ia + sin * sin * ib,
            cos * sin * (ia - ib),
            sin * sin * ia + cos * cos * ib,
        ],
        weight,
    }
}

fn plane_diagonal(points: &[[f64; 2]]) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for z in points {
        for k in 0..2 {
            lo[k] = lo[k].min(z[k]);
            hi[k] = hi[k].max(z[k]);
        }
    }
    ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2))
        .sqrt()
        .max(1e-9)
}

fn rms(target: &DVector<f64>, prediction: &DVector<f64>) -> f64 {
    ((target - prediction).norm_squared() / target.len().max(1) as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::regress::Erbf;

    #[test]
    fn compact_kernel_matches_the_regress_erbf() {
        let e = Erbf::new([0.3, -0.2], 0.7, 1.5, 0.4);
        let k = plane_kernel(e.centre, e.angle, e.major, e.minor, 2.0);
        for z in [[0.0, 0.0], [1.0, 0.5], [-0.7, 0.9]] {
            assert!((k.eval(z) - 2.0 * e.value(z[0], z[1])).abs() < 1e-12);
        }
    }
}
