//! Forward kinematics: a [`Pose`] (local joint rotations and translations) becomes world
//! joint positions. Frames of a BVH file become poses through [`Pose::from_frame`]; poses
//! synthesised from style values come from the feature decoder.

use nalgebra::{UnitQuaternion, Vector3};

use super::bvh::{Channel, Skeleton};

/// Local transforms of every joint: rotation relative to the parent and translation from it.
#[derive(Clone, Debug, PartialEq)]
pub struct Pose {
    /// Each joint's rotation relative to its parent (the root's is relative to the world).
    pub rotations: Vec<UnitQuaternion<f64>>,
    /// Each joint's translation from its parent (offset plus any position channels); the
    /// root's is its world position.
    pub translations: Vec<Vector3<f64>>,
}

impl Pose {
    /// The rest pose: no rotations, offsets only.
    pub fn rest(skeleton: &Skeleton) -> Self {
        Pose {
            rotations: vec![UnitQuaternion::identity(); skeleton.joints.len()],
            translations: skeleton.joints.iter().map(|j| j.offset).collect(),
        }
    }

    /// The pose of one frame's channel values (`frame.len() == skeleton.values_per_frame`).
    pub fn from_frame(skeleton: &Skeleton, frame: &[f64]) -> Self {
        let mut pose = Pose::rest(skeleton);
        pose.set_frame(skeleton, frame);
        pose
    }

    /// Overwrites this pose with one frame's channel values, allocating nothing.
    pub fn set_frame(&mut self, skeleton: &Skeleton, frame: &[f64]) {
        for (j, joint) in skeleton.joints.iter().enumerate() {
            let mut q = UnitQuaternion::identity();
            let mut t = joint.offset;
            for (c, &value) in joint.channels.iter().zip(&frame[joint.first_value..]) {
                match *c {
                    Channel::Rotation(axis) => {
                        q *= UnitQuaternion::from_scaled_axis(axis.unit() * value.to_radians());
                    }
                    Channel::Position(axis) => t += axis.unit() * value,
                }
            }
            self.rotations[j] = q;
            self.translations[j] = t;
        }
    }
}

/// World-space joint positions and bone tips (End Sites) of a solved pose, with buffers
/// reused from frame to frame.
#[derive(Clone, Debug)]
pub struct Figure {
    /// World rotation of each joint.
    pub world_rotations: Vec<UnitQuaternion<f64>>,
    /// World position of each joint.
    pub joints: Vec<Vector3<f64>>,
    /// World position of each End Site, in skeleton order, with the joint it hangs from.
    pub tips: Vec<(usize, Vector3<f64>)>,
}

impl Figure {
    /// Buffers sized for `skeleton`.
    pub fn new(skeleton: &Skeleton) -> Self {
        let n = skeleton.joints.len();
        let tips = skeleton
            .joints
            .iter()
            .enumerate()
            .flat_map(|(j, joint)| joint.end_sites.iter().map(move |_| (j, Vector3::zeros())))
            .collect();
        Figure {
            world_rotations: vec![UnitQuaternion::identity(); n],
            joints: vec![Vector3::zeros(); n],
            tips,
        }
    }

    /// Solves `pose` into world positions, allocating nothing.
    pub fn solve(&mut self, skeleton: &Skeleton, pose: &Pose) {
        for (j, joint) in skeleton.joints.iter().enumerate() {
            match joint.parent {
                None => {
                    self.world_rotations[j] = pose.rotations[j];
                    self.joints[j] = pose.translations[j];
                }
                Some(p) => {
                    self.world_rotations[j] = self.world_rotations[p] * pose.rotations[j];
                    self.joints[j] =
                        self.joints[p] + self.world_rotations[p] * pose.translations[j];
                }
            }
        }
        let mut k = 0;
        for (j, joint) in skeleton.joints.iter().enumerate() {
            for o in &joint.end_sites {
                self.tips[k] = (j, self.joints[j] + self.world_rotations[j] * o);
                k += 1;
            }
        }
    }
}
