//! Correspondence stage: which point of pose B each anchor of pose A becomes.
//!
//! In: pose A's [`Anchor`](crate::shape::Anchor)s on one component and pose B's matching
//! [`Component`](crate::shape::Component) (from [`crate::shape`]). Out: [`AnchorPair`]s
//! ordered along A, the data the displacement regression fits.
//!
//! Two ways, as in the paper and the issue:
//! - [`skeleton_correspond`] (paper section 4.2), when the scene gives a [`Skeleton2d`]:
//!   project each anchor on its bone, take the same ratio on the bone in pose B and cast
//!   the bone's normal against B's outline on the same side.
//! - [`auto_correspond`], the default without a skeleton: a cyclic dynamic-programming
//!   alignment of the arc-length-resampled outlines after removing the global similarity
//!   (Procrustes), scoring turning angles at three scales plus aligned position, with capped
//!   per-point costs so parts that appear, vanish or hide behind others are skipped rather
//!   than dragged across the body.

mod align;
mod auto;
mod descriptor;
mod excess;
mod geometry;
mod similarity;
mod skeleton;

#[cfg(test)]
mod tests;

use glam::Vec2;

pub use align::AlignOptions;
pub use auto::{MAX_ALIGN_SAMPLES, auto_correspond};
pub use skeleton::{Bone, BoneSpec, Joint, Pose, Skeleton2d, SkeletonError, skeleton_correspond};

/// One correspondence: anchor `anchor` of pose A, at `a`, moves to `b` in pose B.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnchorPair {
    /// Index of the anchor in the slice handed to the correspondence function.
    pub anchor: usize,
    /// The anchor's position in pose A.
    pub a: Vec2,
    /// The corresponding point on pose B's outline.
    pub b: Vec2,
}

impl AnchorPair {
    /// The point at phase `s` on the straight path from `a` (s = 0) to `b` (s = 1).
    pub fn at(&self, s: f32) -> Vec2 {
        self.a + s * (self.b - self.a)
    }
}
