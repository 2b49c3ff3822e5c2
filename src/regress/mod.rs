//! Stage `regress`: Bayesian kernel regression by reversible-jump MCMC (paper A, 4.2 and
//! appendix; DESIGN 4.1-4.2).
//!
//! In: data points (anchor positions, or BARMA lag vectors), flat-prior linear columns and
//! outputs. Out: a posterior whose Rao-Blackwellised mean and standard deviation can be
//! evaluated anywhere, plus the chain's diagnostics. Pure computation: no files, no threads.
//!
//! - [`basis`]: the [`BasisFamily`] trait, what the sampler needs from a kernel family.
//! - [`erbf`]: elliptic Gaussians over 2-D positions, their prior, k-means start.
//! - [`sampler`]: the generic RJMCMC with coefficients and noise integrated out.
//! - [`field`]: the 2-D displacement field between two poses, built on the above.
//! - [`cholesky`]: the bordered / Givens-downdated factor that makes each move O(m^2).

pub mod basis;
pub mod cholesky;
pub mod erbf;
mod error;
pub mod field;
pub mod sampler;

pub use basis::{BasisFamily, InputPoints};
pub use erbf::{AxisPrior, Erbf, ErbfFamily, kmeans_kernels};
pub use error::RegressError;
pub use field::{DisplacementField, FieldDiagnostics, FieldSettings, fit_displacement_field};
pub use sampler::{
    GammaPrior, Likelihood, MoveStats, Posterior, RegressionData, SamplerDiagnostics,
    SamplerSettings, log_marginal_likelihood, sample,
};
