//! Step-wise forecasting: the small mutable playback state of one (B)ARMA series.
//!
//! A [`Forecaster`] holds the last p values, the last q innovations and its own seeded RNG in
//! fixed arrays; [`Forecaster::step`] reads an immutable [`ArmaModel`] and allocates nothing.
//! A run-time [`Guard`] keeps every value finite and within a margin of the training range,
//! and counts each time it has to act: a kiosk must never show a NaN, and a model that needs
//! the guard is a model to refit.

use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, StandardNormal};

use super::model::{ArmaModel, MAX_ORDER};

/// How far beyond the training range (as a fraction of its span) a value may go before the
/// guard clamps it.
pub const GUARD_MARGIN: f64 = 0.5;

/// The run-time last resort: clamps non-finite or far out-of-range values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guard {
    /// Lowest value let through.
    pub lo: f64,
    /// Highest value let through.
    pub hi: f64,
    /// Whether the guard acts at all (tests switch it off to prove it is never needed).
    pub enabled: bool,
    /// How many times it has acted.
    pub interventions: u64,
}

impl Guard {
    /// A guard around `model`'s training range widened by [`GUARD_MARGIN`] on each side.
    pub fn for_model(model: &ArmaModel) -> Guard {
        let [lo, hi] = model.range;
        let margin = GUARD_MARGIN * (hi - lo);
        Guard {
            lo: lo - margin,
            hi: hi + margin,
            enabled: true,
            interventions: 0,
        }
    }

    /// The value to use for `x`; `fallback` replaces a non-finite value.
    #[inline]
    fn apply(&mut self, x: f64, fallback: f64) -> f64 {
        if !self.enabled {
            return x;
        }
        if !x.is_finite() {
            self.interventions += 1;
            return fallback.clamp(self.lo, self.hi);
        }
        if x < self.lo || x > self.hi {
            self.interventions += 1;
            return x.clamp(self.lo, self.hi);
        }
        x
    }
}

/// The recursive state of one forecast: lags, innovations, RNG and guard.
#[derive(Debug)]
pub struct Forecaster {
    lags: [f64; MAX_ORDER],
    innovations: [f64; MAX_ORDER],
    rng: StdRng,
    noise_scale: f64,
    /// The run-time guard (public so tests can switch it off and read its count).
    pub guard: Guard,
}

impl Forecaster {
    /// A forecaster for `model` started from `history` (oldest first; its last p values become
    /// the lags, missing ones repeat the oldest available), with zero past innovations, new
    /// innovations of standard deviation `noise_scale` (0 = deterministic, up to the fitted
    /// `C`), and an RNG seeded by `seed`.
    pub fn new(model: &ArmaModel, history: &[f64], noise_scale: f64, seed: u64) -> Forecaster {
        let mut lags = [0.0; MAX_ORDER];
        let p = model.p();
        let first = history.first().copied().unwrap_or(model.intercept);
        for (i, lag) in lags.iter_mut().take(p).enumerate() {
            *lag = if i < history.len() {
                history[history.len() - 1 - i]
            } else {
                first
            };
        }
        Forecaster {
            lags,
            innovations: [0.0; MAX_ORDER],
            rng: StdRng::seed_from_u64(seed),
            noise_scale,
            guard: Guard::for_model(model),
        }
    }

    /// The innovation standard deviation in use.
    pub fn noise_scale(&self) -> f64 {
        self.noise_scale
    }

    /// The most recent value (lag 1).
    pub fn last(&self) -> f64 {
        self.lags[0]
    }

    /// Forecasts the next value, draws its innovation and shifts the state.
    #[inline]
    pub fn step(&mut self, model: &ArmaModel) -> f64 {
        let (p, q) = (model.p(), model.q());
        let innovation = if self.noise_scale > 0.0 {
            let v: f64 = StandardNormal.sample(&mut self.rng);
            self.noise_scale * v
        } else {
            0.0
        };
        let raw = model.predict(&self.lags[..p], &self.innovations[..q]) + innovation;
        let value = self.guard.apply(raw, self.lags[0]);
        if p > 0 {
            self.lags.copy_within(0..p - 1, 1);
            self.lags[0] = value;
        }
        if q > 0 {
            self.innovations.copy_within(0..q - 1, 1);
            self.innovations[0] = innovation;
        }
        value
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// AR(1) `d_t = a d_{t-1}` with a training range of [-1, 1].
    fn ar1(a: f64) -> ArmaModel {
        ArmaModel {
            intercept: 0.0,
            phi: vec![a],
            kappa: vec![0.5],
            plane: None,
            kernels: Vec::new(),
            innovation_scale: 0.1,
            range: [-1.0, 1.0],
            amplitude: 1.0,
        }
    }

    #[test]
    fn same_seed_same_values_and_noise_zero_is_exact() {
        let m = ar1(0.9);
        let run = |seed, noise| {
            let mut f = Forecaster::new(&m, &[1.0], noise, seed);
            (0..50).map(|_| f.step(&m)).collect::<Vec<_>>()
        };
        assert_eq!(run(3, 0.1), run(3, 0.1));
        assert_ne!(run(3, 0.1), run(4, 0.1));
        let exact = run(3, 0.0);
        for (i, x) in exact.iter().enumerate() {
            assert!((x - 0.9f64.powi(i as i32 + 1)).abs() < 1e-12);
        }
    }

    #[test]
    fn guard_clamps_a_divergent_model_and_counts_it() {
        let m = ar1(1.5);
        let mut f = Forecaster::new(&m, &[1.0], 0.0, 0);
        let values: Vec<f64> = (0..100).map(|_| f.step(&m)).collect();
        assert!(values.iter().all(|v| (-2.0..=2.0).contains(v)));
        assert!(f.guard.interventions > 90);
        let mut off = Forecaster::new(&m, &[1.0], 0.0, 0);
        off.guard.enabled = false;
        let last = (0..100).map(|_| off.step(&m)).last().unwrap();
        assert!(last > 1e10);
        assert_eq!(off.guard.interventions, 0);
    }
}
