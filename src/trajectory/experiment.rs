//! The pendulum benchmark: fit on one damped release, forecast fresh releases.
//!
//! A linear AR reproduces one swing almost exactly but cannot follow the amplitude-dependent
//! period of a large swing; this is where BARMA's kernels must earn their keep. The
//! benchmark fits both models on the release at one angle, then forecasts releases at other
//! angles from their first p frames with innovation noise 0 and compares with the exact
//! (RK4) angle.

use super::barma::BarmaError;
use super::fit::ArmaOrders;
use super::forecast::Forecaster;
use super::model::ArmaModel;
use super::pendulum::Pendulum;
use super::settle::{SettleSettings, SettledModel, settle_barma, settle_linear};

/// One fitted benchmark: the pendulum, the frame rate and the two models.
#[derive(Debug, Clone)]
pub struct PendulumExperiment {
    /// The pendulum (no wind: free damped releases).
    pub pendulum: Pendulum,
    /// Frames per second of the series.
    pub fps: f64,
    /// The training series (radians).
    pub series: Vec<f64>,
    /// The linear ARMA fitted on the training release.
    pub linear: SettledModel,
    /// The BARMA fitted on the same release (None when only the linear model was fitted).
    pub barma: Option<SettledModel>,
}

/// Exact and forecast angles (degrees) of one fresh release.
#[derive(Debug, Clone, PartialEq)]
pub struct ReleaseForecast {
    /// Exact angle per frame.
    pub exact: Vec<f64>,
    /// BARMA forecast per frame (the first p frames are the given history).
    pub barma: Option<Vec<f64>>,
    /// Linear ARMA forecast per frame.
    pub linear: Vec<f64>,
}

impl ReleaseForecast {
    /// RMS error in degrees of a forecast against the exact angle.
    pub fn rms(&self, forecast: &[f64]) -> f64 {
        let n = self.exact.len().min(forecast.len()).max(1);
        let s: f64 = self
            .exact
            .iter()
            .zip(forecast)
            .map(|(e, f)| (e - f).powi(2))
            .sum();
        (s / n as f64).sqrt()
    }
}

impl PendulumExperiment {
    /// Fits (and settles) the linear ARMA on the release from `fit_theta0_rad` over
    /// `fit_frames` frames.
    pub fn fit_linear(
        pendulum: Pendulum,
        fps: f64,
        fit_theta0_rad: f64,
        fit_frames: usize,
        orders: ArmaOrders,
    ) -> Result<PendulumExperiment, BarmaError> {
        let series = pendulum.simulate(fit_theta0_rad, fps, fit_frames, None);
        let linear = settle_linear(&series, orders, super::stability::CHECK_STEPS)?;
        Ok(PendulumExperiment {
            pendulum,
            fps,
            series,
            linear,
            barma: None,
        })
    }

    /// Fits both models: the linear ARMA with the orders of `settings`, and BARMA.
    pub fn fit(
        pendulum: Pendulum,
        fps: f64,
        fit_theta0_rad: f64,
        fit_frames: usize,
        settings: &SettleSettings,
    ) -> Result<PendulumExperiment, BarmaError> {
        let mut e = Self::fit_linear(
            pendulum,
            fps,
            fit_theta0_rad,
            fit_frames,
            settings.barma.orders,
        )?;
        e.barma = Some(settle_barma(&e.series, settings)?);
        Ok(e)
    }

    /// Forecasts a fresh release from `theta0_rad` for `frames` frames (noise 0), in degrees.
    pub fn forecast(&self, theta0_rad: f64, frames: usize) -> ReleaseForecast {
        let exact = self.pendulum.simulate(theta0_rad, self.fps, frames, None);
        let run = |model: &ArmaModel| {
            let p = model.p().min(frames);
            let mut f = Forecaster::new(model, &exact[..p], 0.0, 0);
            let mut out: Vec<f64> = exact[..p].to_vec();
            out.extend((p..frames).map(|_| f.step()));
            out.into_iter().map(f64::to_degrees).collect::<Vec<_>>()
        };
        ReleaseForecast {
            linear: run(&self.linear.model),
            barma: self.barma.as_ref().map(|b| run(&b.model)),
            exact: exact.into_iter().map(f64::to_degrees).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pendulum() -> Pendulum {
        Pendulum {
            length_m: 1.0,
            damping_per_s: 0.15,
        }
    }

    #[test]
    fn linear_arma_forecasts_a_small_swing_it_was_not_fitted_on() {
        // In the small-angle regime the pendulum is a linear damped oscillator, which an
        // AR model represents exactly: a fit on a 5 degree release must forecast a 3 degree
        // release for 10 s from its first 10 frames.
        let e = PendulumExperiment::fit_linear(
            pendulum(),
            30.0,
            5f64.to_radians(),
            900,
            ArmaOrders::default(),
        )
        .unwrap();
        assert!(e.linear.stability.is_stable(), "{:?}", e.linear.stability);
        let r = e.forecast(3f64.to_radians(), 300);
        let rms = r.rms(&r.linear);
        eprintln!("linear rms on a 3 degree release: {rms:.5} degrees");
        assert!(rms < 0.01, "{rms}");
        assert!(r.barma.is_none());
        assert_eq!(r.exact.len(), 300);
        assert_eq!(r.linear[..10], r.exact[..10]);
    }

    #[test]
    fn linear_arma_cannot_follow_the_amplitude_dependent_period() {
        let e = PendulumExperiment::fit_linear(
            pendulum(),
            30.0,
            85f64.to_radians(),
            900,
            ArmaOrders::default(),
        )
        .unwrap();
        assert!(e.linear.stability.is_stable());
        let r = e.forecast(80f64.to_radians(), 300);
        let rms = r.rms(&r.linear);
        eprintln!("linear rms on an 80 degree release: {rms:.3} degrees");
        assert!(rms > 2.0, "{rms}");
    }

    #[test]
    fn barma_follows_the_amplitude_dependent_period() {
        let e = PendulumExperiment::fit(
            pendulum(),
            30.0,
            85f64.to_radians(),
            900,
            &SettleSettings::default(),
        )
        .unwrap();
        let barma = e.barma.as_ref().unwrap();
        eprintln!("barma: {:#?}", barma.adjustments);
        eprintln!("linear: {:#?}", e.linear.adjustments);
        // Every model fitted here ran a million steps with innovations, guard off.
        assert!(barma.stability.is_stable() && barma.stability.steps == 1_000_000);
        assert!(e.linear.stability.is_stable() && e.linear.stability.steps == 1_000_000);
        for deg in [20.0f64, 40.0, 60.0, 80.0] {
            let r = e.forecast(deg.to_radians(), 300);
            let b = r.rms(r.barma.as_ref().unwrap());
            let l = r.rms(&r.linear);
            eprintln!("{deg}: barma {b:.3} linear {l:.3} ratio {:.1}", l / b);
            assert!(b <= 0.5, "release {deg}: BARMA RMS {b}");
            if deg >= 60.0 {
                assert!(l >= 3.0 * b, "release {deg}: linear {l} vs BARMA {b}");
            }
        }
    }
}
