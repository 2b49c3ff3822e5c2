//! The timing of a key-pose sequence: where along its poses a character is at frame n.
//!
//! A character of n key poses has a pose value that is a position along the sequence, pose
//! k at value k (see [`crate::render::PoseSequence`]). Over one cycle of `period` seconds a
//! ping-pong goes from pose 0 to pose n - 1 and back, eased at both ends exactly as two
//! poses are (a share `(1 - cos(2 pi t / period)) / 2` of the way); a loop walks through
//! every pose and on to the first again (a share `t / period` of the way each cycle, not
//! wrapped, so joined layers of one character compare phases without a seam; the renderer
//! reads it modulo n). The share of the way becomes a position through the sequence's pace
//! (each step's share of the way, [`crate::render::PreparedCharacter::step_pace`]), so
//! each step takes time in proportion to how much it changes.
//!
//! With variation, BARMA varies the timing of every step: a layer's fitted phase model
//! ([`LayerPhase`]) is played with one base cycle per two steps (up one step, down the
//! next), and its departure from that base cycle, in phase (a share of one step), is added
//! to the sequence position. The departure is bounded and every forecast block starts on
//! the base cycle, so steps come early or late by a little and never drift: the period
//! stays one cycle. A step's phase model is capped so its departure changes by less than
//! half the base cycle's steepest step per frame, so a loop's position never runs back.

use std::sync::Arc;

use crate::motion::{MotionSource, PingPong, Resampled};

use super::phase::{LayerPhase, PhasePlay};
use super::stored::StoredSeries;

/// How a character's key poses follow each other over one cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Cycle {
    /// There and back: poses 0, 1, ..., n-1, then back to 0 the same way, eased at both
    /// ends (two poses: today's A -> B -> A).
    #[default]
    PingPong,
    /// Round: poses 0, 1, ..., n-1 and on to 0 again at an even pace (a walk cycle).
    Loop,
}

impl Cycle {
    /// Parses a `cycle` value as the scene file and `new --cycle` write it.
    pub fn parse(name: &str) -> Option<Cycle> {
        match name {
            "pingpong" => Some(Cycle::PingPong),
            "loop" => Some(Cycle::Loop),
            _ => None,
        }
    }

    /// The name used in scene files.
    pub fn name(self) -> &'static str {
        match self {
            Cycle::PingPong => "pingpong",
            Cycle::Loop => "loop",
        }
    }

    /// The pose-to-pose pairs a character of `poses` key poses is prepared as, each
    /// `[from, to]` into its poses: consecutive poses, and with a loop the last back to the
    /// first (a ping-pong plays its pairs backwards on the way back).
    pub fn pairs(self, poses: usize) -> Vec<[usize; 2]> {
        let mut pairs: Vec<[usize; 2]> = (1..poses).map(|k| [k - 1, k]).collect();
        if self == Cycle::Loop && poses >= 2 {
            pairs.push([poses - 1, 0]);
        }
        pairs
    }
}

/// The shape of a key-pose sequence as its timing needs it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StepCycle {
    /// Key poses (at least two).
    pub poses: usize,
    /// There and back, or round.
    pub cycle: Cycle,
}

impl StepCycle {
    /// Steps walked in one cycle: 2 (n - 1) there and back, n round.
    pub fn steps_per_cycle(self) -> usize {
        match self.cycle {
            Cycle::PingPong => 2 * self.poses.saturating_sub(1),
            Cycle::Loop => self.poses,
        }
        .max(1)
    }

    /// The positions a layer may take, `overshoot` past either end of a ping-pong (a loop
    /// runs on without end).
    pub fn range(self, overshoot: f64) -> [f64; 2] {
        match self.cycle {
            Cycle::PingPong => [-overshoot, (self.poses - 1) as f64 + overshoot],
            Cycle::Loop => [f64::NEG_INFINITY, f64::INFINITY],
        }
    }
}

/// A phase model's departure from its base cycle, one value per model step.
#[derive(Debug)]
struct Departure {
    phase: LayerPhase,
    base: PingPong,
}

impl MotionSource for Departure {
    fn sample(&mut self, n: u64) -> f64 {
        self.phase.sample(n) - self.base.sample(n)
    }
}

/// The sequence position of a character (or of one of its layers) at each frame: the base
/// timing of its cycle plus, with variation, a phase model's departure. Stateless but for
/// the forecast; no allocation per frame.
#[derive(Debug)]
pub struct StepTiming {
    shape: StepCycle,
    pace: Arc<[f64]>,
    frames_per_cycle: f64,
    range: [f64; 2],
    departure: Option<Resampled<Departure>>,
}

impl StepTiming {
    /// The exact timing of `shape` at `pace` (where each step starts as a share of the way,
    /// 0 to 1; an even pace when it does not hold one step more than the way has) over
    /// cycles of `period` seconds at `fps`, clamped to `overshoot` past the ends of a
    /// ping-pong.
    pub fn new(shape: StepCycle, pace: Arc<[f64]>, period: f64, fps: u32, overshoot: f64) -> Self {
        let steps = match shape.cycle {
            Cycle::PingPong => shape.poses - 1,
            Cycle::Loop => shape.poses,
        };
        let pace = match pace.len() == steps + 1 {
            true => pace,
            false => (0..=steps).map(|k| k as f64 / steps as f64).collect(),
        };
        StepTiming {
            shape,
            pace,
            frames_per_cycle: (period * fps as f64).max(1.0),
            range: shape.range(overshoot),
            departure: None,
        }
    }

    /// The timing of `shape` at `pace` varied by `stored` (a model from
    /// [`super::fit_phase`]), played as `play` says with `play.period_s` the whole cycle's:
    /// its base cycle spans two steps.
    pub fn varied(
        shape: StepCycle,
        pace: Arc<[f64]>,
        stored: &StoredSeries,
        play: PhasePlay,
        fps: u32,
    ) -> Self {
        let mut timing = StepTiming::new(shape, pace, play.period_s, fps, play.overshoot);
        let two_steps = PhasePlay {
            period_s: 2.0 * play.period_s / shape.steps_per_cycle() as f64,
            ..play
        };
        let (model, clock) = two_steps.rates(fps);
        let departure = Departure {
            phase: LayerPhase::new(stored, two_steps),
            base: PingPong::new(play.cycle_frames as f64, 1),
        };
        timing.departure = Some(Resampled::new(departure, model, clock));
        timing
    }

    /// Whole cycles before frame `n` and the share of the current one, kept exact over a
    /// month of frames when a cycle is a whole number of frames.
    fn cycle_at(&self, n: u64) -> (u64, f64) {
        let whole = self.frames_per_cycle.floor() as u64;
        if (self.frames_per_cycle - whole as f64).abs() < 1e-9 {
            (n / whole, (n % whole) as f64 / self.frames_per_cycle)
        } else {
            let t = n as f64 / self.frames_per_cycle;
            (t.floor() as u64, t.fract())
        }
    }
}

impl StepTiming {
    /// The position `way` (0 to 1) of the way through the sequence is at: in step k where
    /// the pace puts it, as far into the step as the way is into the step's share.
    fn position(&self, way: f64) -> f64 {
        let pace = &self.pace;
        let last = pace.len().saturating_sub(2);
        let k = pace[1..=last]
            .iter()
            .take_while(|&&start| start <= way)
            .count();
        let share = pace[k + 1] - pace[k];
        k as f64 + (way - pace[k]) / share
    }
}

impl MotionSource for StepTiming {
    fn sample(&mut self, n: u64) -> f64 {
        let (cycles, t) = self.cycle_at(n);
        let base = match self.shape.cycle {
            Cycle::PingPong => self.position(0.5 - 0.5 * (std::f64::consts::TAU * t).cos()),
            Cycle::Loop => (self.shape.poses as u64 * cycles) as f64 + self.position(t),
        };
        let departure = self.departure.as_mut().map_or(0.0, |d| d.sample(n));
        (base + departure).clamp(self.range[0], self.range[1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::{PHASE_CYCLE_FRAMES, PhaseSettings, base_timing_series};

    /// No pace of its own: every step an even share.
    fn even() -> Arc<[f64]> {
        Arc::from(Vec::new())
    }

    #[test]
    fn a_step_that_changes_more_takes_longer() {
        let shape = StepCycle {
            poses: 3,
            cycle: Cycle::Loop,
        };
        // Step 0 half the way, steps 1 and 2 a quarter each; 40 frames a cycle.
        let pace: Arc<[f64]> = Arc::from(vec![0.0, 0.5, 0.75, 1.0]);
        let mut timing = StepTiming::new(shape, pace, 4.0, 10, 0.05);
        assert_eq!(timing.sample(10), 0.5);
        assert_eq!(timing.sample(20), 1.0);
        assert_eq!(timing.sample(25), 1.5);
        assert_eq!(timing.sample(30), 2.0);
        assert_eq!(timing.sample(40), 3.0);
        assert_eq!(timing.sample(45), 3.25);
    }

    #[test]
    fn a_loop_walks_every_pose_once_per_period_at_an_even_pace() {
        let shape = StepCycle {
            poses: 8,
            cycle: Cycle::Loop,
        };
        // 1.2 s at 30 fps: 36 frames per cycle, 4.5 per step.
        let mut timing = StepTiming::new(shape, even(), 1.2, 30, 0.05);
        let x: Vec<f64> = (0..=72).map(|n| timing.sample(n)).collect();
        assert_eq!(x[0], 0.0);
        assert!((x[36] - 8.0).abs() < 1e-12 && (x[72] - 16.0).abs() < 1e-12);
        for w in x.windows(2) {
            assert!((w[1] - w[0] - 8.0 / 36.0).abs() < 1e-12, "{w:?}");
        }
    }

    #[test]
    fn a_ping_pong_goes_to_the_last_pose_and_back_eased() {
        let shape = StepCycle {
            poses: 4,
            cycle: Cycle::PingPong,
        };
        let mut timing = StepTiming::new(shape, even(), 1.0, 30, 0.05);
        assert_eq!(timing.sample(0), 0.0);
        assert!((timing.sample(15) - 3.0).abs() < 1e-12);
        assert!(timing.sample(30).abs() < 1e-12);
        // Two poses: the base cycle itself.
        let pair = StepCycle {
            poses: 2,
            cycle: Cycle::PingPong,
        };
        let mut two = StepTiming::new(pair, even(), 0.9, 30, 0.05);
        let mut base = PingPong::new(0.9, 30);
        for n in 0..60 {
            assert!((two.sample(n) - base.sample(n)).abs() < 1e-12);
        }
    }

    #[test]
    fn variation_moves_the_steps_but_keeps_the_period_and_the_direction() {
        let settings = PhaseSettings::default();
        let series = base_timing_series(&settings);
        let stored = crate::trajectory::seasonal_fallback(&series, PHASE_CYCLE_FRAMES as usize);
        let shape = StepCycle {
            poses: 8,
            cycle: Cycle::Loop,
        };
        let play = PhasePlay {
            period_s: 1.2,
            cycle_frames: settings.cycle_frames,
            variation: 1.0,
            overshoot: 0.05,
            seed: 5,
        };
        let mut varied = StepTiming::varied(shape, even(), &stored, play, 30);
        let mut exact = StepTiming::new(shape, even(), 1.2, 30, 0.05);
        let frames = 36 * 200;
        let (mut largest, mut sum_sq) = (0.0f64, 0.0);
        let mut last = varied.sample(0);
        for n in 1..frames {
            let x = varied.sample(n);
            assert!(x > last, "frame {n}: the walk runs back ({last} -> {x})");
            last = x;
            let d = x - exact.sample(n);
            largest = largest.max(d.abs());
            sum_sq += d * d;
        }
        let rms = (sum_sq / frames as f64).sqrt();
        assert!(rms > 0.01, "the timing varies: RMS {rms} of a step");
        assert!(largest < 1.0, "never a whole step off: {largest}");
        // Still one cycle per period after 200 cycles.
        assert!((last / 8.0 - 200.0).abs() < 0.05, "{last}");
    }
}
