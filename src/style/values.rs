//! Style values with a physical meaning, computed from each frame's joint positions: the
//! supervision of the PGMM (paper B, section III-A). Names in, one value per frame out.
//!
//! Joints are found by role (head, chest, feet, wrists) from a list of names, so both shared
//! skeletons (CMU's 31 joints and the boxer's 21) work without configuration.

use std::fmt;

use super::bvh::{Motion, Skeleton};
use super::fk::{Figure, Pose};

/// One style dimension.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StyleKind {
    /// Head above the lower foot (vertical), in file units: crouching lowers it.
    Height,
    /// The farther wrist's horizontal distance from the chest, in file units: a punch.
    Reach,
    /// Distance between the feet, in file units.
    Stride,
    /// The root's horizontal speed, in file units per second.
    Speed,
}

impl StyleKind {
    /// All kinds, in the order `--style` lists them in help.
    pub const ALL: [StyleKind; 4] = [
        StyleKind::Height,
        StyleKind::Reach,
        StyleKind::Stride,
        StyleKind::Speed,
    ];

    /// The kind called `name` (`height`, `reach`, `stride`, `speed`).
    pub fn parse(name: &str) -> Option<Self> {
        StyleKind::ALL
            .into_iter()
            .find(|k| k.name().eq_ignore_ascii_case(name.trim()))
    }

    /// The unit its values are in: a BVH file's own length unit (the format does not say
    /// which; the boxer's take looks like centimetres), per second for a speed.
    pub fn unit(self) -> &'static str {
        match self {
            StyleKind::Speed => "file units/s",
            _ => "file units",
        }
    }

    /// The name used on the command line and in model files.
    pub fn name(self) -> &'static str {
        match self {
            StyleKind::Height => "height",
            StyleKind::Reach => "reach",
            StyleKind::Stride => "stride",
            StyleKind::Speed => "speed",
        }
    }
}

impl fmt::Display for StyleKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The joints style values are measured on, found by name in a skeleton.
#[derive(Clone, Copy, Debug)]
pub struct BodyJoints {
    /// The head joint.
    pub head: usize,
    /// The chest (upper spine) joint.
    pub chest: usize,
    /// Left and right foot (ankle) joints.
    pub feet: [usize; 2],
    /// Left and right wrist joints.
    pub wrists: [usize; 2],
}

const HEAD: &[&str] = &["Head"];
const CHEST: &[&str] = &["Chest", "Spine1", "Spine2", "UpperChest", "Chest2", "Spine"];
const LEFT_FOOT: &[&str] = &["LeftAnkle", "LeftFoot", "lFoot", "L_Ankle"];
const RIGHT_FOOT: &[&str] = &["RightAnkle", "RightFoot", "rFoot", "R_Ankle"];
const LEFT_WRIST: &[&str] = &["LeftWrist", "LeftHand", "lHand", "L_Wrist"];
const RIGHT_WRIST: &[&str] = &["RightWrist", "RightHand", "rHand", "R_Wrist"];

impl BodyJoints {
    /// Finds the joints by name; the error names the role that has no joint.
    pub fn find(skeleton: &Skeleton) -> Result<Self, String> {
        let find = |role: &str, names: &[&str]| {
            names
                .iter()
                .find_map(|n| skeleton.find(n))
                .ok_or_else(|| format!("no {role} joint (looked for {})", names.join(", ")))
        };
        Ok(BodyJoints {
            head: find("head", HEAD)?,
            chest: find("chest", CHEST)?,
            feet: [
                find("left foot", LEFT_FOOT)?,
                find("right foot", RIGHT_FOOT)?,
            ],
            wrists: [
                find("left wrist", LEFT_WRIST)?,
                find("right wrist", RIGHT_WRIST)?,
            ],
        })
    }
}

/// Style values of every frame, frame-major (`frames * kinds.len()`).
pub fn style_values(motion: &Motion, kinds: &[StyleKind], body: &BodyJoints) -> Vec<f64> {
    let skeleton = &motion.skeleton;
    let frames = motion.frame_count();
    let mut figure = Figure::new(skeleton);
    let mut pose = Pose::rest(skeleton);
    let mut roots = Vec::with_capacity(frames);
    let mut out = vec![0.0; frames * kinds.len()];
    for n in 0..frames {
        pose.set_frame(skeleton, motion.frame(n));
        figure.solve(skeleton, &pose);
        roots.push(figure.joints[0]);
        let row = &mut out[n * kinds.len()..(n + 1) * kinds.len()];
        for (v, kind) in row.iter_mut().zip(kinds) {
            *v = static_value(*kind, &figure.joints, body);
        }
    }
    if let Some(k) = kinds.iter().position(|&k| k == StyleKind::Speed) {
        let dt = motion.frame_time;
        for n in 0..frames {
            let (a, b) = (n.saturating_sub(1), (n + 1).min(frames - 1));
            let d = roots[b] - roots[a];
            let span = (b - a).max(1) as f64 * dt;
            out[n * kinds.len() + k] = d.x.hypot(d.z) / span;
        }
    }
    out
}

/// A style value that depends on one frame only (speed, which needs neighbours, gives 0).
pub fn static_value(kind: StyleKind, joints: &[nalgebra::Vector3<f64>], body: &BodyJoints) -> f64 {
    match kind {
        StyleKind::Height => {
            let foot = joints[body.feet[0]].y.min(joints[body.feet[1]].y);
            joints[body.head].y - foot
        }
        StyleKind::Reach => {
            let c = joints[body.chest];
            body.wrists
                .iter()
                .map(|&w| (joints[w].x - c.x).hypot(joints[w].z - c.z))
                .fold(0.0, f64::max)
        }
        StyleKind::Stride => (joints[body.feet[0]] - joints[body.feet[1]]).norm(),
        StyleKind::Speed => 0.0,
    }
}
