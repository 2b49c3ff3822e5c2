//! A character's phase along its key-motions, forecast by BARMA so it never repeats.
//!
//! A layer's pose is its phase s (0 = pose A, 1 = pose B). The series BARMA learns is s
//! sampled at the frame rate over several cycles of the scene's base timing A -> B -> A,
//! eased (smoothstep of a triangle wave), each cycle's length jittered by a few percent so
//! the model learns natural timing variation and the fit has hundreds of points. Playback
//! forecasts it with innovations by blocks ([`ForecastSource`]), so the motion is natural,
//! never exactly periodic, and frame n is still a function of (settings, seed, n).

use std::sync::Arc;

use rand::{RngExt, SeedableRng, rngs::StdRng};

use crate::motion::MotionSource;

use super::barma::BarmaError;
use super::fit::ArmaOrders;
use super::settle::{SettleSettings, SettledModel, settle_barma};
use super::sources::ForecastSource;

/// How a character's phase moves.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseSettings {
    /// Seconds of one base cycle A -> B -> A.
    pub period_s: f64,
    /// Frame rate.
    pub fps: f64,
    /// Cycles in the training series.
    pub cycles: usize,
    /// Relative jitter of each training cycle's length (uniform in +-jitter).
    pub jitter: f64,
    /// Whether the phase may leave [0, 1] (the renderer extrapolates past the key poses);
    /// otherwise it is clamped to [0, 1].
    pub extrapolate: bool,
    /// Seed of the training jitter, the fit and the playback innovations.
    pub seed: u64,
    /// AR and MA orders.
    pub orders: ArmaOrders,
}

impl Default for PhaseSettings {
    fn default() -> Self {
        PhaseSettings {
            period_s: 2.0,
            fps: 30.0,
            cycles: 12,
            jitter: 0.04,
            extrapolate: false,
            seed: 0,
            orders: ArmaOrders::default(),
        }
    }
}

/// Frames each forecast block is warmed up for before it is shown.
const WARMUP_FRAMES: u64 = 90;

/// The training series: eased A -> B -> A cycles with jittered lengths.
pub fn base_timing_series(settings: &PhaseSettings) -> Vec<f64> {
    let mut rng = StdRng::seed_from_u64(settings.seed ^ 0x0050_4841_5345);
    let mut out = Vec::new();
    for _ in 0..settings.cycles {
        let stretch = 1.0 + settings.jitter * (2.0 * rng.random::<f64>() - 1.0);
        let frames = (settings.period_s * settings.fps * stretch)
            .round()
            .max(4.0) as usize;
        for i in 0..frames {
            let u = i as f64 / frames as f64;
            let triangle = 1.0 - (2.0 * u - 1.0).abs();
            out.push(triangle * triangle * (3.0 - 2.0 * triangle));
        }
    }
    out
}

/// A character's phase source: the settled BARMA model and its block forecaster.
#[derive(Debug)]
pub struct CharacterPhase {
    /// The model played and how it was settled.
    pub settled: SettledModel,
    source: ForecastSource,
}

impl CharacterPhase {
    /// Fits the phase model for these settings and prepares playback.
    pub fn fit(settings: &PhaseSettings) -> Result<CharacterPhase, BarmaError> {
        let series = base_timing_series(settings);
        let mut settle = SettleSettings::default();
        settle.barma.orders = settings.orders;
        settle.barma.sampler.seed = settings.seed;
        let settled = settle_barma(&series, &settle)?;
        let model = Arc::new(settled.model.clone());
        let clamp = (!settings.extrapolate).then_some([0.0, 1.0]);
        let source = ForecastSource::new(
            model.clone(),
            Arc::new(series),
            model.innovation_scale,
            settings.seed,
            WARMUP_FRAMES,
            clamp,
        );
        Ok(CharacterPhase { settled, source })
    }
}

impl MotionSource for CharacterPhase {
    fn sample(&mut self, n: u64) -> f64 {
        self.source.sample(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base_timing_is_eased_and_jittered() {
        let s = PhaseSettings::default();
        let series = base_timing_series(&s);
        let nominal = (s.period_s * s.fps) as usize * s.cycles;
        assert!((series.len() as f64 / nominal as f64 - 1.0).abs() < s.jitter);
        assert!(series.iter().all(|v| (0.0..=1.0).contains(v)));
        assert_eq!(series[0], 0.0);
        // Eased: the first step is much smaller than the mid-stroke step.
        assert!(series[1] < 0.2 * (series[16] - series[15]));
    }

    #[test]
    fn phase_lives_for_a_million_frames_with_the_base_timing() {
        let settings = PhaseSettings {
            extrapolate: true,
            ..PhaseSettings::default()
        };
        let mut phase = CharacterPhase::fit(&settings).unwrap();
        eprintln!("{:#?}", phase.settled.adjustments);
        assert!(phase.settled.stability.is_stable());
        let steps = 1_000_000u64;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut crossings = 0u64;
        let mut last = phase.sample(0);
        for n in 1..steps {
            let v = phase.sample(n);
            lo = lo.min(v);
            hi = hi.max(v);
            if last < 0.5 && v >= 0.5 {
                crossings += 1;
            }
            last = v;
        }
        let period = steps as f64 / crossings as f64;
        let base = settings.period_s * settings.fps;
        eprintln!("range [{lo:.4}, {hi:.4}], mean period {period:.2} frames vs {base}");
        assert!(lo >= -0.1 && hi <= 1.1, "range [{lo}, {hi}]");
        assert!(
            (period / base - 1.0).abs() < 0.05,
            "period {period} vs {base}"
        );
        // Two 10 s windows an hour apart differ.
        let hour = (3600.0 * settings.fps) as u64;
        let a: Vec<f64> = (0..300).map(|n| phase.sample(1000 + n)).collect();
        let b: Vec<f64> = (0..300).map(|n| phase.sample(1000 + hour + n)).collect();
        let diff = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(diff > 0.05, "windows an hour apart differ by only {diff}");
        // Frame 1e8 directly equals stepping there from its block start.
        let n = 100_000_000u64;
        let direct = CharacterPhase::fit(&settings).unwrap().sample(n);
        let start = n - n % super::super::sources::BLOCK_FRAMES - 40;
        let stepped = (start..=n).map(|m| phase.sample(m)).last().unwrap();
        assert_eq!(direct, stepped);
    }
}
