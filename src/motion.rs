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

#[cfg(test)]
mod tests {
    use super::*;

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
