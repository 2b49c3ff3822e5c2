//! A character layer's phase along its key-motions, forecast by BARMA so it never repeats.
//!
//! A layer's pose is its phase s (0 = pose A, 1 = pose B). The series BARMA learns is s
//! sampled at the scene's frame rate over several cycles of the scene's base timing
//! A -> B -> A, eased (smoothstep of a triangle wave), each cycle's length jittered by a few
//! percent so the model learns natural timing variation and the fit has hundreds of points.
//! [`fit_phase`] fits it offline (`inbetween fit`), and the result is stored in the scene's
//! model file under [`PhaseSettings::key`], a hash of everything the fit read.
//!
//! Playback ([`LayerPhase`]) steps the model with its fitted innovations, by blocks as the
//! sway is, so frame n is a function of (model, seed, n). `variation` says how far each step
//! may leave the base timing: the step is `b + v (forecast - b)`, with `b` the base cycle's
//! value at that frame, so 0 is the exact cycle, 1 the free forecast, and anything between a
//! forecast held near the cycle. Every block starts from the base cycle, so the forecast's
//! timing cannot drift from the scene's period for longer than a block. The phase is
//! clamped to `[-overshoot, 1 + overshoot]`: the renderer extrapolates the key-motions past
//! pose A and pose B by at most that much.

use std::sync::Arc;

use rand::{RngExt, SeedableRng, rngs::StdRng};

use crate::keymotion::file::InputHasher;
use crate::motion::{MotionSource, PingPong};

use super::barma::BarmaError;
use super::blocks::{BlockGenerator, Blocked};
use super::fit::ArmaOrders;
use super::forecast::Forecaster;
use super::model::{ArmaModel, MAX_ORDER};
use super::settle::{SettleSettings, settle_barma};
use super::sources::block_seed;
use super::stored::StoredSeries;

/// What a layer's phase model is fitted from.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseSettings {
    /// Seconds of one base cycle A -> B -> A.
    pub period_s: f64,
    /// Frame rate of the series (the scene's fps).
    pub fps: u32,
    /// Cycles in the training series.
    pub cycles: usize,
    /// Relative jitter of each training cycle's length (uniform in +-jitter).
    pub jitter: f64,
    /// Seed of the training jitter and of the fit's chains.
    pub seed: u64,
    /// AR and MA orders.
    pub orders: ArmaOrders,
}

impl Default for PhaseSettings {
    fn default() -> Self {
        PhaseSettings {
            period_s: 2.0,
            fps: 30,
            cycles: 12,
            jitter: 0.04,
            seed: 0,
            orders: ArmaOrders::default(),
        }
    }
}

impl PhaseSettings {
    /// The name the fitted model is stored under in the scene's model file: `phase:` and a
    /// hash of every setting and the program version, so a changed period, rate or program
    /// looks for (and fits) another model.
    pub fn key(&self) -> String {
        let mut h = InputHasher::default();
        h.add("program", env!("CARGO_PKG_VERSION").as_bytes())
            .add("period_s", &self.period_s.to_le_bytes())
            .add("fps", &self.fps.to_le_bytes())
            .add("cycles", &(self.cycles as u64).to_le_bytes())
            .add("jitter", &self.jitter.to_le_bytes())
            .add("seed", &self.seed.to_le_bytes())
            .add("p", &(self.orders.p as u64).to_le_bytes())
            .add("q", &(self.orders.q as u64).to_le_bytes());
        format!("phase:{}", h.finish())
    }
}

/// The training series: eased A -> B -> A cycles with jittered lengths.
pub fn base_timing_series(settings: &PhaseSettings) -> Vec<f64> {
    let mut rng = StdRng::seed_from_u64(settings.seed ^ 0x0050_4841_5345);
    let mut out = Vec::new();
    for _ in 0..settings.cycles {
        let stretch = 1.0 + settings.jitter * (2.0 * rng.random::<f64>() - 1.0);
        let frames = (settings.period_s * settings.fps as f64 * stretch)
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

/// A fitted layer phase model and what the fit did to reach it.
#[derive(Debug, Clone)]
pub struct FittedPhase {
    /// The model and its training series, as stored in the model file.
    pub stored: StoredSeries,
    /// The settle loop's steps (chains rejected, innovation scale raised, ...).
    pub adjustments: Vec<String>,
}

/// Fits the phase model for `settings` (BARMA, settled to pass the million-step check).
pub fn fit_phase(settings: &PhaseSettings) -> Result<FittedPhase, BarmaError> {
    let series = base_timing_series(settings);
    let mut settle = SettleSettings::default();
    settle.barma.orders = settings.orders;
    settle.barma.sampler.seed = settings.seed;
    let settled = settle_barma(&series, &settle)?;
    Ok(FittedPhase {
        stored: StoredSeries {
            model: settled.model,
            history: series,
        },
        adjustments: settled.adjustments,
    })
}

/// How a fitted phase plays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhasePlay {
    /// Seconds of the base cycle.
    pub period_s: f64,
    /// The model's frame rate (one step per frame at this rate).
    pub fps: u32,
    /// 0 = the exact base cycle, 1 = the free forecast with the fitted innovations.
    pub variation: f64,
    /// How far past pose A (below 0) and pose B (above 1) the phase may go.
    pub overshoot: f64,
    /// Seed of the innovations (each block mixes in its index).
    pub seed: u64,
}

/// Frames each forecast block is warmed up for before it is shown (three seconds at 30 fps).
const WARMUP_FRAMES: u64 = 90;

/// Seconds per forecast block. Every block starts from the base cycle, and a free forecast
/// drifts from it as it goes (measured on the adventurer's model: RMS 0.10 of the phase in
/// the first 5 s, 0.21 after 10 to 20 s, 0.28 after 40 s): short blocks keep the timing near
/// the scene's, so a partial `variation` blends two phases that are still in step.
pub const PHASE_BLOCK_SECONDS: u64 = 10;

/// One block of a [`LayerPhase`]: the forecaster, held `variation` of the way from the base
/// cycle.
#[derive(Debug)]
struct PhaseGenerator {
    model: Arc<ArmaModel>,
    base: PingPong,
    play: PhasePlay,
    forecaster: Forecaster,
    /// The frame the next value is for.
    frame: u64,
}

impl PhaseGenerator {
    fn advance(&mut self) -> f64 {
        let base = self.base.sample(self.frame);
        self.frame += 1;
        let forecast = self.forecaster.step();
        base + self.play.variation * (forecast - base)
    }
}

impl BlockGenerator for PhaseGenerator {
    fn start(&mut self, block: u64, first_frame: u64) {
        let from = first_frame.saturating_sub(WARMUP_FRAMES);
        let p = self.model.p().min(MAX_ORDER);
        // The base cycle's last p values before `from`, oldest first.
        let mut history = [0.0; MAX_ORDER];
        for (i, h) in history[..p].iter_mut().enumerate() {
            let back = (p - i) as u64;
            *h = match from.checked_sub(back) {
                Some(k) => self.base.sample(k),
                None => 0.0,
            };
        }
        let noise = self.model.innovation_scale;
        self.forecaster = Forecaster::new(
            &self.model,
            &history[..p],
            noise,
            block_seed(self.play.seed, block),
        );
        self.frame = from;
        while self.frame < first_frame {
            self.advance();
        }
    }

    fn next_value(&mut self) -> f64 {
        self.advance()
    }
}

/// A layer's phase forecast frame by frame at the model's rate (wrap it in
/// [`crate::motion::Resampled`] for another clock), clamped to
/// `[-overshoot, 1 + overshoot]`, in blocks of [`PHASE_BLOCK_SECONDS`] cross-faded over one
/// second. Sampling consecutive frames costs one step and allocates nothing; any frame
/// costs at most one warm-up and one block.
#[derive(Debug)]
pub struct LayerPhase {
    blocks: Blocked<PhaseGenerator>,
    range: [f64; 2],
}

impl LayerPhase {
    /// Plays `stored` (a model from [`fit_phase`]) as `play` says.
    pub fn new(stored: &StoredSeries, play: PhasePlay) -> LayerPhase {
        let model = Arc::new(stored.model.clone());
        let base = PingPong::new(play.period_s, play.fps);
        let make = || PhaseGenerator {
            forecaster: Forecaster::new(&model, &stored.history, 0.0, play.seed),
            model: model.clone(),
            base,
            play,
            frame: 0,
        };
        let fps = play.fps.max(1) as u64;
        LayerPhase {
            blocks: Blocked::new(make, PHASE_BLOCK_SECONDS * fps, fps),
            range: [-play.overshoot, 1.0 + play.overshoot],
        }
    }
}

impl MotionSource for LayerPhase {
    fn sample(&mut self, n: u64) -> f64 {
        self.blocks.value(n).clamp(self.range[0], self.range[1])
    }
}

/// A joined layer's phase: its own forecast `own`, held within `bound` of the phase of the
/// layer it is joined to (`parent`) by a smooth saturation, `parent + bound tanh((own -
/// parent) / bound)`: close phases pass almost unchanged, and the offset never reaches the
/// bound, so the join never tears. Clamping both phases to the same range afterwards keeps
/// the bound (the clamp never moves two values further apart).
pub fn join_phase(parent: f64, own: f64, bound: f64) -> f64 {
    if bound <= 0.0 {
        return parent;
    }
    parent + bound * ((own - parent) / bound).tanh()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base_timing_is_eased_and_jittered() {
        let s = PhaseSettings::default();
        let series = base_timing_series(&s);
        let nominal = (s.period_s * s.fps as f64) as usize * s.cycles;
        assert!((series.len() as f64 / nominal as f64 - 1.0).abs() < s.jitter);
        assert!(series.iter().all(|v| (0.0..=1.0).contains(v)));
        assert_eq!(series[0], 0.0);
        // Eased: the first step is much smaller than the mid-stroke step.
        assert!(series[1] < 0.2 * (series[16] - series[15]));
    }

    #[test]
    fn the_key_names_every_setting() {
        let s = PhaseSettings::default();
        assert!(s.key().starts_with("phase:"));
        assert_eq!(s.key(), PhaseSettings::default().key());
        for other in [
            PhaseSettings {
                period_s: 0.9,
                ..s.clone()
            },
            PhaseSettings {
                fps: 24,
                ..s.clone()
            },
            PhaseSettings {
                seed: 1,
                ..s.clone()
            },
        ] {
            assert_ne!(other.key(), s.key());
        }
    }

    #[test]
    fn a_join_bounds_the_offset_and_keeps_close_phases() {
        assert_eq!(join_phase(0.3, 0.3, 0.1), 0.3);
        assert!((join_phase(0.3, 0.31, 0.1) - 0.31).abs() < 1e-4);
        for own in [-1.0, 0.0, 0.7, 2.0] {
            assert!((join_phase(0.3, own, 0.1) - 0.3).abs() < 0.1);
        }
        assert_eq!(join_phase(0.3, 0.9, 0.0), 0.3);
    }
}
