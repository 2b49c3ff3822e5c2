//! What the sampler gives back: the Rao-Blackwellised posterior and the chain's diagnostics.

use std::time::Duration;

use nalgebra::DMatrix;

use crate::regress::basis::{BasisFamily, InputPoints};
use crate::regress::cholesky::solve_packed_lower_in_place;
use crate::regress::error::RegressError;

/// Proposals and acceptances of one move type.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MoveStats {
    /// Times this move was chosen (including those rejected at a bound of `k`).
    pub proposed: u64,
    /// Times it was accepted.
    pub accepted: u64,
}

impl MoveStats {
    /// Accepted / proposed (0 when never proposed).
    pub fn rate(&self) -> f64 {
        if self.proposed == 0 {
            0.0
        } else {
            self.accepted as f64 / self.proposed as f64
        }
    }
}

/// What the chain did, for the `fit` summary and for tests.
#[derive(Debug, Clone, PartialEq)]
pub struct SamplerDiagnostics {
    /// Posterior mean of the number of kernels.
    pub mean_k: f64,
    /// `k` after every post-burn-in iteration.
    pub k_trace: Vec<u32>,
    /// Birth moves.
    pub birth: MoveStats,
    /// Death moves.
    pub death: MoveStats,
    /// Move moves (death + birth in one step).
    pub movement: MoveStats,
    /// Posterior estimate of the noise standard deviation: `sqrt(E[sigma^2 | Y])`.
    pub noise_sigma: f64,
    /// Posterior mean of the coefficient precision `p`.
    pub mean_precision: f64,
    /// Wall time of the chain.
    pub elapsed: Duration,
}

/// One post-burn-in state kept for the posterior standard deviation.
#[derive(Debug, Clone)]
pub(super) struct StoredDraw {
    /// Pool index of each kernel column, in column order.
    pub(super) kernel_ids: Vec<u32>,
    /// Posterior mean coefficients, output-major: `mu[c * m + j]`.
    pub(super) mu: Vec<f64>,
    /// Packed lower Cholesky factor of `Lambda`.
    pub(super) factor: Vec<f64>,
    /// `E[sigma^2 | state] = b_n / (a_n - 1)`.
    pub(super) noise_var: f64,
}

/// The fitted regression: Rao-Blackwellised posterior mean and standard deviation.
#[derive(Debug, Clone)]
pub struct Posterior<K> {
    pub(super) linear_dim: usize,
    pub(super) outputs: usize,
    /// Averaged linear coefficients, output-major `[c * m0 + i]`.
    pub(super) linear_mean: Vec<f64>,
    /// Every kernel present after burn-in.
    pub(super) kernels: Vec<K>,
    /// Each kernel's averaged coefficient (zero while absent), `[id * c + c']`.
    pub(super) kernel_mean: Vec<f64>,
    pub(super) draws: Vec<StoredDraw>,
    /// What the chain did.
    pub diagnostics: SamplerDiagnostics,
}

impl<K> Posterior<K> {
    /// Number of output columns.
    pub fn outputs(&self) -> usize {
        self.outputs
    }

    /// Distinct kernels that were part of the chain after burn-in.
    pub fn kernels(&self) -> &[K] {
        &self.kernels
    }

    /// Posterior-mean coefficients of the flat-prior columns for output `output`
    /// (length m0), so a caller can store the fitted function in its own compact form.
    pub fn linear_mean(&self, output: usize) -> &[f64] {
        let m0 = self.linear_dim;
        &self.linear_mean[output * m0..(output + 1) * m0]
    }

    /// Posterior-mean coefficient of each kernel of [`kernels`](Self::kernels) for output
    /// `output` (zero-filled over the iterations a kernel was absent).
    pub fn kernel_mean(&self, output: usize) -> Vec<f64> {
        let c = self.outputs;
        (0..self.kernels.len())
            .map(|id| self.kernel_mean[id * c + output])
            .collect()
    }

    /// Posterior mean of the regression function at new points: `inputs` (n* points) for
    /// the kernels, `linear` (n* x m0) the flat-prior columns there. Returns n* x c.
    pub fn mean<F>(
        &self,
        family: &F,
        inputs: &InputPoints,
        linear: &DMatrix<f64>,
    ) -> Result<DMatrix<f64>, RegressError>
    where
        F: BasisFamily<Kernel = K>,
    {
        self.check_points(family, inputs, linear)?;
        let c = self.outputs;
        let m0 = self.linear_dim;
        let mut out = DMatrix::zeros(inputs.len(), c);
        for i in 0..inputs.len() {
            let x = inputs.row(i);
            for o in 0..c {
                out[(i, o)] = (0..m0)
                    .map(|j| linear[(i, j)] * self.linear_mean[o * m0 + j])
                    .sum();
            }
            for (id, kernel) in self.kernels.iter().enumerate() {
                let eta = family.eval(kernel, x);
                for o in 0..c {
                    out[(i, o)] += eta * self.kernel_mean[id * c + o];
                }
            }
        }
        Ok(out)
    }

    /// Posterior standard deviation of the regression function at new points (same
    /// arguments as [`mean`](Self::mean)), from the stored draws: the mean over draws of
    /// `E[sigma^2] phi^T Lambda^{-1} phi` plus the variance over draws of `phi^T mu_c`.
    pub fn std<F>(
        &self,
        family: &F,
        inputs: &InputPoints,
        linear: &DMatrix<f64>,
    ) -> Result<DMatrix<f64>, RegressError>
    where
        F: BasisFamily<Kernel = K>,
    {
        self.check_points(family, inputs, linear)?;
        let c = self.outputs;
        let m0 = self.linear_dim;
        let mut out = DMatrix::zeros(inputs.len(), c);
        let mut eta = vec![0.0; self.kernels.len()];
        let mut phi = Vec::new();
        let mut sum = vec![0.0; c];
        let mut sum_sq = vec![0.0; c];
        let count = self.draws.len().max(1) as f64;
        for i in 0..inputs.len() {
            let x = inputs.row(i);
            for (value, kernel) in eta.iter_mut().zip(&self.kernels) {
                *value = family.eval(kernel, x);
            }
            sum.fill(0.0);
            sum_sq.fill(0.0);
            let mut conditional_var = 0.0;
            for draw in &self.draws {
                phi.clear();
                phi.extend((0..m0).map(|j| linear[(i, j)]));
                phi.extend(draw.kernel_ids.iter().map(|&id| eta[id as usize]));
                let m = phi.len();
                for o in 0..c {
                    let f: f64 = phi
                        .iter()
                        .zip(&draw.mu[o * m..(o + 1) * m])
                        .map(|(a, b)| a * b)
                        .sum();
                    sum[o] += f;
                    sum_sq[o] += f * f;
                }
                solve_packed_lower_in_place(&draw.factor, &mut phi);
                conditional_var += draw.noise_var * phi.iter().map(|v| v * v).sum::<f64>();
            }
            for o in 0..c {
                let mean = sum[o] / count;
                let between = (sum_sq[o] / count - mean * mean).max(0.0);
                out[(i, o)] = (conditional_var / count + between).sqrt();
            }
        }
        Ok(out)
    }

    fn check_points<F: BasisFamily>(
        &self,
        family: &F,
        inputs: &InputPoints,
        linear: &DMatrix<f64>,
    ) -> Result<(), RegressError> {
        if inputs.dim() != family.input_dim()
            || linear.nrows() != inputs.len()
            || linear.ncols() != self.linear_dim
        {
            return Err(RegressError::Shape(format!(
                "prediction at {} points of dimension {} with a {} x {} linear part; \
                 the fit has dimension {} and {} linear columns",
                inputs.len(),
                inputs.dim(),
                linear.nrows(),
                linear.ncols(),
                family.input_dim(),
                self.linear_dim
            )));
        }
        Ok(())
    }
}
