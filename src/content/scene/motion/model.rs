//! The motion model: how one actor moves ([`Motion`], immutable data) and the two clocks
//! its sources are built for ([`Rates`]).

use std::sync::Arc;

use crate::motion::{MotionSource, PingPong, Resampled};
use crate::trajectory::{
    ArmaModel, ForecastSource, LayerPhase, LoopedSeries, PendulumSway, PhasePlay, StepCycle,
    StepTiming, StoredSeries, SwaySettings,
};

/// Seconds over which a retarget swap blends a prop from its old sway into the new one:
/// short enough to feel immediate, long enough not to jump.
pub const RETARGET_BLEND_SECONDS: f64 = 0.5;

/// The two clocks a scene's motion is built for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rates {
    /// The scene's `fps`: the rate of recorded series (one CSV row per frame) and of
    /// fitted forecasts (one step per frame).
    pub scene: u32,
    /// The playback clock's rate (`--fps`): how often frames are drawn.
    pub play: u32,
}

impl Rates {
    /// Playback frames of a retarget blend ([`RETARGET_BLEND_SECONDS`], at least one).
    pub fn blend_frames(self) -> u64 {
        (RETARGET_BLEND_SECONDS * self.play as f64).round().max(1.0) as u64
    }
}

/// The largest sway angle a recorded or forecast series may show (as for a pendulum):
/// 1.5 rad.
pub(super) const MAX_SERIES_ANGLE_RAD: f64 = 1.5;

/// Frames each forecast block runs before it is shown (forgets its starting window).
const FORECAST_WARMUP_FRAMES: u64 = 60;

/// How one actor moves (immutable; a fresh source is built from it per playback).
#[derive(Clone, Debug)]
pub enum Motion {
    /// A character's eased A -> B -> A cycle of `period` seconds.
    Cycle {
        /// Seconds per cycle.
        period: f64,
    },
    /// A prop swinging like a (wind-driven) pendulum.
    Sway(SwaySettings),
    /// A prop following a recorded series of angles (radians, one per frame), looped.
    Series(Arc<[f64]>),
    /// A prop swaying from a fitted (B)ARMA series forecast with innovations (radians).
    Forecast {
        /// The fitted model.
        model: Arc<ArmaModel>,
        /// The series it was fitted on (forecast blocks start from it).
        history: Arc<Vec<f64>>,
        /// Innovation standard deviation.
        noise_scale: f64,
        /// Seed of the innovations.
        seed: u64,
    },
    /// A character layer's phase forecast by its fitted BARMA model.
    Phase {
        /// The fitted model and its training series (from the scene's model file).
        model: Arc<StoredSeries>,
        /// Timing, variation, overshoot and seed of the innovations.
        play: PhasePlay,
    },
    /// A key-pose sequence's position along its poses (more than two poses, or a loop):
    /// its cycle's exact timing, or with a phase model's variation of every step.
    Steps {
        /// The poses and their cycle.
        shape: StepCycle,
        /// Where each step starts, as a share of the way through the sequence.
        pace: Arc<[f64]>,
        /// Seconds per cycle.
        period: f64,
        /// How far past the ends of a ping-pong a position may go.
        overshoot: f64,
        /// The fitted phase model and how it plays (`play.period_s` is the cycle's), when
        /// the timing varies.
        varied: Option<(Arc<StoredSeries>, PhasePlay)>,
    },
    /// A prop that stands still.
    Still,
}

impl PartialEq for Motion {
    /// Same motion, same frames: series compare by identity (a re-read file is new).
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (Motion::Cycle { period: a }, Motion::Cycle { period: b }) => a == b,
            (Motion::Sway(a), Motion::Sway(b)) => a == b,
            (Motion::Series(a), Motion::Series(b)) => Arc::ptr_eq(a, b),
            (
                Motion::Forecast {
                    model: a,
                    noise_scale: na,
                    seed: sa,
                    ..
                },
                Motion::Forecast {
                    model: b,
                    noise_scale: nb,
                    seed: sb,
                    ..
                },
            ) => Arc::ptr_eq(a, b) && na == nb && sa == sb,
            (Motion::Phase { model: a, play: pa }, Motion::Phase { model: b, play: pb }) => {
                Arc::ptr_eq(a, b) && pa == pb
            }
            (
                Motion::Steps {
                    shape: a,
                    pace: ka,
                    period: pa,
                    overshoot: oa,
                    varied: va,
                },
                Motion::Steps {
                    shape: b,
                    pace: kb,
                    period: pb,
                    overshoot: ob,
                    varied: vb,
                },
            ) => {
                let same_model = match (va, vb) {
                    (Some((ma, qa)), Some((mb, qb))) => Arc::ptr_eq(ma, mb) && qa == qb,
                    (None, None) => true,
                    _ => false,
                };
                a == b && ka == kb && pa == pb && oa == ob && same_model
            }
            (Motion::Still, Motion::Still) => true,
            _ => false,
        }
    }
}

impl Motion {
    /// The same motion with its randomness (a pendulum's gusts, a forecast's innovations)
    /// seeded by `seed`; motions without randomness are returned as they are.
    pub fn with_seed(&self, seed: u64) -> Motion {
        match self {
            Motion::Sway(settings) => Motion::Sway(SwaySettings { seed, ..*settings }),
            Motion::Forecast {
                model,
                history,
                noise_scale,
                ..
            } => Motion::Forecast {
                model: model.clone(),
                history: history.clone(),
                noise_scale: *noise_scale,
                seed,
            },
            motion => motion.clone(),
        }
    }

    /// A fresh source for this motion sampled at `rates.play`, or `None` for no motion.
    /// Timing and pendulums are computed at the playback rate; recorded and fitted series
    /// step at the scene's rate and are resampled, so every source keeps wall time.
    pub fn source(&self, rates: Rates) -> Option<Box<dyn MotionSource>> {
        match self {
            Motion::Cycle { period } => Some(Box::new(PingPong::new(*period, rates.play))),
            Motion::Sway(settings) => PendulumSway::new(SwaySettings {
                fps: rates.play as f64,
                ..*settings
            })
            .ok()
            .map(|s| Box::new(s) as Box<dyn MotionSource>),
            Motion::Series(values) => Some(Box::new(Resampled::new(
                LoopedSeries::new(values.clone()),
                rates.scene,
                rates.play,
            ))),
            Motion::Forecast {
                model,
                history,
                noise_scale,
                seed,
            } => Some(Box::new(Resampled::new(
                ForecastSource::new(
                    model.clone(),
                    history.clone(),
                    *noise_scale,
                    *seed,
                    FORECAST_WARMUP_FRAMES,
                    Some([-MAX_SERIES_ANGLE_RAD, MAX_SERIES_ANGLE_RAD]),
                ),
                rates.scene,
                rates.play,
            ))),
            Motion::Phase { model, play } => {
                Some(Box::new(LayerPhase::at_clock(model, *play, rates.play)))
            }
            Motion::Steps {
                shape,
                pace,
                period,
                overshoot,
                varied,
            } => Some(Box::new(match varied {
                Some((model, play)) => {
                    StepTiming::varied(*shape, pace.clone(), model, *play, rates.play)
                }
                None => StepTiming::new(*shape, pace.clone(), *period, rates.play, *overshoot),
            })),
            Motion::Still => None,
        }
    }
}
