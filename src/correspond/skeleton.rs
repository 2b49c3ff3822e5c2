use glam::Vec2;

use crate::shape::{Anchor, Component};

use super::AnchorPair;
use super::geometry::{nearest_on_contours, nearest_on_segment, ray_hits};

/// Which of the two key poses a skeleton value belongs to (for error messages).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pose {
    /// The first pose (the source of the anchors).
    A,
    /// The second pose.
    B,
}

impl std::fmt::Display for Pose {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Pose::A => "pose A",
            Pose::B => "pose B",
        })
    }
}

/// A named joint and where it is in each of the two poses (picture pixels).
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// The joint's name, as the scene file spells it.
    pub name: String,
    /// Position in pose A.
    pub pose_a: Vec2,
    /// Position in pose B.
    pub pose_b: Vec2,
}

/// A bone as the scene file states it: two joint names and, optionally, the component that
/// hangs on it.
#[derive(Clone, Debug, PartialEq)]
pub struct BoneSpec {
    /// Name of the joint at the bone's start.
    pub from: String,
    /// Name of the joint at the bone's end.
    pub to: String,
    /// Index of the component (in [`crate::shape::extract_components`] order) that hangs on
    /// this bone; `None` for a bone no component names.
    pub component: Option<usize>,
}

/// A validated bone: the indices of its two joints and its component.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Bone {
    /// Joint indices (start, end) into [`Skeleton2d::joints`].
    pub joints: [usize; 2],
    /// The component that hangs on the bone, if any.
    pub component: Option<usize>,
}

/// Why a skeleton cannot be used; messages name the joint or bone.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SkeletonError {
    /// The skeleton has no bone, so nothing can be projected.
    #[error("the skeleton has no bones")]
    NoBones,
    /// Two joints share a name, so bones naming it are ambiguous.
    #[error("joint `{0}` is defined twice")]
    DuplicateJoint(String),
    /// A joint coordinate is NaN or infinite.
    #[error("joint `{joint}` has a non-finite position in {pose} ({x}, {y})")]
    NonFiniteJoint {
        /// The joint.
        joint: String,
        /// The pose it is wrong in.
        pose: Pose,
        /// The x coordinate given.
        x: f32,
        /// The y coordinate given.
        y: f32,
    },
    /// A bone names a joint that does not exist.
    #[error("bone {bone} (`{from}` -> `{to}`) names joint `{missing}`, which is not defined")]
    MissingJoint {
        /// The bone's index in the order given.
        bone: usize,
        /// Its start joint's name.
        from: String,
        /// Its end joint's name.
        to: String,
        /// The name that is not a joint.
        missing: String,
    },
    /// A bone's two joints coincide, so it has no direction to project on.
    #[error("bone {bone} (`{from}` -> `{to}`) has zero length in {pose}")]
    ZeroLengthBone {
        /// The bone's index in the order given.
        bone: usize,
        /// Its start joint's name.
        from: String,
        /// Its end joint's name.
        to: String,
        /// The pose where both joints are at the same place.
        pose: Pose,
    },
}

/// A 2D skeleton seen in two poses: named joints, bones between them, and which component
/// hangs on which bone. Drives the paper's correspondences (section 4.2).
#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton2d {
    joints: Vec<Joint>,
    bones: Vec<Bone>,
}

impl Skeleton2d {
    /// Validates joints and bones: finite coordinates, unique joint names, bones naming
    /// existing joints, no zero-length bone in either pose.
    pub fn new(joints: Vec<Joint>, bones: &[BoneSpec]) -> Result<Self, SkeletonError> {
        if bones.is_empty() {
            return Err(SkeletonError::NoBones);
        }
        for (i, j) in joints.iter().enumerate() {
            if joints[..i].iter().any(|k| k.name == j.name) {
                return Err(SkeletonError::DuplicateJoint(j.name.clone()));
            }
            for (pose, p) in [(Pose::A, j.pose_a), (Pose::B, j.pose_b)] {
                if !p.is_finite() {
                    return Err(SkeletonError::NonFiniteJoint {
                        joint: j.name.clone(),
                        pose,
                        x: p.x,
                        y: p.y,
                    });
                }
            }
        }
        let find = |bone: usize, spec: &BoneSpec, name: &str| {
            joints
                .iter()
                .position(|j| j.name == name)
                .ok_or_else(|| SkeletonError::MissingJoint {
                    bone,
                    from: spec.from.clone(),
                    to: spec.to.clone(),
                    missing: name.to_string(),
                })
        };
        let mut out = Vec::with_capacity(bones.len());
        for (i, spec) in bones.iter().enumerate() {
            let ends = [find(i, spec, &spec.from)?, find(i, spec, &spec.to)?];
            for pose in [Pose::A, Pose::B] {
                let at = |k: usize| match pose {
                    Pose::A => joints[k].pose_a,
                    Pose::B => joints[k].pose_b,
                };
                if at(ends[0]).distance(at(ends[1])) < 1e-3 {
                    return Err(SkeletonError::ZeroLengthBone {
                        bone: i,
                        from: spec.from.clone(),
                        to: spec.to.clone(),
                        pose,
                    });
                }
            }
            out.push(Bone {
                joints: ends,
                component: spec.component,
            });
        }
        Ok(Skeleton2d { joints, bones: out })
    }

    /// The joints, in the order given.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// The bones, in the order given.
    pub fn bones(&self) -> &[Bone] {
        &self.bones
    }

    /// The bones a component's anchors project on: those it hangs on, or every bone when
    /// it hangs on none.
    fn bones_of(&self, component: usize) -> Vec<&Bone> {
        let own: Vec<&Bone> = self
            .bones
            .iter()
            .filter(|b| b.component == Some(component))
            .collect();
        if own.is_empty() {
            self.bones.iter().collect()
        } else {
            own
        }
    }

    fn ends(&self, bone: &Bone, pose: Pose) -> (Vec2, Vec2) {
        let at = |k: usize| match pose {
            Pose::A => self.joints[k].pose_a,
            Pose::B => self.joints[k].pose_b,
        };
        (at(bone.joints[0]), at(bone.joints[1]))
    }
}

/// Skeleton-driven correspondences (paper section 4.2): one pair per anchor of A, in order.
///
/// Each anchor projects on the nearest bone of its component in pose A (ratio `t` along the
/// bone, on the extended line when it lies beyond a joint, and a side). The same ratio on
/// the bone in pose B gives a foot point; the normal there, on the same side, is cast as a
/// ray against B's outline, and the crossing whose distance from the bone is closest to the
/// anchor's own distance wins (limbs keep their thickness). With no crossing (the skeleton
/// and the outline disagree) the anchor is carried rigidly with its bone and snapped to the
/// nearest point of B's outline.
pub fn skeleton_correspond(
    skeleton: &Skeleton2d,
    component: usize,
    anchors: &[Anchor],
    b: &Component,
) -> Vec<AnchorPair> {
    let bones = skeleton.bones_of(component);
    let mut hits = Vec::new();
    anchors
        .iter()
        .enumerate()
        .map(|(k, anchor)| {
            let u = anchor.position;
            let bone = bones
                .iter()
                .min_by(|x, y| {
                    let dist = |bone: &Bone| {
                        let (j1, j2) = skeleton.ends(bone, Pose::A);
                        nearest_on_segment(j1, j2, u).distance_squared(u)
                    };
                    dist(x).total_cmp(&dist(y))
                })
                .expect("a validated skeleton has bones");
            let (j1, j2) = skeleton.ends(bone, Pose::A);
            let d = j2 - j1;
            let t = (u - j1).dot(d) / d.length_squared();
            let offset = u - (j1 + t * d);
            let across = d.perp_dot(offset);
            let side = if across.abs() > 1e-6 {
                across.signum()
            } else {
                d.perp_dot(anchor.normal).signum()
            };
            let distance = offset.length();

            let (k1, k2) = skeleton.ends(bone, Pose::B);
            let d2 = k2 - k1;
            let foot = k1 + t * d2;
            let normal = side * d2.perp().normalize();
            ray_hits(&b.contours, foot, normal, &mut hits);
            let target = match hits
                .iter()
                .min_by(|x, y| (*x - distance).abs().total_cmp(&(*y - distance).abs()))
            {
                Some(&h) => foot + h * normal,
                None => nearest_on_contours(&b.contours, foot + distance * normal),
            };
            AnchorPair {
                anchor: k,
                a: u,
                b: target,
            }
        })
        .collect()
}
