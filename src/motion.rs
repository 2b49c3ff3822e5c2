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
