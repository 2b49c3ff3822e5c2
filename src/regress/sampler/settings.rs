//! What the sampler is told: its priors, how long to run, and the data it fits.

use nalgebra::DMatrix;

use crate::regress::basis::InputPoints;
use crate::regress::error::RegressError;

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
    pub(super) fn validate(&self) -> Result<(), RegressError> {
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
    pub(super) inputs: InputPoints,
    pub(super) linear: DMatrix<f64>,
    pub(super) outputs: DMatrix<f64>,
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
