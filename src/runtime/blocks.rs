//! Recursive motion made a function of (seed, n) by blocks, so frame `n` costs bounded work
//! however far into a run it is (a skipped frame, a late start, a restart a month in, a
//! second screen of a video wall).
//!
//! Time is cut into blocks of `block_frames`. Block `b`'s trajectory starts from a warm-up
//! seeded by (seed, b) a little before the block begins and is stepped with noise keyed by
//! (seed, frame), so it is the same wherever it is computed from. The last `fade_frames` of
//! each block cross-fade into the next block's trajectory, so block edges do not jump.
//! Sampling consecutive frames steps the cached trajectory once; any other frame recomputes
//! from the block start (at most warm-up + block + fade steps).

use crate::motion::MotionSource;

/// A recursive motion: a state stepped once per frame by a noise value in [-1, 1).
pub trait Recurrence: Send {
    /// The state carried from frame to frame (lags, velocities).
    type State: Clone + PartialEq + std::fmt::Debug + Send;
    /// The state before warm-up.
    fn initial(&self) -> Self::State;
    /// One frame forward.
    fn step(&self, state: &mut Self::State, noise: f64);
    /// The scalar the motion shows.
    fn value(&self, state: &Self::State) -> f64;
}

/// Block lengths in frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BlockTiming {
    /// Frames per block (60 s at 30 fps is 1800).
    pub block_frames: u64,
    /// Steps of warm-up before a block's trajectory starts (forgets the initial state).
    pub warmup_steps: u64,
    /// Frames at the end of a block spent cross-fading into the next one.
    pub fade_frames: u64,
}

/// A deterministic noise value in [-1, 1) for (seed, stream, index): SplitMix64 finalizer.
pub fn noise(seed: u64, stream: u64, index: u64) -> f64 {
    let mut z = seed
        ^ stream.wrapping_mul(0xD1B5_4A32_D192_ED03)
        ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

#[derive(Clone, Debug)]
struct Track<S> {
    block: u64,
    at: u64,
    state: S,
}

/// A [`Recurrence`] sampled by blocks: a [`MotionSource`] whose value at `n` depends only on
/// the recurrence, the seed and `n`.
pub struct Blocked<R: Recurrence> {
    rec: R,
    seed: u64,
    timing: BlockTiming,
    tracks: [Option<Track<R::State>>; 2],
}

const STEP_STREAM: u64 = 0;
const WARMUP_STREAM: u64 = 1;

impl<R: Recurrence> Blocked<R> {
    /// Blocks of `timing` over `rec`, seeded by `seed`.
    pub fn new(rec: R, seed: u64, timing: BlockTiming) -> Self {
        let timing = BlockTiming {
            block_frames: timing.block_frames.max(1),
            fade_frames: timing
                .fade_frames
                .min(timing.block_frames.saturating_sub(1)),
            ..timing
        };
        Blocked {
            rec,
            seed,
            timing,
            tracks: [None, None],
        }
    }

    /// The frame at which block `b`'s trajectory starts (its fade-in begins there).
    fn start(&self, block: u64) -> u64 {
        (block * self.timing.block_frames).saturating_sub(self.timing.fade_frames)
    }

    /// Block `b`'s state at its start frame, after its warm-up.
    fn warm(&self, block: u64) -> R::State {
        let mut s = self.rec.initial();
        let key = self.seed ^ block.wrapping_mul(0xA076_1D64_78BD_642F);
        for i in 0..self.timing.warmup_steps {
            self.rec.step(&mut s, noise(key, WARMUP_STREAM, i));
        }
        s
    }

    fn advance(
        &self,
        slot: usize,
        tracks: &mut [Option<Track<R::State>>; 2],
        block: u64,
        n: u64,
    ) -> f64 {
        let reusable = tracks[slot]
            .as_ref()
            .is_some_and(|t| t.block == block && t.at <= n);
        if !reusable {
            tracks[slot] = Some(Track {
                block,
                at: self.start(block),
                state: self.warm(block),
            });
        }
        let t = tracks[slot].as_mut().expect("track was just set");
        while t.at < n {
            t.at += 1;
            self.rec
                .step(&mut t.state, noise(self.seed, STEP_STREAM, t.at));
        }
        self.rec.value(&t.state)
    }

    /// The value at frame `n` and the state of block `n / block_frames` at `n`.
    pub fn sample_with_state(&mut self, n: u64) -> (f64, R::State) {
        let v = self.sample(n);
        let state = self.tracks[0]
            .as_ref()
            .map(|t| t.state.clone())
            .expect("sample sets the current track");
        (v, state)
    }
}

impl<R: Recurrence> MotionSource for Blocked<R> {
    fn sample(&mut self, n: u64) -> f64 {
        let b = n / self.timing.block_frames;
        let mut tracks = std::mem::take(&mut self.tracks);
        // Moving into the next block: its trajectory is already running in the second slot.
        if tracks[1].as_ref().is_some_and(|t| t.block == b) {
            tracks.swap(0, 1);
        }
        let mut v = self.advance(0, &mut tracks, b, n);
        let next_start = (b + 1) * self.timing.block_frames;
        if self.timing.fade_frames > 0 && n + self.timing.fade_frames >= next_start {
            let into = n + self.timing.fade_frames - next_start;
            let w = (into + 1) as f64 / (self.timing.fade_frames + 1) as f64;
            let v_next = self.advance(1, &mut tracks, b + 1, n);
            v += (v_next - v) * w;
        }
        self.tracks = tracks;
        v
    }
}

/// A lightly damped resonator driven by noise: `x' = 2 r cos(w) x - r^2 x_prev + s u`,
/// the simplest recursive sway (a pendulum in gusty wind), bounded for `r < 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Resonator {
    /// Pole radius (damping), below 1.
    pub radius: f64,
    /// Angular frequency in radians per frame.
    pub omega: f64,
    /// Noise gain.
    pub gain: f64,
}

impl Recurrence for Resonator {
    type State = [f64; 2];

    fn initial(&self) -> [f64; 2] {
        [0.0, 0.0]
    }

    fn step(&self, s: &mut [f64; 2], noise: f64) {
        let x = 2.0 * self.radius * self.omega.cos() * s[0] - self.radius * self.radius * s[1]
            + self.gain * noise;
        *s = [x, s[0]];
    }

    fn value(&self, s: &[f64; 2]) -> f64 {
        s[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn source(seed: u64) -> Blocked<Resonator> {
        Blocked::new(
            Resonator {
                radius: 0.98,
                omega: 0.2,
                gain: 0.05,
            },
            seed,
            BlockTiming {
                block_frames: 1800,
                warmup_steps: 300,
                fade_frames: 30,
            },
        )
    }

    #[test]
    fn state_near_1e8_computed_directly_equals_stepping_from_its_block_start() {
        let n = 100_000_000 + 1234;
        let block_start = (n / 1800) * 1800 - 30;
        let (direct, direct_state) = source(7).sample_with_state(n);
        let mut stepped = source(7);
        let mut last = (0.0, [0.0; 2]);
        for k in block_start..=n {
            last = stepped.sample_with_state(k);
        }
        assert_eq!(direct.to_bits(), last.0.to_bits());
        assert_eq!(direct_state, last.1);
    }

    #[test]
    fn skipping_and_jumping_give_the_same_values_as_straight_through() {
        let mut straight = source(3);
        let all: Vec<f64> = (0..4000).map(|n| straight.sample(n)).collect();
        let mut jumpy = source(3);
        for n in [5u64, 6, 1700, 1780, 1799, 1800, 1801, 3700, 20, 3999] {
            assert_eq!(
                jumpy.sample(n).to_bits(),
                all[n as usize].to_bits(),
                "n={n}"
            );
        }
    }

    #[test]
    fn block_edges_fade_instead_of_jumping() {
        let mut s = source(11);
        let v: Vec<f64> = (1700..1900).map(|n| s.sample(n)).collect();
        let largest_step = v
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .fold(0.0, f64::max);
        let amplitude = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        assert!(amplitude > 0.05, "the motion moves: {amplitude}");
        assert!(
            largest_step < 0.5 * amplitude,
            "step {largest_step} vs amplitude {amplitude}"
        );
    }

    #[test]
    fn different_seeds_give_different_motion() {
        assert_ne!(source(1).sample(5000), source(2).sample(5000));
    }
}
