//! Per-bone rigid key-motions: a skeleton's joints at any phase by forward kinematics, and
//! each bone's similarity from pose A to that phase (DESIGN 4.3).
//!
//! Every bone turns by the fraction `s` of its rotation from pose A to pose B and scales its
//! length by `scale^s`; a root joint (one that ends no bone) moves in a straight line. A
//! child joint is placed from its parent, so two bones that share a joint put it at the same
//! place at every phase: components hanging on neighbouring bones stay stitched. Interpolating
//! each bone's rotation about its own centre instead would pull a joint apart mid-way.

use nalgebra::{Point2, Rotation2, Vector2};

use crate::regress::RegressError;

/// A skeleton seen in pose A and pose B (actor coordinates), ready to be moved to any phase.
#[derive(Debug, Clone, PartialEq)]
pub struct SkeletonMotion {
    /// `joints[j] = [in pose A, in pose B]`.
    joints: Vec<[Point2<f64>; 2]>,
    /// Bones as `[parent joint, child joint]`.
    bones: Vec<[usize; 2]>,
    /// Joint indices, parents before children.
    order: Vec<usize>,
    /// For each joint, the bone that ends at it (`None` for a root).
    incoming: Vec<Option<usize>>,
    /// Each bone's rotation from pose A to pose B, radians in `(-pi, pi]`.
    angles: Vec<f64>,
    /// Each bone's length ratio B / A.
    scales: Vec<f64>,
}

/// Where one bone's points go at one phase: `u -> origin + rotation * scale * (u - from)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoneTransform {
    from: Point2<f64>,
    origin: Point2<f64>,
    rotation: Rotation2<f64>,
    scale: f64,
}

impl BoneTransform {
    /// The image of `u`.
    pub fn apply(&self, u: &Point2<f64>) -> Point2<f64> {
        self.origin + self.rotation * (u - self.from) * self.scale
    }
}

fn bad(what: String) -> RegressError {
    RegressError::Shape(format!("skeleton: {what}"))
}

impl SkeletonMotion {
    /// A skeleton from joint positions in both poses and bones `[from, to]` (indices into
    /// `joints`). Errors on non-finite joints, bones naming missing joints, bones of zero
    /// length, a joint that ends two bones, and cycles.
    pub fn new(
        joints: Vec<[Point2<f64>; 2]>,
        bones: Vec<[usize; 2]>,
    ) -> Result<Self, RegressError> {
        if let Some(j) = joints
            .iter()
            .position(|p| p.iter().any(|q| !(q.x.is_finite() && q.y.is_finite())))
        {
            return Err(bad(format!("joint {j} has a non-finite position")));
        }
        let mut incoming = vec![None; joints.len()];
        let (mut angles, mut scales) = (Vec::new(), Vec::new());
        for (b, &[from, to]) in bones.iter().enumerate() {
            if from >= joints.len() || to >= joints.len() || from == to {
                return Err(bad(format!("bone {b} joins joints {from} and {to}")));
            }
            if incoming[to].replace(b).is_some() {
                return Err(bad(format!(
                    "joint {to} ends two bones; bones must form a tree (list each bone parent first)"
                )));
            }
            let va = joints[to][0] - joints[from][0];
            let vb = joints[to][1] - joints[from][1];
            if va.norm() < 1e-6 || vb.norm() < 1e-6 {
                return Err(bad(format!("bone {b} has zero length")));
            }
            angles.push((va.x * vb.y - va.y * vb.x).atan2(va.dot(&vb)));
            scales.push(vb.norm() / va.norm());
        }
        let mut order: Vec<usize> = (0..joints.len())
            .filter(|&j| incoming[j].is_none())
            .collect();
        let mut next = 0;
        while next < order.len() {
            let parent = order[next];
            order.extend(bones.iter().filter(|b| b[0] == parent).map(|b| b[1]));
            next += 1;
        }
        if order.len() != joints.len() {
            return Err(bad("the bones form a cycle".into()));
        }
        Ok(SkeletonMotion {
            joints,
            bones,
            order,
            incoming,
            angles,
            scales,
        })
    }

    /// Number of bones.
    pub fn bone_count(&self) -> usize {
        self.bones.len()
    }

    /// Every joint at phase `s` (0 is pose A, 1 is pose B, exactly).
    pub fn joints_at(&self, s: f64) -> Vec<Point2<f64>> {
        let mut at = vec![Point2::origin(); self.joints.len()];
        for &j in &self.order {
            at[j] = match self.incoming[j] {
                None => self.joints[j][0] + (self.joints[j][1] - self.joints[j][0]) * s,
                Some(b) => {
                    let parent = self.bones[b][0];
                    let rest: Vector2<f64> = self.joints[j][0] - self.joints[parent][0];
                    at[parent] + Rotation2::new(self.angles[b] * s) * rest * self.scales[b].powf(s)
                }
            };
        }
        at
    }

    /// Where bone `bone`'s points go at phase `s`: its parent joint to the parent's place at
    /// `s`, turned and scaled by the fraction `s` of the bone's own motion.
    pub fn bone_at(&self, bone: usize, s: f64) -> BoneTransform {
        let parent = self.bones[bone][0];
        BoneTransform {
            from: self.joints[parent][0],
            origin: self.joints_at(s)[parent],
            rotation: Rotation2::new(self.angles[bone] * s),
            scale: self.scales[bone].powf(s),
        }
    }

    /// Bone `bone`'s two joints in pose A.
    pub fn bone_joints_a(&self, bone: usize) -> [Point2<f64>; 2] {
        self.bones[bone].map(|j| self.joints[j][0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm() -> SkeletonMotion {
        // Shoulder fixed at the origin, elbow at (40, 0), wrist at (70, 0) in pose A; in pose B
        // the upper arm points down and the forearm back up-left.
        let p = Point2::new;
        SkeletonMotion::new(
            vec![
                [p(0.0, 0.0), p(0.0, 0.0)],
                [p(40.0, 0.0), p(0.0, 40.0)],
                [p(70.0, 0.0), p(-30.0, 40.0)],
            ],
            vec![[0, 1], [1, 2]],
        )
        .unwrap()
    }

    #[test]
    fn ends_are_the_two_poses_and_bones_keep_their_length() {
        let arm = arm();
        for (s, pose) in [(0.0, 0), (1.0, 1)] {
            let at = arm.joints_at(s);
            for (j, joint) in arm.joints.iter().enumerate() {
                assert!((at[j] - joint[pose]).norm() < 1e-9);
            }
        }
        for k in 1..=10 {
            let at = arm.joints_at(k as f64 / 11.0);
            assert!(((at[1] - at[0]).norm() - 40.0).abs() < 1e-9);
            assert!(((at[2] - at[1]).norm() - 30.0).abs() < 1e-9);
        }
    }

    #[test]
    fn neighbouring_bones_agree_on_their_shared_joint() {
        let arm = arm();
        let elbow = arm.joints[1][0];
        for k in 0..=11 {
            let s = k as f64 / 11.0;
            let upper = arm.bone_at(0, s).apply(&elbow);
            let fore = arm.bone_at(1, s).apply(&elbow);
            assert!((upper - fore).norm() < 1e-9, "s = {s}");
            assert!((upper - arm.joints_at(s)[1]).norm() < 1e-9);
        }
    }

    #[test]
    fn bad_skeletons_are_errors() {
        let p = Point2::new;
        let joints = vec![[p(0.0, 0.0), p(0.0, 0.0)], [p(1.0, 0.0), p(1.0, 0.0)]];
        assert!(SkeletonMotion::new(joints.clone(), vec![[0, 1], [1, 0]]).is_err());
        assert!(SkeletonMotion::new(joints.clone(), vec![[0, 2]]).is_err());
        assert!(SkeletonMotion::new(vec![[p(0.0, 0.0), p(0.0, 0.0)]; 2], vec![[0, 1]]).is_err());
        let nan = vec![[p(0.0, f64::NAN), p(0.0, 0.0)], [p(1.0, 0.0), p(1.0, 0.0)]];
        assert!(SkeletonMotion::new(nan, vec![[0, 1]]).is_err());
    }
}
