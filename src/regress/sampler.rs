//! Reversible-jump MCMC over the number and shapes of kernels, with the coefficients and
//! the noise variance integrated out (DESIGN 4.2, paper A appendix).
//!
//! Model, for each of `c` output columns `y_c` (n values):
//! `y_c = Phi w_c + e`, `e ~ N(0, sigma^2 I)`, `Phi = [linear columns | k kernel columns]`.
//! The linear coefficients have a flat prior, the kernel coefficients
//! `beta_c | sigma^2 ~ N(0, sigma^2 / p I_k)`, the noise precision
//! `1/sigma^2 ~ Gamma(a0, b0)` (shape, rate) and the coefficient precision
//! `p ~ Gamma(a_p, b_p)`. Integrating out `w_c` and `sigma^2`:
//!
//! ```text
//! Lambda = Phi^T Phi + diag(0.., 0, p, .., p)
//! S      = sum_c (y_c^T y_c - b_c^T Lambda^{-1} b_c),  b_c = Phi^T y_c
//! a_n    = a0 + c (n - m0) / 2,   b_n = b0 + S / 2
//! log p(Y | kernels, p) = (c/2) (k log p - log|Lambda|) - a_n log b_n + const
//! ```
//!
//! (for the 2-D field, `c = 2`: `k log p - log|Lambda|` as in DESIGN 4.2). Births, deaths
//! and moves draw kernels from the prior, so with a uniform prior on `k` in `0..=k_max` the
//! acceptance is `min(1, exp(logML' - logML))`; a birth at `k_max` or a death (or move) at
//! `k = 0` is rejected. Every `gibbs_every` iterations `p` is refreshed by a Gibbs step
//! through `sigma^2` and the coefficients. Prediction is Rao-Blackwellised: the average over
//! post-burn-in iterations of `Phi* mu_c`, which collapses exactly to one coefficient per
//! kernel ever visited.
//!
//! Data in (inputs, flat-prior columns, outputs, settings), a [`Posterior`] out. Seeded:
//! the same seed gives the same posterior, bit for bit.

use std::time::{Duration, Instant};

use nalgebra::DMatrix;
use rand::RngExt;
use rand_distr::{Distribution, Gamma, StandardNormal};

use crate::seeded_rng::{SeededRng, seeded_rng};

use super::basis::{BasisFamily, InputPoints};
use super::cholesky::{GrowingCholesky, solve_packed_lower_in_place};
use super::error::RegressError;

/// A Gamma distribution by shape and rate (mean `shape / rate`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GammaPrior {
    /// Shape `a`.
    pub shape: f64,
    /// Rate `b` (inverse scale).
    pub rate: f64,
}

/// Which likelihood the chain targets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Likelihood {
    /// The marginal likelihood of the data (the real thing).
    Data,
    /// A constant: the chain samples the prior. Used to check the sampler's jump mechanics
    /// (the chain's `k` must then follow the prior on `k`). No Gibbs steps are made.
    Constant,
}

/// How long to run the chain and with which priors.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SamplerSettings {
    /// Iterations discarded before averaging (paper: 5000).
    pub burn_in: usize,
    /// Iterations averaged after burn-in (paper: 10000).
    pub samples: usize,
    /// Upper bound on the number of kernels; the prior on `k` is uniform on `0..=k_max`.
    pub k_max: usize,
    /// Prior on the noise precision `1/sigma^2` (DESIGN: shape = rate = 0.05).
    pub noise_prior: GammaPrior,
    /// Prior on the kernel-coefficient precision `p`.
    pub precision_prior: GammaPrior,
    /// Starting value of `p` (paper: 0.01).
    pub initial_precision: f64,
    /// Iterations between Gibbs updates of `p` (paper: 10).
    pub gibbs_every: usize,
    /// Keep every this many post-burn-in states for the posterior standard deviation.
    pub std_every: usize,
    /// What the chain targets.
    pub likelihood: Likelihood,
    /// Seed of the chain's random numbers.
    pub seed: u64,
}

impl Default for SamplerSettings {
    fn default() -> Self {
        SamplerSettings {
            burn_in: 5000,
            samples: 10000,
            k_max: 30,
            noise_prior: GammaPrior {
                shape: 0.05,
                rate: 0.05,
            },
            precision_prior: GammaPrior {
                shape: 1.0,
                rate: 1.0,
            },
            initial_precision: 0.01,
            gibbs_every: 10,
            std_every: 10,
            likelihood: Likelihood::Data,
            seed: 0,
        }
    }
}

impl SamplerSettings {
    fn validate(&self) -> Result<(), RegressError> {
        let positive = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(RegressError::Setting {
                    name,
                    what: format!("must be a positive number, got {v}"),
                })
            }
        };
        positive("noise_prior.shape", self.noise_prior.shape)?;
        positive("noise_prior.rate", self.noise_prior.rate)?;
        positive("precision_prior.shape", self.precision_prior.shape)?;
        positive("precision_prior.rate", self.precision_prior.rate)?;
        positive("initial_precision", self.initial_precision)?;
        for (name, v) in [
            ("samples", self.samples),
            ("gibbs_every", self.gibbs_every),
            ("std_every", self.std_every),
        ] {
            if v == 0 {
                return Err(RegressError::Setting {
                    name,
                    what: "must be at least 1".into(),
                });
            }
        }
        Ok(())
    }
}

/// Training data: inputs for the kernels, flat-prior columns, and outputs.
#[derive(Debug, Clone)]
pub struct RegressionData {
    inputs: InputPoints,
    linear: DMatrix<f64>,
    outputs: DMatrix<f64>,
}

impl RegressionData {
    /// Checks shapes, finiteness and that the flat-prior columns are independent.
    ///
    /// `inputs` has n points; `linear` is n x m0 (the affine part, or intercept + lags);
    /// `outputs` is n x c. Needs `n > m0` so the noise variance is estimable.
    pub fn new(
        inputs: InputPoints,
        linear: DMatrix<f64>,
        outputs: DMatrix<f64>,
    ) -> Result<Self, RegressError> {
        let n = inputs.len();
        if linear.nrows() != n || outputs.nrows() != n {
            return Err(RegressError::Shape(format!(
                "{n} inputs, {} linear rows, {} output rows",
                linear.nrows(),
                outputs.nrows()
            )));
        }
        if outputs.ncols() == 0 {
            return Err(RegressError::Shape("no output columns".into()));
        }
        let needed = linear.ncols() + 2;
        if n < needed {
            return Err(RegressError::TooFewPoints { found: n, needed });
        }
        for i in 0..n {
            if inputs.row(i).iter().any(|v| !v.is_finite()) {
                return Err(RegressError::NonFinite {
                    what: "input",
                    index: i,
                });
            }
            if linear.row(i).iter().any(|v| !v.is_finite()) {
                return Err(RegressError::NonFinite {
                    what: "linear column row",
                    index: i,
                });
            }
            if outputs.row(i).iter().any(|v| !v.is_finite()) {
                return Err(RegressError::NonFinite {
                    what: "output",
                    index: i,
                });
            }
        }
        if linear.ncols() > 0 {
            let gram = linear.transpose() * &linear;
            let scale = gram.diagonal().max();
            let chol = gram.clone().cholesky();
            let independent = chol.is_some_and(|c| {
                let l = c.l();
                (0..l.nrows()).all(|i| l[(i, i)] * l[(i, i)] > 1e-12 * scale)
            });
            if !independent {
                return Err(RegressError::DependentLinearColumns);
            }
        }
        Ok(RegressionData {
            inputs,
            linear,
            outputs,
        })
    }

    /// The kernels' inputs.
    pub fn inputs(&self) -> &InputPoints {
        &self.inputs
    }

    /// The flat-prior columns (n x m0).
    pub fn linear(&self) -> &DMatrix<f64> {
        &self.linear
    }

    /// The outputs (n x c).
    pub fn outputs(&self) -> &DMatrix<f64> {
        &self.outputs
    }
}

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
struct StoredDraw {
    /// Pool index of each kernel column, in column order.
    kernel_ids: Vec<u32>,
    /// Posterior mean coefficients, output-major: `mu[c * m + j]`.
    mu: Vec<f64>,
    /// Packed lower Cholesky factor of `Lambda`.
    factor: Vec<f64>,
    /// `E[sigma^2 | state] = b_n / (a_n - 1)`.
    noise_var: f64,
}

/// The fitted regression: Rao-Blackwellised posterior mean and standard deviation.
#[derive(Debug, Clone)]
pub struct Posterior<K> {
    linear_dim: usize,
    outputs: usize,
    /// Averaged linear coefficients, output-major `[c * m0 + i]`.
    linear_mean: Vec<f64>,
    /// Every kernel present after burn-in.
    kernels: Vec<K>,
    /// Each kernel's averaged coefficient (zero while absent), `[id * c + c']`.
    kernel_mean: Vec<f64>,
    draws: Vec<StoredDraw>,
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

/// The closed-form log marginal likelihood `log p(Y | kernels, p)` of DESIGN 4.2,
/// including its constant, computed by a fresh factorisation (for tests and reports; the
/// sampler uses incremental updates of the same quantity).
pub fn log_marginal_likelihood<F: BasisFamily>(
    family: &F,
    data: &RegressionData,
    kernels: &[F::Kernel],
    precision: f64,
    noise_prior: GammaPrior,
) -> Result<f64, RegressError> {
    let n = data.inputs.len();
    let m0 = data.linear.ncols();
    let c = data.outputs.ncols();
    let m = m0 + kernels.len();
    let mut phi = DMatrix::zeros(n, m);
    phi.columns_mut(0, m0).copy_from(&data.linear);
    let mut column = vec![0.0; n];
    for (j, kernel) in kernels.iter().enumerate() {
        family.eval_column(kernel, &data.inputs, &mut column);
        phi.column_mut(m0 + j).copy_from_slice(&column);
    }
    let mut lambda = phi.transpose() * &phi;
    for j in m0..m {
        lambda[(j, j)] += precision;
    }
    let chol = lambda
        .cholesky()
        .ok_or_else(|| RegressError::Shape("kernel columns are linearly dependent".into()))?;
    let b = phi.transpose() * &data.outputs;
    let mu = chol.solve(&b);
    let s: f64 = (0..c)
        .map(|o| data.outputs.column(o).norm_squared() - b.column(o).dot(&mu.column(o)))
        .sum();
    let log_det = 2.0 * chol.l().diagonal().iter().map(|v| v.ln()).sum::<f64>();
    let a_n = noise_prior.shape + (c * (n - m0)) as f64 / 2.0;
    let b_n = noise_prior.rate + s.max(0.0) / 2.0;
    let cf = c as f64;
    let relative = 0.5 * cf * (kernels.len() as f64 * precision.ln() - log_det) - a_n * b_n.ln();
    let constant = -0.5 * (c * (n - m0)) as f64 * (2.0 * std::f64::consts::PI).ln()
        + noise_prior.shape * noise_prior.rate.ln()
        - ln_gamma(noise_prior.shape)
        + ln_gamma(a_n);
    Ok(relative + constant)
}

/// `ln Gamma(x)` for `x > 0` (Lanczos, g = 7, 9 terms: about 1e-15 relative).
fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const COEFFS: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Gamma(x) Gamma(1 - x) = pi / sin(pi x).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut sum = COEFFS[0];
    for (i, &coeff) in COEFFS.iter().enumerate().skip(1) {
        sum += coeff / (x + i as f64);
    }
    let t = x + G + 0.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

/// Run the chain and average the posterior.
///
/// `initial` kernels start the chain (at most `k_max` are used; any whose column is
/// numerically dependent on the others is skipped). Errors only on bad settings.
pub fn sample<F: BasisFamily>(
    family: &F,
    data: &RegressionData,
    initial: &[F::Kernel],
    settings: &SamplerSettings,
) -> Result<Posterior<F::Kernel>, RegressError> {
    settings.validate()?;
    if data.inputs.dim() != family.input_dim() {
        return Err(RegressError::Shape(format!(
            "inputs of dimension {} for kernels of dimension {}",
            data.inputs.dim(),
            family.input_dim()
        )));
    }
    let started = Instant::now();
    let mut chain = Chain::new(family, data, settings)?;
    for kernel in initial.iter().take(settings.k_max) {
        family.eval_column(kernel, &data.inputs, &mut chain.scratch_column);
        chain.append_scratch(kernel.clone());
    }
    chain.refresh();
    let total = settings.burn_in + settings.samples;
    for t in 0..total {
        chain.step();
        if settings.likelihood == Likelihood::Data && (t + 1).is_multiple_of(settings.gibbs_every) {
            chain.gibbs_precision();
        }
        if t >= settings.burn_in {
            chain.accumulate((t - settings.burn_in).is_multiple_of(settings.std_every));
        }
    }
    Ok(chain.finish(started.elapsed()))
}

/// Sentinel for "this kernel has no pool index yet".
const NO_ID: u32 = u32::MAX;

/// The chain's state and its incrementally maintained linear algebra.
struct Chain<'a, F: BasisFamily> {
    family: &'a F,
    data: &'a RegressionData,
    settings: &'a SamplerSettings,
    rng: SeededRng,
    n: usize,
    m0: usize,
    c: usize,
    cap: usize,
    /// Output columns, output-major `[o * n + i]`.
    y: Vec<f64>,
    /// `sum_c y_c^T y_c`.
    yty: f64,
    /// Design columns, column-major `[j * n + i]`; linear columns first.
    phi: Vec<f64>,
    /// `Phi^T Phi`, row-major `cap x cap`.
    gram: Vec<f64>,
    /// `Phi^T y_c`, output-major `[o * cap + j]`.
    phity: Vec<f64>,
    kernels: Vec<F::Kernel>,
    kernel_ids: Vec<u32>,
    precision: f64,
    factor: GrowingCholesky,
    spare_factor: GrowingCholesky,
    log_ml: f64,
    /// `b_n` of the current state.
    b_n: f64,
    a_n: f64,
    // Scratch for proposals.
    scratch_column: Vec<f64>,
    scratch_gram: Vec<f64>,
    scratch_row: Vec<f64>,
    scratch_b: Vec<f64>,
    scratch_z: Vec<f64>,
    // Posterior accumulators.
    mu: Vec<f64>,
    mu_stale: bool,
    pool: Vec<F::Kernel>,
    pool_sum: Vec<f64>,
    linear_sum: Vec<f64>,
    noise_var_sum: f64,
    precision_sum: f64,
    k_trace: Vec<u32>,
    draws: Vec<StoredDraw>,
    birth: MoveStats,
    death: MoveStats,
    movement: MoveStats,
}

impl<'a, F: BasisFamily> Chain<'a, F> {
    fn new(
        family: &'a F,
        data: &'a RegressionData,
        settings: &'a SamplerSettings,
    ) -> Result<Self, RegressError> {
        let n = data.inputs.len();
        let m0 = data.linear.ncols();
        let c = data.outputs.ncols();
        let cap = m0 + settings.k_max + 1;
        let y: Vec<f64> = (0..c)
            .flat_map(|o| data.outputs.column(o).iter().copied().collect::<Vec<_>>())
            .collect();
        let yty = y.iter().map(|v| v * v).sum();
        let mut chain = Chain {
            family,
            data,
            settings,
            rng: seeded_rng(settings.seed),
            n,
            m0,
            c,
            cap,
            y,
            yty,
            phi: vec![0.0; n * cap],
            gram: vec![0.0; cap * cap],
            phity: vec![0.0; c * cap],
            kernels: Vec::with_capacity(settings.k_max),
            kernel_ids: Vec::with_capacity(settings.k_max),
            precision: settings.initial_precision,
            factor: GrowingCholesky::new(cap, c),
            spare_factor: GrowingCholesky::new(cap, c),
            log_ml: 0.0,
            b_n: 0.0,
            a_n: settings.noise_prior.shape + (c * (n - m0)) as f64 / 2.0,
            scratch_column: vec![0.0; n],
            scratch_gram: vec![0.0; cap + 1],
            scratch_row: vec![0.0; cap],
            scratch_b: vec![0.0; c],
            scratch_z: vec![0.0; c],
            mu: vec![0.0; c * cap],
            mu_stale: true,
            pool: Vec::new(),
            pool_sum: Vec::new(),
            linear_sum: vec![0.0; c * m0],
            noise_var_sum: 0.0,
            precision_sum: 0.0,
            k_trace: Vec::with_capacity(settings.samples),
            draws: Vec::new(),
            birth: MoveStats::default(),
            death: MoveStats::default(),
            movement: MoveStats::default(),
        };
        for j in 0..m0 {
            chain
                .scratch_column
                .copy_from_slice(data.linear.column(j).as_slice());
            chain.append_linear_scratch()?;
        }
        Ok(chain)
    }

    fn m(&self) -> usize {
        self.m0 + self.kernels.len()
    }

    /// Inner products of the scratch column with every factored column and itself, into
    /// `scratch_gram[..=m]`, and with each output into `scratch_b`.
    fn scratch_products(&mut self) {
        let m = self.factor.size();
        let n = self.n;
        for j in 0..m {
            self.scratch_gram[j] = dot(&self.phi[j * n..(j + 1) * n], &self.scratch_column);
        }
        self.scratch_gram[m] = dot(&self.scratch_column, &self.scratch_column);
        for o in 0..self.c {
            self.scratch_b[o] = dot(&self.y[o * n..(o + 1) * n], &self.scratch_column);
        }
    }

    /// Append the scratch column as a flat-prior column (no ridge on its diagonal).
    fn append_linear_scratch(&mut self) -> Result<(), RegressError> {
        self.scratch_products();
        let m = self.factor.size();
        let d = self
            .factor
            .border(&self.scratch_gram[..=m], 0.0, &mut self.scratch_row[..m])
            .map_err(|_| RegressError::DependentLinearColumns)?;
        self.push_scratch(d);
        Ok(())
    }

    /// Append the scratch column as a kernel column if it keeps `Lambda` positive definite.
    fn append_scratch(&mut self, kernel: F::Kernel) {
        self.scratch_products();
        let m = self.m();
        if let Ok(d) = self.factor.border(
            &self.scratch_gram[..=m],
            self.precision,
            &mut self.scratch_row[..m],
        ) {
            self.push_scratch(d);
            self.kernels.push(kernel);
            self.kernel_ids.push(NO_ID);
        }
    }

    /// Push the bordered row for the scratch column into `factor` and store the column,
    /// its Gram row and `Phi^T y` entries.
    fn push_scratch(&mut self, d: f64) {
        let m = self.factor.size();
        for o in 0..self.c {
            self.scratch_z[o] =
                self.factor
                    .border_z(o, &self.scratch_row[..m], d, self.scratch_b[o]);
        }
        self.factor.push(&self.scratch_row[..m], d, &self.scratch_z);
        self.store_scratch_column(m);
    }

    /// Store the scratch column as column `m` (the new last one) of `phi`, `gram`, `phity`.
    fn store_scratch_column(&mut self, m: usize) {
        let n = self.n;
        let cap = self.cap;
        self.phi[m * n..(m + 1) * n].copy_from_slice(&self.scratch_column);
        for j in 0..=m {
            self.gram[m * cap + j] = self.scratch_gram[j];
            self.gram[j * cap + m] = self.scratch_gram[j];
        }
        for o in 0..self.c {
            self.phity[o * cap + m] = self.scratch_b[o];
        }
    }

    /// Drop kernel `j` from the stored columns (the factor is updated separately).
    fn drop_kernel_column(&mut self, j: usize) {
        let col = self.m0 + j;
        let m = self.m();
        let n = self.n;
        let cap = self.cap;
        self.phi.copy_within((col + 1) * n..m * n, col * n);
        for r in 0..m {
            self.gram
                .copy_within(r * cap + col + 1..r * cap + m, r * cap + col);
        }
        for r in col..m - 1 {
            self.gram
                .copy_within((r + 1) * cap..(r + 1) * cap + m - 1, r * cap);
        }
        for o in 0..self.c {
            self.phity
                .copy_within(o * cap + col + 1..o * cap + m, o * cap + col);
        }
        self.kernels.remove(j);
        self.kernel_ids.remove(j);
    }

    fn log_ml_of(&self, k: usize, log_det: f64, explained: f64) -> (f64, f64) {
        let s = (self.yty - explained).max(0.0);
        let b_n = self.settings.noise_prior.rate + 0.5 * s;
        let value = match self.settings.likelihood {
            Likelihood::Data => {
                0.5 * self.c as f64 * (k as f64 * self.precision.ln() - log_det)
                    - self.a_n * b_n.ln()
            }
            Likelihood::Constant => 0.0,
        };
        (value, b_n)
    }

    /// Recompute the cached marginal likelihood from the factor.
    fn refresh(&mut self) {
        let (log_ml, b_n) = self.log_ml_of(
            self.kernels.len(),
            self.factor.log_det(),
            self.factor.explained(),
        );
        self.log_ml = log_ml;
        self.b_n = b_n;
        self.mu_stale = true;
    }

    fn accept(&mut self, proposed_log_ml: f64) -> bool {
        let u: f64 = self.rng.random();
        let delta = proposed_log_ml - self.log_ml;
        delta >= 0.0 || u.ln() < delta
    }

    /// One RJMCMC iteration: birth, death or move with probabilities 0.33, 0.33, 0.34.
    fn step(&mut self) {
        let u: f64 = self.rng.random();
        if u < 0.33 {
            self.birth.proposed += 1;
            if self.try_birth() {
                self.birth.accepted += 1;
            }
        } else if u < 0.66 {
            self.death.proposed += 1;
            if self.try_death() {
                self.death.accepted += 1;
            }
        } else {
            self.movement.proposed += 1;
            if self.try_move() {
                self.movement.accepted += 1;
            }
        }
    }

    /// Draw a kernel from the prior around a uniformly chosen data point and evaluate its
    /// column into `scratch_column`.
    fn draw_into_scratch(&mut self) -> F::Kernel {
        let anchor = self.rng.random_range(0..self.n);
        let kernel = self
            .family
            .draw(anchor, self.data.inputs.row(anchor), &mut self.rng);
        self.family
            .eval_column(&kernel, &self.data.inputs, &mut self.scratch_column);
        kernel
    }

    fn try_birth(&mut self) -> bool {
        let k = self.kernels.len();
        if k >= self.settings.k_max {
            return false;
        }
        let kernel = self.draw_into_scratch();
        self.scratch_products();
        let m = self.m();
        let Ok(d) = self.factor.border(
            &self.scratch_gram[..=m],
            self.precision,
            &mut self.scratch_row[..m],
        ) else {
            return false;
        };
        let mut explained = self.factor.explained();
        for o in 0..self.c {
            let z = self
                .factor
                .border_z(o, &self.scratch_row[..m], d, self.scratch_b[o]);
            self.scratch_z[o] = z;
            explained += z * z;
        }
        let (proposed, _) = self.log_ml_of(k + 1, self.factor.log_det() + 2.0 * d.ln(), explained);
        if !self.accept(proposed) {
            return false;
        }
        self.factor.push(&self.scratch_row[..m], d, &self.scratch_z);
        self.store_scratch_column(m);
        self.kernels.push(kernel);
        self.kernel_ids.push(NO_ID);
        self.refresh();
        true
    }

    fn try_death(&mut self) -> bool {
        let k = self.kernels.len();
        if k == 0 {
            return false;
        }
        let j = self.rng.random_range(0..k);
        self.spare_factor.copy_from(&self.factor);
        self.spare_factor.remove(self.m0 + j);
        let (proposed, _) = self.log_ml_of(
            k - 1,
            self.spare_factor.log_det(),
            self.spare_factor.explained(),
        );
        if !self.accept(proposed) {
            return false;
        }
        std::mem::swap(&mut self.factor, &mut self.spare_factor);
        self.drop_kernel_column(j);
        self.refresh();
        true
    }

    fn try_move(&mut self) -> bool {
        let k = self.kernels.len();
        if k == 0 {
            return false;
        }
        let j = self.rng.random_range(0..k);
        let kernel = self.draw_into_scratch();
        self.scratch_products();
        let m = self.m();
        // Products with the surviving columns: drop entry m0 + j (the self product moves
        // down to index m - 1).
        let col = self.m0 + j;
        self.scratch_gram.copy_within(col + 1..=m, col);
        self.spare_factor.copy_from(&self.factor);
        self.spare_factor.remove(col);
        let Ok(d) = self.spare_factor.border(
            &self.scratch_gram[..m],
            self.precision,
            &mut self.scratch_row[..m - 1],
        ) else {
            return false;
        };
        let mut explained = self.spare_factor.explained();
        for o in 0..self.c {
            let z = self
                .spare_factor
                .border_z(o, &self.scratch_row[..m - 1], d, self.scratch_b[o]);
            self.scratch_z[o] = z;
            explained += z * z;
        }
        let (proposed, _) =
            self.log_ml_of(k, self.spare_factor.log_det() + 2.0 * d.ln(), explained);
        if !self.accept(proposed) {
            return false;
        }
        self.spare_factor
            .push(&self.scratch_row[..m - 1], d, &self.scratch_z);
        std::mem::swap(&mut self.factor, &mut self.spare_factor);
        self.drop_kernel_column(j);
        self.store_scratch_column(m - 1);
        self.kernels.push(kernel);
        self.kernel_ids.push(NO_ID);
        self.refresh();
        true
    }

    /// Gibbs update of `p` through `sigma^2` and the coefficients, then refactor `Lambda`.
    fn gibbs_precision(&mut self) {
        let k = self.kernels.len();
        let m = self.m();
        let noise_precision = Gamma::new(self.a_n, 1.0 / self.b_n)
            .map(|g| g.sample(&mut self.rng))
            .unwrap_or(self.a_n / self.b_n);
        let sigma = noise_precision.max(f64::MIN_POSITIVE).sqrt().recip();
        let mut sum_sq = 0.0;
        let mut beta = std::mem::take(&mut self.scratch_row);
        for o in 0..self.c {
            for (b, &z) in beta[..m].iter_mut().zip(self.factor.z(o)) {
                let e: f64 = StandardNormal.sample(&mut self.rng);
                *b = z + sigma * e;
            }
            self.factor.solve_upper_in_place(&mut beta[..m]);
            sum_sq += beta[self.m0..m].iter().map(|v| v * v).sum::<f64>();
        }
        self.scratch_row = beta;
        let prior = self.settings.precision_prior;
        let shape = prior.shape + 0.5 * (self.c * k) as f64;
        let rate = prior.rate + 0.5 * sum_sq * noise_precision;
        if let Ok(g) = Gamma::new(shape, 1.0 / rate) {
            let p: f64 = g.sample(&mut self.rng);
            if p.is_finite() && p > 0.0 {
                self.set_precision(p);
            }
        }
    }

    /// Refactor `Lambda` with a new `p`; keeps the old `p` if the new one breaks it.
    fn set_precision(&mut self, p: f64) {
        let m = self.m();
        let ridge: Vec<f64> = (0..m).map(|j| if j < self.m0 { 0.0 } else { p }).collect();
        let phity = &self.phity;
        let refactored = self
            .spare_factor
            .factor(&self.gram, self.cap, &ridge, phity)
            .is_ok();
        if refactored {
            std::mem::swap(&mut self.factor, &mut self.spare_factor);
            self.precision = p;
            self.refresh();
        }
    }

    /// Add the current state to the posterior averages.
    fn accumulate(&mut self, keep_draw: bool) {
        let m = self.m();
        let c = self.c;
        let m0 = self.m0;
        if self.mu_stale {
            for o in 0..c {
                let slot = &mut self.mu[o * m..(o + 1) * m];
                slot.copy_from_slice(self.factor.z(o));
                self.factor.solve_upper_in_place(slot);
            }
            self.mu_stale = false;
        }
        for o in 0..c {
            for j in 0..m0 {
                self.linear_sum[o * m0 + j] += self.mu[o * m + j];
            }
        }
        for j in 0..self.kernels.len() {
            if self.kernel_ids[j] == NO_ID {
                self.kernel_ids[j] = self.pool.len() as u32;
                self.pool.push(self.kernels[j].clone());
                self.pool_sum.extend(std::iter::repeat_n(0.0, c));
            }
            let id = self.kernel_ids[j] as usize;
            for o in 0..c {
                self.pool_sum[id * c + o] += self.mu[o * m + m0 + j];
            }
        }
        let noise_var = self.b_n / (self.a_n - 1.0);
        self.noise_var_sum += noise_var;
        self.precision_sum += self.precision;
        self.k_trace.push(self.kernels.len() as u32);
        if keep_draw {
            self.draws.push(StoredDraw {
                kernel_ids: self.kernel_ids.clone(),
                mu: self.mu[..c * m].to_vec(),
                factor: self.factor.packed(),
                noise_var,
            });
        }
    }

    fn finish(self, elapsed: Duration) -> Posterior<F::Kernel> {
        let count = self.settings.samples as f64;
        let scale = |v: Vec<f64>| v.into_iter().map(|x| x / count).collect::<Vec<_>>();
        let mean_k = self.k_trace.iter().map(|&k| k as f64).sum::<f64>() / count;
        Posterior {
            linear_dim: self.m0,
            outputs: self.c,
            linear_mean: scale(self.linear_sum),
            kernels: self.pool,
            kernel_mean: scale(self.pool_sum),
            draws: self.draws,
            diagnostics: SamplerDiagnostics {
                mean_k,
                k_trace: self.k_trace,
                birth: self.birth,
                death: self.death,
                movement: self.movement,
                noise_sigma: (self.noise_var_sum / count).sqrt(),
                mean_precision: self.precision_sum / count,
                elapsed,
            },
        }
    }
}

/// Inner product with eight independent partial sums, so the compiler can keep them in
/// vector registers (a single running sum serialises on the add latency). The summation
/// order is fixed, so results stay reproducible.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let len = a.len().min(b.len());
    let (chunks_a, tail_a) = a[..len].as_chunks::<8>();
    let (chunks_b, tail_b) = b[..len].as_chunks::<8>();
    let mut acc = [0.0f64; 8];
    for (x, y) in chunks_a.iter().zip(chunks_b) {
        for i in 0..8 {
            acc[i] += x[i] * y[i];
        }
    }
    let tail: f64 = tail_a.iter().zip(tail_b).map(|(x, y)| x * y).sum();
    (acc[0] + acc[4]) + (acc[1] + acc[5]) + (acc[2] + acc[6]) + (acc[3] + acc[7]) + tail
}
