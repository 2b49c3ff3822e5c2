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
//!
//! - `settings`: priors, chain length and the training data.
//! - `posterior`: the fitted posterior and what the chain did.
//! - `marginal`: the log marginal likelihood by a fresh factorisation.
//! - `chain`: the chain state and its O(m^2) moves.

use std::time::Instant;

use super::basis::BasisFamily;
use super::error::RegressError;

mod chain;
mod marginal;
mod posterior;
mod settings;

use chain::Chain;
pub use marginal::log_marginal_likelihood;
pub use posterior::{MoveStats, Posterior, SamplerDiagnostics};
pub use settings::{GammaPrior, Likelihood, RegressionData, SamplerSettings};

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
