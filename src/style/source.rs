//! A style trajectory as a [`MotionSource`]: one style value of a BVH performance over time
//! (for example the boxer's body height), normalised to 0..1, so the comic retarget can let
//! motion capture drive a component's phase (paper A's retargeting module).
//!
//! Named in a retarget file as `style:FILE.bvh:KIND` (KIND is height, reach, stride or
//! speed; FILE relative to the retarget file's folder); [`StyleTrajectory::from_spec`] parses
//! that name.

use std::path::Path;

use super::bvh;
use super::values::{BodyJoints, StyleKind, style_values};
use crate::error::InputError;
use crate::motion::MotionSource;

/// One style value of a performance over time, normalised to 0..1 and played forward then
/// backward (so the loop has no jump), resampled from the capture rate to the output rate.
#[derive(Clone, Debug)]
pub struct StyleTrajectory {
    values: Vec<f64>,
    /// Capture frames per output frame.
    step: f64,
}

impl StyleTrajectory {
    /// The trajectory of `kind` in `motion`, played at `fps` output frames per second.
    pub fn new(motion: &bvh::Motion, kind: StyleKind, fps: f64) -> Result<Self, String> {
        let body = BodyJoints::find(&motion.skeleton)?;
        let raw = style_values(motion, &[kind], &body);
        let (lo, hi) = raw
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let span = hi - lo;
        let values = raw
            .iter()
            .map(|v| if span > 1e-12 { (v - lo) / span } else { 0.5 })
            .collect();
        if !(fps.is_finite() && fps > 0.0) {
            return Err(format!(
                "output rate {fps} is not a positive number of frames per second"
            ));
        }
        Ok(StyleTrajectory {
            values,
            step: 1.0 / (motion.frame_time * fps),
        })
    }

    /// Parses a source name `style:FILE.bvh:KIND`, with FILE relative to `base`.
    pub fn from_spec(spec: &str, base: &Path, fps: f64) -> Result<Self, InputError> {
        let bad = |what: String| InputError::value("source", format!("`{spec}`: {what}"));
        let rest = spec
            .strip_prefix("style:")
            .ok_or_else(|| bad("a style trajectory is named style:FILE.bvh:KIND".into()))?;
        let (file, kind) = rest
            .rsplit_once(':')
            .ok_or_else(|| bad("missing :KIND (height, reach, stride or speed)".into()))?;
        let kind = StyleKind::parse(kind)
            .ok_or_else(|| bad(format!("`{kind}` is not height, reach, stride or speed")))?;
        let path = base.join(file);
        let motion = bvh::load(&path)?;
        StyleTrajectory::new(&motion, kind, fps).map_err(|e| InputError::file(&path, e))
    }

    /// The normalised value at capture frame position `f` (fractional), ping-ponged.
    fn at(&self, f: f64) -> f64 {
        let last = (self.values.len() - 1) as f64;
        if last <= 0.0 {
            return self.values[0];
        }
        let period = 2.0 * last;
        let mut p = f % period;
        if p > last {
            p = period - p;
        }
        let i = (p.floor() as usize).min(self.values.len() - 2);
        let t = p - i as f64;
        self.values[i] * (1.0 - t) + self.values[i + 1] * t
    }
}

impl MotionSource for StyleTrajectory {
    fn sample(&mut self, n: u64) -> f64 {
        self.at(n as f64 * self.step)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plays_forward_then_backward_between_zero_and_one() {
        let mut t = StyleTrajectory {
            values: vec![0.0, 0.5, 1.0],
            step: 0.5,
        };
        let v: Vec<f64> = (0..10).map(|n| t.sample(n)).collect();
        assert_eq!(v, [0.0, 0.25, 0.5, 0.75, 1.0, 0.75, 0.5, 0.25, 0.0, 0.25]);
    }
}
