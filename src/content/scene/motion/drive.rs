//! Trajectory sources driving a character: a layer's phase or the character's position.
//!
//! A scene's `path` table and a retarget table naming a character's `layer` or `to` give a
//! source ([`RetargetSource`]: a pendulum, a CSV column, a `barma:NAME` series, a style
//! trajectory). Here it is resolved against the scene (the CSV read, the series loaded from
//! the model file, the BVH's style values computed, on the watcher thread) into a [`Drive`]:
//! the source's motion and the range of its values, which playback maps onto 0..1 (pose A
//! to pose B for a layer, the path's start to its end for a position; for a layer of a
//! key-pose sequence onto its whole cycle, 0..n-1 there and back or 0..n round). Values
//! past the range are clamped to the drive's `clamp`.

use std::path::Path;
use std::sync::Arc;

use glam::Vec2;

use crate::error::InputError;
use crate::motion::MotionSource;
use crate::style::{bvh, source::StyleTrajectory, values::StyleKind};
use crate::trajectory::{
    FADE_FRAMES, RetargetSource, SwaySettings, block_seed, load_series, read_csv_column,
};

use super::model::{Motion, Rates};

/// A source driving one value of a character, its values mapped from `range` onto
/// 0..`span`.
#[derive(Clone, Debug, PartialEq)]
pub struct Drive {
    /// The source: a pendulum ([`Motion::Sway`]), a looped series ([`Motion::Series`]: a
    /// CSV column or a style trajectory) or a forecast ([`Motion::Forecast`]).
    pub motion: Motion,
    /// The source's values at 0 and at 1 (a pendulum's -amplitude and +amplitude, a
    /// series' smallest and largest value).
    pub range: [f64; 2],
    /// The mapped value is clamped to this (a layer's `[-overshoot, 1 + overshoot]`).
    pub clamp: [f64; 2],
    /// What the range's end maps to: 1 (pose B, a path's far end), or a key-pose
    /// sequence's positions per cycle (see [`crate::render::PoseSequence`]).
    pub span: f64,
    /// `Some(k)`: the source's randomness (gusts, innovations) is seeded by the playback
    /// seed and stream `k`, so `--seed` re-rolls it; `None`: by the seed the motion carries.
    pub seed_stream: Option<u64>,
}

/// How far past either end of its path a character may be driven (a wind-driven pendulum
/// swings past its amplitude now and then): a quarter of the path.
pub const PATH_CLAMP: [f64; 2] = [-0.25, 1.25];

/// A character's position following a [`Drive`]: the canvas offset is `to` times the
/// drive's value (0 where the scene puts it, 1 at the far end).
#[derive(Clone, Debug, PartialEq)]
pub struct PathMotion {
    /// The value along the path.
    pub drive: Drive,
    /// Canvas pixels from the character's place to the far end.
    pub to: Vec2,
}

impl Drive {
    /// A fresh source of the mapped value at `rates` under the playback `seed`.
    pub fn source(&self, rates: Rates, seed: u64) -> Option<Box<dyn MotionSource>> {
        let motion = match self.seed_stream {
            Some(stream) => self.motion.with_seed(block_seed(seed, stream)),
            None => self.motion.clone(),
        };
        let inner = motion.source(rates)?;
        Some(Box::new(Normalised {
            inner,
            low: self.range[0],
            span: self.range[1] - self.range[0],
            out: self.span,
            clamp: self.clamp,
        }))
    }
}

/// A source's values mapped from `[low, low + span]` onto 0..`out` and clamped (a constant
/// source sits half way).
struct Normalised {
    inner: Box<dyn MotionSource>,
    low: f64,
    span: f64,
    out: f64,
    clamp: [f64; 2],
}

impl MotionSource for Normalised {
    fn sample(&mut self, n: u64) -> f64 {
        let v = self.inner.sample(n);
        let u = if self.span.abs() > 1e-12 {
            (v - self.low) / self.span
        } else {
            0.5
        };
        (u * self.out).clamp(self.clamp[0], self.clamp[1])
    }
}

/// Where a drive is written, for its errors: the file and the table key (`actor[3].path`,
/// `wave`) whose `source` it is.
pub struct DriveOrigin<'a> {
    /// The scene or retarget file.
    pub file: &'a Path,
    /// The table's key.
    pub key: &'a str,
    /// The scene's model file (`barma:NAME` series).
    pub model_file: &'a Path,
    /// The scene's frame rate (of CSV rows and fitted series).
    pub scene_fps: u32,
}

impl DriveOrigin<'_> {
    fn error(&self, e: impl std::fmt::Display) -> InputError {
        InputError::key(self.file, format!("{}.source", self.key), e.to_string())
    }

    /// Resolves `source` (randomness seeded by `seed`) into a [`Drive`] onto 0..1, clamped
    /// to `clamp`.
    /// Reads the CSV, the model file's series or the BVH; every error names the file and
    /// the key `KEY.source`, and the CSV's or BVH's own problem.
    pub fn resolve(
        &self,
        source: &RetargetSource,
        seed: u64,
        seed_stream: Option<u64>,
        clamp: [f64; 2],
    ) -> Result<Drive, InputError> {
        let (motion, range) = match source {
            RetargetSource::Pendulum(settings) => {
                let a = settings.amplitude_rad;
                let motion = Motion::Sway(SwaySettings {
                    fps: self.scene_fps as f64,
                    seed,
                    ..*settings
                });
                (motion, [-a, a])
            }
            RetargetSource::Csv { path, column } => {
                let values = read_csv_column(path, column).map_err(|e| self.error(e))?;
                let range = value_range(&values);
                (Motion::Series(values.into()), range)
            }
            RetargetSource::Barma { name, noise } => {
                let stored = load_series(self.model_file, name).map_err(|e| self.error(e))?;
                let motion = Motion::Forecast {
                    noise_scale: noise * stored.model.innovation_scale,
                    model: Arc::new(stored.model.clone()),
                    history: Arc::new(stored.history.clone()),
                    seed,
                };
                (motion, stored.model.range)
            }
            RetargetSource::Style { bvh: file, kind } => {
                let kind = StyleKind::parse(kind).ok_or_else(|| {
                    self.error(format!(
                        "`{kind}` is not a style value (height, reach, stride or speed)"
                    ))
                })?;
                let capture = bvh::load(file).map_err(|e| self.error(e))?;
                let style = StyleTrajectory::new(&capture, kind, self.scene_fps as f64)
                    .map_err(|e| self.error(InputError::file(file, e)))?;
                (Motion::Series(style_loop(style)), [0.0, 1.0])
            }
        };
        Ok(Drive {
            motion,
            range,
            clamp,
            span: 1.0,
            seed_stream,
        })
    }
}

/// A style trajectory as a looped series at its output rate: one forward-and-back period
/// and its first [`FADE_FRAMES`] again, so the loop's seam cross-fade blends equal values.
fn style_loop(mut style: StyleTrajectory) -> Arc<[f64]> {
    let period = style.period_frames();
    let extra = FADE_FRAMES.min(period / 3);
    (0..period + extra).map(|n| style.sample(n)).collect()
}

/// The smallest and largest of `values`.
fn value_range(values: &[f64]) -> [f64; 2] {
    values
        .iter()
        .fold([f64::INFINITY, f64::NEG_INFINITY], |[lo, hi], &v| {
            [lo.min(v), hi.max(v)]
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_drive_maps_its_range_onto_0_to_1_and_clamps() {
        let values: Arc<[f64]> = (0..120).map(|k| 10.0 + (k % 60) as f64).collect();
        let drive = Drive {
            motion: Motion::Series(values),
            range: [10.0, 69.0],
            clamp: [-0.05, 1.05],
            span: 1.0,
            seed_stream: None,
        };
        let rates = Rates {
            scene: 30,
            play: 30,
        };
        let mut s = drive.source(rates, 0).unwrap();
        assert_eq!(s.sample(0), 0.0);
        assert_eq!(s.sample(59), 1.0);
        assert!((s.sample(30) - 30.0 / 59.0).abs() < 1e-12);
        let wide = Drive {
            range: [20.0, 30.0],
            ..drive.clone()
        };
        let mut w = wide.source(rates, 0).unwrap();
        assert_eq!(w.sample(0), -0.05);
        assert_eq!(w.sample(59), 1.05);
        let flat = Drive {
            range: [3.0, 3.0],
            ..drive.clone()
        };
        assert_eq!(flat.source(rates, 0).unwrap().sample(5), 0.5);
        // A layer of a walk of eight poses round: the range spans the cycle.
        let walk = Drive {
            span: 8.0,
            clamp: [f64::NEG_INFINITY, f64::INFINITY],
            ..wide.clone()
        };
        let mut k = walk.source(rates, 0).unwrap();
        assert_eq!(k.sample(10), 0.0);
        assert_eq!(k.sample(15), 4.0);
        assert_eq!(k.sample(20), 8.0);
        assert_eq!(k.sample(25), 12.0, "round again, unclamped");
        assert_eq!(value_range(&[2.0, -1.0, 5.0]), [-1.0, 5.0]);
    }
}
