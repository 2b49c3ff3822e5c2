//! A character layer's phase along its key-motions, forecast by BARMA so it never repeats.
//!
//! A layer's pose is its phase s (0 = pose A, 1 = pose B). The model lives in cycle time:
//! it steps [`PHASE_CYCLE_FRAMES`] times per base cycle A -> B -> A whatever the scene's
//! period and rate, and playback maps the clock onto those steps ([`PhasePlay::rates`]). So
//! one model serves every period (a 0.05 s flutter and a minute-long breath fit the same
//! series in the same time) and every layer of every character; each layer's variety comes
//! from its own innovations, not from a fit of its own.
//!
//! The series BARMA learns is the eased base cycle (smoothstep of a triangle wave) over
//! several cycles, each cycle's length jittered by a few percent so the model learns natural
//! timing variation. [`fit_phase`] fits it offline (`inbetween fit`) and always returns a
//! model: when no BARMA chain keeps the period within [`PERIOD_TOLERANCE`], it falls back to
//! [`seasonal_fallback`], whose mean cycle is the base cycle by construction. The result is
//! stored in the scene's model file under [`PhaseSettings::key`].
//!
//! Playback ([`LayerPhase`]) steps the model with its fitted innovations, by blocks as the
//! sway is, so frame n is a function of (model, seed, n). `variation` says how far each step
//! may leave the base timing: the step is `b + v (forecast - b)`, with `b` the base cycle's
//! value at that step, so 0 is the exact cycle, 1 the free forecast, and anything between a
//! forecast held near the cycle. Every block starts from the base cycle, so the forecast's
//! timing cannot drift from the scene's period for longer than a block. The phase is
//! clamped to `[-overshoot, 1 + overshoot]`: the renderer extrapolates the key-motions past
//! pose A and pose B by at most that much.

use std::sync::Arc;

use rand::RngExt;

use crate::keymotion::file::InputHasher;
use crate::motion::{MotionSource, PingPong, Resampled};
use crate::seeded_rng::seeded_rng;

use super::blocks::{BlockGenerator, Blocked};
use super::fit::ArmaOrders;
use super::forecast::Forecaster;
use super::model::{ArmaModel, MAX_ORDER, series_amplitude};
use super::settle::{SettleSettings, settle_barma};
use super::sources::block_seed;
use super::stored::StoredSeries;

/// Model steps per base cycle. 27 is the garden's and the demo's 0.9 s at 30 fps, where the
/// BARMA settings were tuned, so those scenes play model steps one to one; it is at most
/// [`MAX_ORDER`], so the seasonal fallback's AR part holds one whole cycle.
pub const PHASE_CYCLE_FRAMES: u32 = 27;

/// What a layer's phase model is fitted from. Nothing in it depends on the scene: one model
/// serves every layer of every character.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseSettings {
    /// Model steps per base cycle.
    pub cycle_frames: u32,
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
            cycle_frames: PHASE_CYCLE_FRAMES,
            cycles: 12,
            jitter: 0.04,
            seed: 0,
            orders: ArmaOrders::default(),
        }
    }
}

impl PhaseSettings {
    /// The name the fitted model is stored under in the scene's model file: `phase:` and a
    /// hash of every setting and the program version, so a changed setting or program looks
    /// for (and fits) another model.
    pub fn key(&self) -> String {
        let mut h = InputHasher::default();
        h.add("program", env!("CARGO_PKG_VERSION").as_bytes())
            .add("cycle_frames", &self.cycle_frames.to_le_bytes())
            .add("cycles", &(self.cycles as u64).to_le_bytes())
            .add("jitter", &self.jitter.to_le_bytes())
            .add("seed", &self.seed.to_le_bytes())
            .add("p", &(self.orders.p as u64).to_le_bytes())
            .add("q", &(self.orders.q as u64).to_le_bytes());
        format!("phase:{}", h.finish())
    }
}

/// The value of the eased base cycle at `u` of the way through it (0 at pose A, 1 at B).
fn eased(u: f64) -> f64 {
    let triangle = 1.0 - (2.0 * u - 1.0).abs();
    triangle * triangle * (3.0 - 2.0 * triangle)
}

/// The training series: eased A -> B -> A cycles with jittered lengths.
pub fn base_timing_series(settings: &PhaseSettings) -> Vec<f64> {
    let mut rng = seeded_rng(settings.seed ^ 0x0050_4841_5345);
    let mut out = Vec::new();
    for _ in 0..settings.cycles {
        let stretch = 1.0 + settings.jitter * (2.0 * rng.random::<f64>() - 1.0);
        let frames = (settings.cycle_frames as f64 * stretch).round().max(4.0) as usize;
        out.extend((0..frames).map(|i| eased(i as f64 / frames as f64)));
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
    /// Why BARMA was not used, when the model is the [`seasonal_fallback`].
    pub fallback: Option<String>,
}

/// The kernel budget a phase fit starts from, halved once (10, then 5) before the linear
/// ARMA. Measured on the eased cycle (seeds 0 to 5, 2 and 4 chains): budgets of 40 never
/// gave a stable model and cost 0.3 s per chain pair; 10 and 5 cost 0.12 s and gave the
/// only stable ones. What fails falls to the seasonal fallback, cheaper still and certain
/// to keep the period, so the whole fit stays near 0.3 s of CPU.
const PHASE_K_MAX: usize = 10;

/// Chains per kernel budget in a phase fit.
const PHASE_CHAINS: usize = 2;

/// Fits the phase model for `settings`: BARMA settled to pass the million-step check and
/// whose free forecast keeps the period within [`PERIOD_TOLERANCE`]; when none does, the
/// [`seasonal_fallback`], which always does. Never fails.
pub fn fit_phase(settings: &PhaseSettings) -> FittedPhase {
    let series = base_timing_series(settings);
    let mut settle = SettleSettings::default();
    settle.barma.orders = settings.orders;
    settle.barma.sampler.seed = settings.seed;
    settle.barma.sampler.k_max = PHASE_K_MAX;
    settle.chains = PHASE_CHAINS;
    settle.halvings = 1;
    let why = match settle_barma(&series, &settle) {
        Ok(settled) => {
            let stored = StoredSeries {
                model: settled.model,
                history: series.clone(),
            };
            let cycle = free_cycle(&stored, settings);
            if (cycle - 1.0).abs() <= PERIOD_TOLERANCE {
                return FittedPhase {
                    stored,
                    adjustments: settled.adjustments,
                    fallback: None,
                };
            }
            format!("the BARMA forecast cycles every {cycle:.3} base cycles, not every 1")
        }
        Err(e) => format!("BARMA: {e}"),
    };
    FittedPhase {
        stored: seasonal_fallback(&series, settings.cycle_frames as usize),
        adjustments: vec![why.clone()],
        fallback: Some(why),
    }
}

/// How much of the base cycle's memory the seasonal fallback loses per cycle. Its AR part
/// `(1 - d) s_{t-P}` has every root at radius `(1 - d)^(1/P) < 1`, so it is stationary, and
/// a block (14 cycles with its warm-up) still ends with 93 % of the cycle's swing.
const SEASONAL_DECAY: f64 = 0.005;

/// MA taps smoothing the seasonal fallback's innovations, so neighbouring steps share them
/// and the phase does not jitter from frame to frame.
const SEASONAL_SMOOTHING: usize = 9;

/// The phase model that provably keeps the period: the last cycle, slightly damped towards
/// the series mean, plus smoothed innovations,
/// `s_t = d m + (1 - d) s_{t-P} + a_t + sum_i w_i a_{t-i}` with P = `cycle_frames`. Its
/// expected value from a start on the base cycle is `m + (1 - d)^k (b_t - m)` after k
/// cycles, periodic in exactly P steps, and its innovations are stationary, so its mean
/// cycle is the base cycle's. The innovation scale is fitted (each cycle differs from the
/// one before by as much, RMS, as the training series' cycles do, `s_t - s_{t-P}`), capped
/// so that a block's deviation from the base changes from one step to the next by less
/// than half the base cycle's steepest step (`pi / P` at phase 0.5) at 4 standard
/// deviations: then the phase crosses 0.5 upwards once per cycle, and the mean period is
/// the scene's. `cycle_frames` must be at most [`MAX_ORDER`] (the forecaster's lag buffer).
pub fn seasonal_fallback(series: &[f64], cycle_frames: usize) -> StoredSeries {
    let period = cycle_frames.clamp(1, MAX_ORDER);
    let mean = series.iter().sum::<f64>() / series.len().max(1) as f64;
    let mut phi = vec![0.0; period];
    phi[period - 1] = 1.0 - SEASONAL_DECAY;
    let weights: Vec<f64> = (1..=SEASONAL_SMOOTHING)
        .map(|i| 1.0 - i as f64 / (SEASONAL_SMOOTHING + 1) as f64)
        .collect();
    let gain = 1.0 + weights.iter().map(|w| w * w).sum::<f64>();
    // Variance of one step's change of the smoothed innovations, per unit innovation: the
    // taps [1, w_1, .., w_n, 0] differenced.
    let taps: Vec<f64> = std::iter::once(1.0)
        .chain(weights.iter().copied())
        .chain(std::iter::once(0.0))
        .collect();
    let step_gain = 1.0 + taps.windows(2).map(|t| (t[1] - t[0]).powi(2)).sum::<f64>();
    let block_cycles = (WARMUP_CYCLES + PHASE_BLOCK_CYCLES) as f64;
    let steepest = std::f64::consts::PI / period as f64;
    let cap = steepest / (8.0 * (step_gain * block_cycles).sqrt());
    let changes: Vec<f64> = series
        .windows(period + 1)
        .map(|w| w[period] - w[0])
        .collect();
    let rms_change =
        (changes.iter().map(|c| c * c).sum::<f64>() / changes.len().max(1) as f64).sqrt();
    let lo = series.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = series.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    StoredSeries {
        model: ArmaModel {
            intercept: SEASONAL_DECAY * mean,
            phi,
            kappa: weights.iter().map(|w| -w).collect(),
            plane: None,
            kernels: Vec::new(),
            innovation_scale: (rms_change / gain.sqrt()).min(cap),
            range: [lo, hi],
            amplitude: series_amplitude(series),
        },
        history: series.to_vec(),
    }
}

/// How far the free forecast's mean cycle may be from the base cycle. The million-step
/// check only proves a model bounded and alive; a chain can also settle on a bounded
/// oscillation at another frequency (one cycled three times too fast).
pub const PERIOD_TOLERANCE: f64 = 0.02;

/// Model steps of free forecast (variation 1) over which a fitted model's cycle is measured.
const PERIOD_CHECK_FRAMES: u64 = 60_000;

/// The mean cycle of `stored`'s free forecast with its innovations, in base cycles: steps
/// per upward crossing of phase 0.5, over the steps per cycle.
pub fn free_cycle(stored: &StoredSeries, settings: &PhaseSettings) -> f64 {
    let mut phase = LayerPhase::new(
        stored,
        PhasePlay {
            period_s: 1.0,
            cycle_frames: settings.cycle_frames,
            variation: 1.0,
            overshoot: 0.05,
            seed: settings.seed,
        },
    );
    let mut last = phase.sample(0);
    let mut crossings = 0u64;
    for n in 1..PERIOD_CHECK_FRAMES {
        let v = phase.sample(n);
        crossings += (last < 0.5 && v >= 0.5) as u64;
        last = v;
    }
    PERIOD_CHECK_FRAMES as f64 / crossings.max(1) as f64 / settings.cycle_frames.max(1) as f64
}

/// How a fitted phase plays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhasePlay {
    /// Seconds of the base cycle.
    pub period_s: f64,
    /// The model's steps per base cycle (the fit's [`PhaseSettings::cycle_frames`]).
    pub cycle_frames: u32,
    /// 0 = the exact base cycle, 1 = the free forecast with the fitted innovations.
    pub variation: f64,
    /// How far past pose A (below 0) and pose B (above 1) the phase may go.
    pub overshoot: f64,
    /// Seed of the innovations (each block mixes in its index).
    pub seed: u64,
}

/// Fixed-point scale of [`PhasePlay::rates`]: the clock's frames per cycle are kept to a
/// thousandth of a frame.
const RATE_SCALE: f64 = 1000.0;

impl PhasePlay {
    /// The (model, clock) rate pair [`Resampled`] maps a clock at `fps` onto the model's
    /// steps with: `cycle_frames` steps per `period_s` seconds. Equal when a period holds
    /// exactly `cycle_frames` frames of the clock (0.9 s at 30 fps), so those play the
    /// model's steps one to one.
    pub fn rates(&self, fps: u32) -> (u32, u32) {
        let clock = (self.period_s * fps as f64 * RATE_SCALE).round();
        let model = self.cycle_frames as f64 * RATE_SCALE;
        (model as u32, clock.clamp(1.0, u32::MAX as f64) as u32)
    }
}

/// Base cycles each forecast block is warmed up for before it is shown.
const WARMUP_CYCLES: u64 = 3;

/// Base cycles per forecast block (about 10 s at the adventurer's 0.9 s). Every block starts
/// from the base cycle, and a free forecast drifts from it as it goes (measured on the
/// adventurer's model: RMS 0.10 of the phase in the first 5 s, 0.21 after 10 to 20 s, 0.28
/// after 40 s): short blocks keep the timing near the scene's, so a partial `variation`
/// blends two phases that are still in step. Blocks cross-fade over one cycle.
pub const PHASE_BLOCK_CYCLES: u64 = 11;

/// One block of a [`LayerPhase`]: the forecaster, held `variation` of the way from the base
/// cycle.
#[derive(Debug)]
struct PhaseGenerator {
    model: Arc<ArmaModel>,
    base: PingPong,
    play: PhasePlay,
    forecaster: Forecaster,
    /// The step the next value is for.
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
        let warmup = WARMUP_CYCLES * self.play.cycle_frames.max(1) as u64;
        let from = first_frame.saturating_sub(warmup);
        let p = self.model.p().min(MAX_ORDER);
        // The base cycle's last p values before `from`, oldest first; before step 0 the
        // cycle continued backwards (a block 0 started from a flat history would hold a
        // seasonal model still for its first block).
        let cycle = self.play.cycle_frames.max(1) as i64;
        let mut history = [0.0; MAX_ORDER];
        for (i, h) in history[..p].iter_mut().enumerate() {
            let k = from as i64 - (p - i) as i64;
            *h = self
                .base
                .sample(if k < 0 { k.rem_euclid(cycle) } else { k } as u64);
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

/// A layer's phase forecast step by step at the model's rate ([`PhasePlay::rates`] and
/// [`LayerPhase::at_clock`] give it a clock), clamped to `[-overshoot, 1 + overshoot]`, in
/// blocks of [`PHASE_BLOCK_CYCLES`] cross-faded over one cycle. Sampling consecutive steps
/// costs one step and allocates nothing; any step costs at most one warm-up and one block.
#[derive(Debug)]
pub struct LayerPhase {
    blocks: Blocked<PhaseGenerator>,
    range: [f64; 2],
}

impl LayerPhase {
    /// Plays `stored` (a model from [`fit_phase`]) as `play` says, one value per model step.
    pub fn new(stored: &StoredSeries, play: PhasePlay) -> LayerPhase {
        let model = Arc::new(stored.model.clone());
        let cycle = play.cycle_frames.max(1) as u64;
        let base = PingPong::new(cycle as f64, 1);
        let make = || PhaseGenerator {
            forecaster: Forecaster::new(&model, &stored.history, 0.0, play.seed),
            model: model.clone(),
            base,
            play,
            frame: 0,
        };
        LayerPhase {
            blocks: Blocked::new(make, PHASE_BLOCK_CYCLES * cycle, cycle),
            range: [-play.overshoot, 1.0 + play.overshoot],
        }
    }

    /// Plays `stored` on a clock of `fps` frames per second: `play.cycle_frames` model
    /// steps per `play.period_s` seconds, interpolated between steps.
    pub fn at_clock(stored: &StoredSeries, play: PhasePlay, fps: u32) -> Resampled<LayerPhase> {
        let (model, clock) = play.rates(fps);
        Resampled::new(LayerPhase::new(stored, play), model, clock)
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
        let nominal = s.cycle_frames as usize * s.cycles;
        assert!((series.len() as f64 / nominal as f64 - 1.0).abs() < s.jitter);
        assert!(series.iter().all(|v| (0.0..=1.0).contains(v)));
        assert_eq!(series[0], 0.0);
        // Eased: the first step is much smaller than the mid-stroke step.
        assert!(series[1] < 0.2 * (series[7] - series[6]));
    }

    #[test]
    fn the_key_names_every_setting() {
        let s = PhaseSettings::default();
        assert!(s.key().starts_with("phase:"));
        assert_eq!(s.key(), PhaseSettings::default().key());
        for other in [
            PhaseSettings {
                cycle_frames: 24,
                ..s.clone()
            },
            PhaseSettings {
                jitter: 0.05,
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
    fn the_clock_maps_one_period_onto_one_model_cycle() {
        let play = |period_s| PhasePlay {
            period_s,
            cycle_frames: 27,
            variation: 1.0,
            overshoot: 0.05,
            seed: 0,
        };
        // 0.9 s at 30 fps is 27 frames: one to one.
        let (m, c) = play(0.9).rates(30);
        assert_eq!(m, c);
        // 60 s at 30 fps: 1800 clock frames per 27 steps; 0.05 s: 1.5 per 27.
        let (m, c) = play(60.0).rates(30);
        assert_eq!(c as f64 / m as f64, 1800.0 / 27.0);
        let (m, c) = play(0.05).rates(30);
        assert_eq!(c as f64 / m as f64, 1.5 / 27.0);
    }

    #[test]
    fn the_seasonal_fallback_keeps_the_period_and_varies() {
        let settings = PhaseSettings::default();
        let series = base_timing_series(&settings);
        let stored = seasonal_fallback(&series, settings.cycle_frames as usize);
        assert!(stored.problem().is_none(), "{:?}", stored.problem());
        // Stationary: the AR roots are at radius (1 - d)^(1/P).
        let radius = super::super::settle::spectral_radius(&stored.model.phi);
        let want = (1.0 - SEASONAL_DECAY).powf(1.0 / settings.cycle_frames as f64);
        assert!((radius - want).abs() < 1e-9, "{radius} vs {want}");
        let cycle = free_cycle(&stored, &settings);
        assert!((cycle - 1.0).abs() <= PERIOD_TOLERANCE, "cycle {cycle}");
        // It leaves the exact cycle: the innovations are alive.
        let mut phase = LayerPhase::new(
            &stored,
            PhasePlay {
                period_s: 1.0,
                cycle_frames: settings.cycle_frames,
                variation: 1.0,
                overshoot: 0.05,
                seed: 3,
            },
        );
        let mut base = PingPong::new(settings.cycle_frames as f64, 1);
        let rms = ((0..10_000)
            .map(|n| (phase.sample(n) - base.sample(n)).powi(2))
            .sum::<f64>()
            / 10_000.0)
            .sqrt();
        assert!(rms > 0.01 && rms < 0.3, "RMS departure {rms}");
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
