//! From a series to a model a kiosk can play for weeks: fit, validate, adjust.
//!
//! One RJMCMC chain can land on a kernel set that fits every training step to 1e-8 yet
//! whose free run escapes the data (the linear part alone is often slightly explosive, and
//! the kernels only hold it near the data). So several chains are fitted and ranked by
//! their free run over the training series (noise 0, from its first p values), and the best
//! is put through the million-step [`check`] with innovations, guard off:
//!
//! - dies out: the innovations are the model's only energy source, so the innovation scale
//!   is raised until the stationary sway keeps at least the alive fraction of the fitted
//!   amplitude (a fit to a noise-free damped release has a `C` near 1e-8);
//! - non-finite or out of range: the next chain; then chains with half the kernels (as
//!   many halvings as [`SettleSettings::halvings`] allows); then the linear ARMA, made
//!   stationary if it is not.
//!
//! Every step taken is written to [`SettledModel::adjustments`].

use nalgebra::DMatrix;

use super::barma::{BarmaError, BarmaFit, BarmaSettings, fit_barma};
use super::fit::{ArmaOrders, fit_linear};
use super::forecast::Forecaster;
use super::model::ArmaModel;
use super::stability::{CHECK_STEPS, StabilityReport, Verdict, check};

/// How hard to try.
#[derive(Debug, Clone, PartialEq)]
pub struct SettleSettings {
    /// The BARMA fit of each chain (its seed is the first chain's).
    pub barma: BarmaSettings,
    /// Chains fitted per kernel budget.
    pub chains: usize,
    /// Steps of the stability check.
    pub check_steps: u64,
    /// How many times the kernel budget is halved after a budget yields no stable chain,
    /// before the linear ARMA (`u32::MAX`: down to no kernels).
    pub halvings: u32,
}

impl Default for SettleSettings {
    fn default() -> Self {
        SettleSettings {
            barma: BarmaSettings::default(),
            chains: 4,
            check_steps: CHECK_STEPS,
            halvings: u32::MAX,
        }
    }
}

/// The model chosen and how it was reached.
#[derive(Debug, Clone)]
pub struct SettledModel {
    /// The model to play.
    pub model: ArmaModel,
    /// The BARMA fit it came from (None when the fit fell back to linear ARMA).
    pub fit: Option<BarmaFit>,
    /// RMS error of its free run over the training series (series units).
    pub free_run_rms: f64,
    /// The innovation scale the regression estimated, before any adjustment.
    pub fitted_innovation_scale: f64,
    /// The stability run that passed.
    pub stability: StabilityReport,
    /// What was done to get here, in order.
    pub adjustments: Vec<String>,
}

/// RMS error of a noise-free free run of `model` over `series` from its first p values.
pub fn free_run_rms(model: &ArmaModel, series: &[f64]) -> f64 {
    let p = model.p().min(series.len());
    let mut f = Forecaster::new(model, &series[..p], 0.0, 0);
    let rest = &series[p..];
    let s: f64 = rest.iter().map(|x| (f.step() - x).powi(2)).sum();
    (s / rest.len().max(1) as f64).sqrt()
}

/// Fits BARMA to `series` and settles on a model that passes the stability check.
pub fn settle_barma(series: &[f64], settings: &SettleSettings) -> Result<SettledModel, BarmaError> {
    let mut adjustments = Vec::new();
    let mut budget = settings.barma.sampler.k_max;
    let mut first_error = None;
    let mut halved = 0u32;
    loop {
        let mut candidates: Vec<(f64, BarmaFit)> = Vec::new();
        for chain in 0..settings.chains.max(1) as u64 {
            let mut s = settings.barma.clone();
            s.sampler.seed = settings.barma.sampler.seed.wrapping_add(chain);
            s.sampler.k_max = budget;
            s.compact_kernels = s.compact_kernels.min(budget.max(1));
            match fit_barma(series, &s) {
                Ok(fit) => {
                    let rms = free_run_rms(&fit.model, series);
                    candidates.push((if rms.is_finite() { rms } else { f64::MAX }, fit));
                }
                Err(e) => {
                    adjustments.push(format!("chain {chain} with k_max {budget} failed: {e}"));
                    first_error.get_or_insert(e);
                }
            }
        }
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (rank, (rms, fit)) in candidates.into_iter().enumerate() {
            let seed = settings.barma.sampler.seed.wrapping_add(rank as u64);
            match make_alive(fit.model.clone(), series, settings.check_steps, seed) {
                Ok((model, stability, mut notes)) => {
                    adjustments.push(format!(
                        "chose the chain with the best free run over the training series \
                         (rank {rank}, RMS {rms:.3e}, k_max {budget})"
                    ));
                    adjustments.append(&mut notes);
                    return Ok(SettledModel {
                        fitted_innovation_scale: fit.model.innovation_scale,
                        model,
                        fit: Some(fit),
                        free_run_rms: rms,
                        stability,
                        adjustments,
                    });
                }
                Err(why) => adjustments.push(format!(
                    "rejected chain ranked {rank} (k_max {budget}): {why}"
                )),
            }
        }
        if budget == 0 || halved >= settings.halvings {
            break;
        }
        budget /= 2;
        halved += 1;
        adjustments.push(format!("retrying with k_max {budget}"));
    }
    let linear = settle_linear(series, settings.barma.orders, settings.check_steps)?;
    let mut settled = linear;
    adjustments.push("fell back to the linear ARMA".into());
    adjustments.append(&mut settled.adjustments);
    settled.adjustments = adjustments;
    Ok(settled)
}

/// Fits a linear ARMA to `series` and settles it (made stationary if it must be).
pub fn settle_linear(
    series: &[f64],
    orders: ArmaOrders,
    check_steps: u64,
) -> Result<SettledModel, BarmaError> {
    let model = fit_linear(series, orders)?;
    let fitted = model.innovation_scale;
    let mut adjustments = Vec::new();
    let candidate = match make_alive(model.clone(), series, check_steps, 1) {
        Ok(found) => Ok(found),
        Err(why) => {
            let radius = spectral_radius(&model.phi);
            adjustments.push(format!(
                "{why}; made the AR part stationary (spectral radius {radius:.5} -> 0.999)"
            ));
            make_alive(make_stationary(&model, 0.999), series, check_steps, 1)
        }
    };
    match candidate {
        Ok((model, stability, mut notes)) => {
            adjustments.append(&mut notes);
            Ok(SettledModel {
                free_run_rms: free_run_rms(&model, series),
                model,
                fit: None,
                fitted_innovation_scale: fitted,
                stability,
                adjustments,
            })
        }
        Err(why) => Err(BarmaError::Unstable(why)),
    }
}

/// Runs the stability check, raising the innovation scale while the model dies out.
fn make_alive(
    mut model: ArmaModel,
    series: &[f64],
    steps: u64,
    seed: u64,
) -> Result<(ArmaModel, StabilityReport, Vec<String>), String> {
    let mut notes = Vec::new();
    let p = model.p().min(series.len());
    let fitted = model.innovation_scale;
    // A scale of at least a billionth of the amplitude, so a perfect fit still has noise.
    let mut scale = fitted.max(1e-9 * model.amplitude);
    for _ in 0..12 {
        let report = check(&model, &series[..p], scale, steps, seed);
        match report.verdict {
            Verdict::Stable => {
                if scale != fitted {
                    notes.push(format!(
                        "raised the innovation scale from {fitted:.3e} to {scale:.3e} so the \
                         motion never dies out (smallest window amplitude {:.2} of the fitted)",
                        report.min_amplitude_fraction
                    ));
                }
                model.innovation_scale = scale;
                return Ok((model, report, notes));
            }
            Verdict::DiedOut { fraction, .. } => {
                scale *= (0.6 / fraction.max(1e-9)).clamp(1.5, 1000.0);
            }
            Verdict::NotFinite { step } => {
                return Err(format!(
                    "non-finite at step {step} with innovation scale {scale:.3e}"
                ));
            }
            Verdict::LeftRange { step, value } => {
                return Err(format!(
                    "left the training range at step {step} (value {value:.4}) with \
                     innovation scale {scale:.3e}"
                ));
            }
        }
    }
    Err(format!("still dying out with innovation scale {scale:.3e}"))
}

/// Largest root modulus of the AR polynomial (companion matrix eigenvalues).
pub fn spectral_radius(phi: &[f64]) -> f64 {
    let p = phi.len();
    if p == 0 {
        return 0.0;
    }
    let mut c = DMatrix::<f64>::zeros(p, p);
    for (i, v) in phi.iter().enumerate() {
        c[(0, i)] = *v;
    }
    for i in 1..p {
        c[(i, i - 1)] = 1.0;
    }
    c.complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

/// Scales every AR root by `target / radius` (phi_i -> phi_i r^i) when the radius is above
/// `target`, keeping the intercept's mean level.
pub fn make_stationary(model: &ArmaModel, target: f64) -> ArmaModel {
    let radius = spectral_radius(&model.phi);
    let mut out = model.clone();
    if radius <= target {
        return out;
    }
    let r = target / radius;
    let old_sum: f64 = model.phi.iter().sum();
    let mean = if (1.0 - old_sum).abs() > 1e-12 {
        model.intercept / (1.0 - old_sum)
    } else {
        0.5 * (model.range[0] + model.range[1])
    };
    for (i, phi) in out.phi.iter_mut().enumerate() {
        *phi *= r.powi(i as i32 + 1);
    }
    out.intercept = mean * (1.0 - out.phi.iter().sum::<f64>());
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stationary_projection_pulls_roots_inside() {
        let w: f64 = 0.3;
        let r: f64 = 1.02;
        let phi = vec![2.0 * r * w.cos(), -r * r];
        assert!((spectral_radius(&phi) - 1.02).abs() < 1e-9);
        let model = ArmaModel {
            intercept: 0.1 * (1.0 - phi.iter().sum::<f64>()),
            phi,
            kappa: vec![],
            plane: None,
            kernels: vec![],
            innovation_scale: 0.01,
            range: [-1.0, 1.0],
            amplitude: 0.5,
        };
        let s = make_stationary(&model, 0.99);
        assert!((spectral_radius(&s.phi) - 0.99).abs() < 1e-9);
        let mean = s.intercept / (1.0 - s.phi.iter().sum::<f64>());
        assert!((mean - 0.1).abs() < 1e-9);
    }
}
