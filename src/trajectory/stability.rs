//! Fit-time stability: a kiosk runs for weeks, so a fitted model is simulated for a million
//! steps with its innovations before anyone plays it.
//!
//! A run fails when it produces a non-finite value, leaves the training range by more than
//! [`RANGE_MARGIN`] of its span, or dies out (some window's amplitude falls below
//! [`ALIVE_FRACTION`] of the fitted amplitude). The run-time guard is off during the check:
//! a model that passes never needs it.

use super::forecast::Forecaster;
use super::model::{ArmaModel, series_amplitude};

/// Steps simulated by the fit-time check.
pub const CHECK_STEPS: u64 = 1_000_000;

/// How far outside the training range (fraction of its span) a checked run may go.
pub const RANGE_MARGIN: f64 = 0.25;

/// The fraction of the fitted amplitude below which a sway counts as dead.
pub const ALIVE_FRACTION: f64 = 0.2;

/// Length of the windows whose amplitude is checked (frames).
pub const ALIVE_WINDOW: usize = 3000;

/// What a stability run found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// Finite, bounded and alive for every step.
    Stable,
    /// A non-finite value at `step`.
    NotFinite {
        /// The first bad step.
        step: u64,
    },
    /// Left the training range by more than the margin at `step`.
    LeftRange {
        /// The first step outside.
        step: u64,
        /// The value there.
        value: f64,
    },
    /// The amplitude of the window ending at `step` fell below the alive fraction.
    DiedOut {
        /// The last step of the dead window.
        step: u64,
        /// That window's amplitude as a fraction of the fitted amplitude.
        fraction: f64,
    },
}

/// The result of one stability run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StabilityReport {
    /// Steps simulated before the verdict.
    pub steps: u64,
    /// The verdict.
    pub verdict: Verdict,
    /// Smallest window amplitude as a fraction of the fitted amplitude.
    pub min_amplitude_fraction: f64,
    /// Largest excursion beyond the training range, as a fraction of its span (0 inside).
    pub max_excursion: f64,
}

impl StabilityReport {
    /// Whether the run passed.
    pub fn is_stable(&self) -> bool {
        self.verdict == Verdict::Stable
    }
}

/// Simulates `model` for `steps` steps from `history` with innovations of scale
/// `noise_scale`, guard off, and judges the run. The first window (the model settling from
/// its start) is not judged for amplitude.
pub fn check(
    model: &ArmaModel,
    history: &[f64],
    noise_scale: f64,
    steps: u64,
    seed: u64,
) -> StabilityReport {
    let mut f = Forecaster::new(model, history, noise_scale, seed);
    f.guard.enabled = false;
    let [lo, hi] = model.range;
    let span = hi - lo;
    let mut window = Vec::with_capacity(ALIVE_WINDOW);
    let mut min_fraction = f64::INFINITY;
    let mut max_excursion: f64 = 0.0;
    let mut windows_seen = 0u64;
    let done = |step, verdict, min_fraction: f64, max_excursion| StabilityReport {
        steps: step,
        verdict,
        min_amplitude_fraction: if min_fraction.is_finite() {
            min_fraction
        } else {
            1.0
        },
        max_excursion,
    };
    for step in 0..steps {
        let x = f.step();
        if !x.is_finite() {
            return done(
                step,
                Verdict::NotFinite { step },
                min_fraction,
                max_excursion,
            );
        }
        let excursion = ((lo - x).max(x - hi)).max(0.0) / span;
        max_excursion = max_excursion.max(excursion);
        if excursion > RANGE_MARGIN {
            let verdict = Verdict::LeftRange { step, value: x };
            return done(step, verdict, min_fraction, max_excursion);
        }
        window.push(x);
        if window.len() == ALIVE_WINDOW {
            windows_seen += 1;
            if windows_seen > 1 {
                let fraction = series_amplitude(&window) / model.amplitude;
                min_fraction = min_fraction.min(fraction);
                if fraction < ALIVE_FRACTION {
                    let verdict = Verdict::DiedOut { step, fraction };
                    return done(step, verdict, min_fraction, max_excursion);
                }
            }
            window.clear();
        }
    }
    done(steps, Verdict::Stable, min_fraction, max_excursion)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ar2(radius: f64, noise: f64) -> ArmaModel {
        // Poles at radius * exp(+-i w): an oscillator that decays (radius < 1) or grows.
        let w: f64 = 0.2;
        ArmaModel {
            intercept: 0.0,
            phi: vec![2.0 * radius * w.cos(), -radius * radius],
            kappa: vec![],
            plane: None,
            kernels: Vec::new(),
            innovation_scale: noise,
            range: [-1.0, 1.0],
            amplitude: 0.5,
        }
    }

    #[test]
    fn verdicts_name_what_went_wrong() {
        let grows = ar2(1.01, 0.0);
        let r = check(&grows, &[0.5, 0.5], 0.0, 100_000, 1);
        assert!(matches!(r.verdict, Verdict::LeftRange { .. }), "{r:?}");
        let decays = ar2(0.99, 0.0);
        let r = check(&decays, &[0.5, 0.5], 0.0, 100_000, 1);
        assert!(matches!(r.verdict, Verdict::DiedOut { .. }), "{r:?}");
        // Noise keeps a lightly damped oscillator at a steady amplitude: stationary variance
        // of this AR(2) is about noise^2 / ((1 - r^2) sin^2 w) -> amplitude near 0.3.
        let driven = ar2(0.999, 0.0027);
        let r = check(&driven, &[0.5, 0.5], 0.0027, 200_000, 1);
        assert!(r.is_stable(), "{r:?}");
    }
}
