//! Motion sources: the one interface between "what moves" and "how it is drawn".
//!
//! Every animated quantity in a scene (a character's phase along its key-motions, a plant's
//! sway angle, a style value from motion capture) is a scalar per frame produced by a
//! [`MotionSource`]. The runtime samples each source once per frame and hands the values to
//! the renderer. Time is an integer frame index: seconds are derived as `n as f64 / fps`.

/// A scalar that changes from frame to frame.
///
/// `sample(n)` must be a function of the source's parameters, its seed and `n` alone, so that
/// a skipped frame, a late start or a second screen of a video wall gets the same value.
/// Sources with recursive state (a forecast) keep it inside and step it forward cheaply when
/// called with consecutive frames, recomputing from a block start (bounded work) otherwise.
/// Sampling in steady state must not allocate.
pub trait MotionSource: Send {
    /// The value at frame `n`.
    fn sample(&mut self, n: u64) -> f64;
}

/// A character's base timing: pose A -> B -> A once per period, eased at both ends
/// (`s = (1 - cos(2 pi t / period)) / 2`). Stateless, so any frame costs the same.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PingPong {
    frames_per_cycle: f64,
}

impl PingPong {
    /// A cycle of `period` seconds at `fps` frames per second.
    pub fn new(period: f64, fps: u32) -> Self {
        PingPong {
            frames_per_cycle: (period * fps as f64).max(1.0),
        }
    }
}

impl MotionSource for PingPong {
    fn sample(&mut self, n: u64) -> f64 {
        // Reduce the integer frame first so a month-long run keeps full precision.
        let whole = self.frames_per_cycle.floor() as u64;
        let t = if (self.frames_per_cycle - whole as f64).abs() < 1e-9 {
            (n % whole) as f64 / self.frames_per_cycle
        } else {
            (n as f64 / self.frames_per_cycle).fract()
        };
        0.5 - 0.5 * (std::f64::consts::TAU * t).cos()
    }
}

/// A source whose own frames come at `native` frames per second (a forecast fitted at the
/// scene's rate, a recorded series), sampled at the playback clock's `play` rate: playback
/// frame n is at `n / play` seconds, native frame `n * native / play`, and between native
/// frames the value is interpolated linearly. Equal rates pass frames through untouched.
///
/// The last two native frames are kept, so a clock faster than the source (several playback
/// frames between two native ones) never asks the inner source for a frame behind its
/// newest one (which would restart a forecast's block). No allocation.
#[derive(Debug)]
pub struct Resampled<S> {
    inner: S,
    native: u64,
    play: u64,
    /// (native frame, value) of the two most recent inner samples.
    recent: [Option<(u64, f64)>; 2],
}

impl<S: MotionSource> Resampled<S> {
    /// `inner` (frames at `native` per second) seen by a clock at `play` per second.
    pub fn new(inner: S, native: u32, play: u32) -> Self {
        Resampled {
            inner,
            native: native.max(1) as u64,
            play: play.max(1) as u64,
            recent: [None; 2],
        }
    }

    fn native_value(&mut self, k: u64) -> f64 {
        if let Some((_, v)) = self.recent.iter().flatten().find(|(at, _)| *at == k) {
            return *v;
        }
        let v = self.inner.sample(k);
        self.recent = [self.recent[1], Some((k, v))];
        v
    }
}

impl<S: MotionSource> MotionSource for Resampled<S> {
    fn sample(&mut self, n: u64) -> f64 {
        if self.native == self.play {
            return self.inner.sample(n);
        }
        let scaled = n as u128 * self.native as u128;
        let k = (scaled / self.play as u128) as u64;
        let rest = (scaled % self.play as u128) as u64;
        let a = self.native_value(k);
        if rest == 0 {
            return a;
        }
        let b = self.native_value(k + 1);
        a + (b - a) * (rest as f64 / self.play as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Native frame k has the value k, and every request is recorded.
    struct Ramp(Vec<u64>);

    impl MotionSource for Ramp {
        fn sample(&mut self, n: u64) -> f64 {
            self.0.push(n);
            n as f64
        }
    }

    #[test]
    fn resampling_keeps_seconds_and_never_steps_back() {
        let mut same = Resampled::new(Ramp(Vec::new()), 30, 30);
        assert_eq!(same.sample(7), 7.0);
        // A 24 fps series on a 30 fps clock: frame 30 (1 s) is native frame 24.
        let mut slow = Resampled::new(Ramp(Vec::new()), 24, 30);
        assert_eq!(slow.sample(30), 24.0);
        assert!((slow.sample(31) - 24.8).abs() < 1e-12);
        // A 30 fps series on a 120 fps clock: four playback frames per native one, and the
        // inner source is asked for each native frame once, in order.
        let mut fast = Resampled::new(Ramp(Vec::new()), 30, 120);
        let values: Vec<f64> = (0..=120).map(|n| fast.sample(n)).collect();
        assert_eq!(values[120], 30.0);
        assert!((values[1] - 0.25).abs() < 1e-12);
        let asked = &fast.inner.0;
        assert!(asked.windows(2).all(|w| w[1] == w[0] + 1), "{asked:?}");
        // A month at 240 fps does not overflow.
        let month = 240 * 86_400 * 31;
        assert_eq!(
            Resampled::new(Ramp(Vec::new()), 30, 240).sample(month),
            (month / 8) as f64
        );
    }

    #[test]
    fn ping_pong_visits_both_poses_and_repeats() {
        let mut m = PingPong::new(1.0, 30);
        assert_eq!(m.sample(0), 0.0);
        assert!((m.sample(15) - 1.0).abs() < 1e-12);
        assert!((m.sample(7) - m.sample(23)).abs() < 1e-12, "symmetric");
        assert_eq!(m.sample(31), m.sample(1));
        let far = 30 * 86_400 * 31;
        assert_eq!(m.sample(far + 4), m.sample(4), "a month later, same pose");
        assert!((0..90).all(|n| (0.0..=1.0).contains(&m.sample(n))));
    }
}
