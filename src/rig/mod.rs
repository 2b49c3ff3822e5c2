//! A character's rig read from its two drawings: named joints and bones found in each pose,
//! matched between the poses by name so every limb keeps its identity, and every pixel
//! bound to one bone.
//!
//! [`find`] reads a biped from each drawing's morphological skeleton. The two legs (and
//! arms) are told apart by depth: the limb whose outline is drawn over the other is the
//! near one, in both poses ([`bind`]), so a leg that swings from front to back between the
//! poses stays the same leg and the two pass each other. Where a pose shows no occlusion
//! line to tell them by, the limbs are paired by the least motion instead. Each bone
//! becomes a part with its own label colour and layer, drawn back to front (far limbs,
//! trunk, head, near limbs), and hangs on its bone of the found skeleton, so the rigid
//! key-motions turn it about its parent joint.
//!
//! The result is what a scene's `labels`, `components`, `layers` and `[actor.skeleton]`
//! would say by hand; a scene that gives a skeleton or labels keeps its own.

pub mod bind;
pub mod find;
pub mod ink;
pub mod join;
pub mod knees;
pub mod pelvis;
pub mod scene_text;
pub mod segments;
pub mod trace;

use glam::Vec2;

use crate::parts::FoundParts;
use crate::raster::Pixmap;
use crate::scene::SkeletonSpec;

use bind::{Capsule, bind, distances};
use find::{Limb, PoseRig, find_pose};
use trace::Traced;

/// The rig found in two poses, ready for the labelled pipeline.
#[derive(Clone, Debug, PartialEq)]
pub struct FoundRig {
    /// One label image per pose: bone `k`'s pixels are [`FoundParts::label_colour`]`(k)`.
    pub labels: [Pixmap; 2],
    /// Bone names, one per part (part `k` hangs on bone `k`).
    pub bones: Vec<String>,
    /// Parts back to front.
    pub order: Vec<usize>,
    /// The joints in both poses (each in its own picture's pixels), the bones between them
    /// and part `k` attached to bone `k`.
    pub skeleton: SkeletonSpec,
}

/// A limb's place in the two poses: index into each pose's limbs.
type Pairing = Vec<[usize; 2]>;

/// Reads the rig of both pictures; `origin_b` is where pose B sits on pose A. The error
/// says why no rig was found (the caller falls back to the whole figure).
pub fn find_rig(pictures: [&Pixmap; 2], origin_b: Vec2) -> Result<FoundRig, String> {
    let [pa, pb] = pictures.map(pose_of);
    let mut poses = [
        pa.map_err(|e| format!("pose A: {e}"))?,
        pb.map_err(|e| format!("pose B: {e}"))?,
    ];
    // Each pose's knees as its own drawing shows them; where that makes a bone stretch
    // between the poses, the knees chosen jointly ([`knees`]) get a second try, and where
    // an arm still stretches, the legs and trunk a third without arms (they go with the
    // trunk, as a figure's arms hanging along it do).
    rig_of(pictures, &poses, origin_b).or_else(|first| {
        knees::choose_jointly(&mut poses);
        rig_of(pictures, &poses, origin_b)
            .or_else(|_| {
                if poses.iter().all(|p| p.arms.is_empty()) {
                    return Err(String::new());
                }
                for p in &mut poses {
                    p.arms.clear();
                }
                rig_of(pictures, &poses, origin_b)
            })
            .map_err(|_| first)
    })
}

/// The rig of two pictures from the bipeds found in them: limbs paired, pixels bound,
/// bones checked for stretch ([`same_bones`], the error).
fn rig_of(
    pictures: [&Pixmap; 2],
    poses: &[PoseRig; 2],
    origin_b: Vec2,
) -> Result<FoundRig, String> {
    let offsets = [Vec2::ZERO, origin_b];
    let legs = pair_limbs(pictures, poses, offsets, |p| p.legs.to_vec());
    let arms = if poses[0].arms.len() == poses[1].arms.len() {
        pair_limbs(pictures, poses, offsets, |p| p.arms.clone())
    } else {
        Vec::new()
    };
    // A leg's foot is a bone of its own where both poses show it.
    let feet = legs
        .iter()
        .map(|&[a, b]| poses[0].legs[a].tip.is_some() && poses[1].legs[b].tip.is_some())
        .collect();
    let rig = Layout::new(&legs, &arms, feet);
    let capsules = [0, 1].map(|p| rig.capsules(&poses[p], p));
    let dist = [0, 1].map(|p| distances(pictures[p], &capsules[p]));
    // Back to front: the layout's order (far limbs, trunk, head, near limbs), each limb's
    // upper bone before its lower one.
    let order: Vec<usize> = (0..rig.bones.len()).collect();
    let labels = [0, 1].map(|p| {
        let bound = bind(pictures[p], &capsules[p], &dist[p], &order);
        let mut out = Pixmap::new(pictures[p].width(), pictures[p].height());
        for (px, &b) in out.data_mut().chunks_exact_mut(4).zip(&bound) {
            if b != usize::MAX {
                let [r, g, bl] = FoundParts::label_colour(b);
                px.copy_from_slice(&[r, g, bl, 255]);
            }
        }
        out
    });
    let skeleton = rig.skeleton(poses);
    same_bones(&skeleton, &rig.bones, poses[0].height.max(poses[1].height))?;
    Ok(FoundRig {
        labels,
        bones: rig.bones.iter().map(|b| b.name.clone()).collect(),
        order,
        skeleton,
    })
}

/// A bone may stretch between the poses by this share of its length ... Chosen by
/// leave-one-sequence-out among 0.15, 0.25 and 0.35 over seven sequences (puppet 131_01 at
/// gaps 15 and 8, the five shared walks), by mean IoU of `--parts rig --motion rigid`: every
/// fold chose 0.15 (held out: 0.706, 0.837, 0.804, 0.833, 0.852, 0.832, 0.927).
const BONE_STRETCH: f32 = 0.15;
/// ... plus this share of the figure's height (short bones, a foot, are read less surely).
const BONE_SLACK: f32 = 0.05;

/// Checks that every bone of `skeleton` is about as long in both poses, as a rig's bones
/// are: a bone that is much longer in one pose than in the other means a joint was read in
/// the wrong place (a pelvis at the knee where the thighs overlap), and turning the limbs
/// of such a rig draws them where neither pose has them.
fn same_bones(skeleton: &SkeletonSpec, bones: &[LayoutBone], height: f32) -> Result<(), String> {
    for (b, bone) in skeleton.bones.iter().zip(bones) {
        let [la, lb] =
            [0, 1].map(|p| skeleton.joints[b[0]].1[p].distance(skeleton.joints[b[1]].1[p]));
        if (la - lb).abs() > BONE_STRETCH * la.max(lb) + BONE_SLACK * height {
            return Err(format!(
                "the {} is {la:.0} px long in pose A and {lb:.0} px in pose B",
                bone.name
            ));
        }
    }
    Ok(())
}

/// The biped in one drawing: read from the skeleton of its opaque mask, or where that
/// shows none (limbs that overlap into one blob on a small figure), from its parts cut
/// along the ink ([`Traced::of_picture`]). The error is the whole mask's.
fn pose_of(picture: &Pixmap) -> Result<PoseRig, String> {
    let mask = join::opaque(picture);
    let whole = Traced::new(mask, picture.width() as usize, picture.height() as usize)
        .ok_or("the pose is empty")?;
    find_pose(&whole, picture).or_else(|e| {
        Traced::of_picture(picture)
            .and_then(|parts| find_pose(&parts, picture).ok())
            .ok_or(e)
    })
}

/// Pairs the limbs of the two poses (legs or arms, two each, or one each): by depth when
/// both poses show which is drawn over the other, else by the least motion. Near first.
fn pair_limbs(
    pictures: [&Pixmap; 2],
    poses: &[PoseRig; 2],
    offsets: [Vec2; 2],
    limbs: impl Fn(&PoseRig) -> Vec<Limb>,
) -> Pairing {
    let l = [limbs(&poses[0]), limbs(&poses[1])];
    match (l[0].len(), l[1].len()) {
        (1, 1) => return vec![[0, 0]],
        (2, 2) => {}
        _ => return Vec::new(),
    }
    let near = [0, 1].map(|p| near_limb(pictures[p], &l[p]));
    if let [Some(na), Some(nb)] = near {
        return vec![[na, nb], [1 - na, 1 - nb]];
    }
    let moved = |i: usize, j: usize| {
        let (a, b) = (&l[0][i], &l[1][j]);
        (a.middle + offsets[0]).distance(b.middle + offsets[1])
            + (a.end + offsets[0]).distance(b.end + offsets[1])
    };
    let near_a = near[0].unwrap_or(0);
    if moved(near_a, 0) + moved(1 - near_a, 1) <= moved(near_a, 1) + moved(1 - near_a, 0) {
        vec![[near_a, 0], [1 - near_a, 1]]
    } else {
        vec![[near_a, 1], [1 - near_a, 0]]
    }
}

/// Which of two limbs is the near one, when the ink says so: a limb drawn behind others
/// is crossed by their outlines along its own axis, the near one is not. Each limb counts
/// the ink pixels under its bones' axes (away from its own joints' outlines); the limb
/// crossed by fewer is the near one, when the other is crossed at all.
fn near_limb(picture: &Pixmap, limbs: &[Limb]) -> Option<usize> {
    let crossed: Vec<usize> = limbs
        .iter()
        .map(|l| {
            ink_along(picture, l.middle, l.root, l.radius)
                + ink_along(picture, l.end, l.middle, l.radius)
        })
        .collect();
    match crossed[..] {
        [c0, c1] if c0 < c1 => Some(0),
        [c0, c1] if c1 < c0 => Some(1),
        _ => None,
    }
}

/// Ink pixels under the segment from `from` to `to`, leaving out `radius` at each end
/// (the outlines of the joints' own caps).
fn ink_along(picture: &Pixmap, from: Vec2, to: Vec2, radius: f32) -> usize {
    let length = from.distance(to);
    if length <= 2.0 * radius {
        return 0;
    }
    let steps = (2.0 * length).ceil() as usize;
    let mut seen = Vec::new();
    for k in 0..=steps {
        let d = length * k as f32 / steps as f32;
        if d < radius || d > length - radius {
            continue;
        }
        let q = from.lerp(to, d / length).round();
        if q.x < 0.0 || q.y < 0.0 || q.x >= picture.width() as f32 || q.y >= picture.height() as f32
        {
            continue;
        }
        let (x, y) = (q.x as u32, q.y as u32);
        if ink::is_ink(&picture.pixel(x, y)) && !seen.contains(&(x, y)) {
            seen.push((x, y));
        }
    }
    seen.len()
}

/// Where a bone's two ends are in a pose.
#[derive(Clone, Copy, Debug, PartialEq)]
enum End {
    Pelvis,
    Neck,
    Head,
    /// A limb's joint: (leg?, pairing index, 0 root / 1 middle / 2 end / 3 a foot's toe).
    Limb(bool, usize, usize),
}

/// One bone of the layout.
#[derive(Clone, Debug, PartialEq)]
struct LayoutBone {
    name: String,
    from: End,
    to: End,
}

/// The rig's bones in a default back-to-front order (far limbs, trunk, head, near limbs),
/// the order ties in the occlusion votes keep.
struct Layout {
    bones: Vec<LayoutBone>,
    legs: Pairing,
    arms: Pairing,
    /// Per leg (pairing index): whether its foot is a bone of its own (in both poses).
    feet: Vec<bool>,
}

impl Layout {
    fn new(legs: &Pairing, arms: &Pairing, feet: Vec<bool>) -> Self {
        let side = |pairing: &Pairing, k: usize| match (pairing.len(), k) {
            (1, _) => "",
            (_, 0) => "near_",
            _ => "far_",
        };
        let limb_bones = |leg: bool, k: usize, pairing: &Pairing| {
            let s = side(pairing, k);
            let names: &[&str] = match (leg, feet.get(k)) {
                (true, Some(true)) => &["thigh", "shin", "foot"],
                (true, _) => &["thigh", "shin"],
                (false, _) => &["upper_arm", "forearm"],
            };
            names
                .iter()
                .enumerate()
                .map(|(j, name)| LayoutBone {
                    name: format!("{s}{name}"),
                    from: End::Limb(leg, k, j),
                    to: End::Limb(leg, k, j + 1),
                })
                .collect::<Vec<_>>()
        };
        let mut bones = Vec::new();
        for k in (0..arms.len()).rev().filter(|&k| k > 0) {
            bones.extend(limb_bones(false, k, arms));
        }
        for k in (0..legs.len()).rev().filter(|&k| k > 0) {
            bones.extend(limb_bones(true, k, legs));
        }
        bones.push(LayoutBone {
            name: "spine".into(),
            from: End::Pelvis,
            to: End::Neck,
        });
        bones.push(LayoutBone {
            name: "head".into(),
            from: End::Neck,
            to: End::Head,
        });
        if !legs.is_empty() {
            bones.extend(limb_bones(true, 0, legs));
        }
        if !arms.is_empty() {
            bones.extend(limb_bones(false, 0, arms));
        }
        Layout {
            bones,
            legs: legs.clone(),
            arms: arms.clone(),
            feet,
        }
    }

    /// The limb a pairing index names in pose `p`.
    fn limb<'a>(&self, pose: &'a PoseRig, p: usize, leg: bool, k: usize) -> &'a Limb {
        if leg {
            &pose.legs[self.legs[k][p]]
        } else {
            &pose.arms[self.arms[k][p]]
        }
    }

    fn position(&self, pose: &PoseRig, p: usize, end: End) -> Vec2 {
        match end {
            End::Pelvis => pose.pelvis,
            End::Neck => pose.neck,
            End::Head => pose.head,
            End::Limb(leg, k, part) => {
                let l = self.limb(pose, p, leg, k);
                // A limb's root is the trunk's joint (hips at the pelvis, shoulders at
                // the neck), so the tree stays connected.
                match part {
                    0 if leg => pose.pelvis,
                    0 => pose.neck,
                    1 => l.middle,
                    // Without a foot bone in both poses, the shin runs to the toe.
                    2 if leg && !self.feet.get(k).copied().unwrap_or(false) => {
                        l.tip.unwrap_or(l.end)
                    }
                    2 => l.end,
                    _ => l.tip.unwrap_or(l.end),
                }
            }
        }
    }

    fn capsules(&self, pose: &PoseRig, p: usize) -> Vec<Capsule> {
        self.bones
            .iter()
            .map(|b| Capsule {
                from: self.position(pose, p, b.from),
                to: self.position(pose, p, b.to),
                radius: match b.to {
                    End::Neck => pose.spine_radius,
                    End::Head => pose.head_radius,
                    End::Limb(leg, k, _) => self.limb(pose, p, leg, k).radius,
                    End::Pelvis => pose.spine_radius,
                },
            })
            .collect()
    }

    /// The joint name of a bone end.
    fn joint_name(&self, end: End) -> String {
        match end {
            End::Pelvis => "pelvis".into(),
            End::Neck => "neck".into(),
            End::Head => "head".into(),
            End::Limb(leg, _, 0) => if leg { "pelvis" } else { "neck" }.into(),
            End::Limb(leg, k, part) => {
                let pairing = if leg { &self.legs } else { &self.arms };
                let side = match (pairing.len(), k) {
                    (1, _) => "",
                    (_, 0) => "near_",
                    _ => "far_",
                };
                let has_foot = leg && self.feet.get(k).copied().unwrap_or(false);
                let joint = match (leg, part) {
                    (true, 1) => "knee",
                    (true, 2) if has_foot => "ankle",
                    (true, _) => "foot",
                    (false, 1) => "elbow",
                    (false, _) => "hand",
                };
                format!("{side}{joint}")
            }
        }
    }

    /// The skeleton in the scene's terms: joints sorted by name with their place in each
    /// pose, bones as joint indices, part `k` on bone `k`.
    fn skeleton(&self, poses: &[PoseRig; 2]) -> SkeletonSpec {
        let mut joints: Vec<(String, [Vec2; 2])> = Vec::new();
        for b in &self.bones {
            for end in [b.from, b.to] {
                let name = self.joint_name(end);
                if !joints.iter().any(|(n, _)| *n == name) {
                    let at = [0, 1].map(|p| self.position(&poses[p], p, end));
                    joints.push((name, at));
                }
            }
        }
        joints.sort_by(|x, y| x.0.cmp(&y.0));
        let index = |end: End| {
            let name = self.joint_name(end);
            joints.iter().position(|(n, _)| *n == name).unwrap_or(0)
        };
        let bones = self
            .bones
            .iter()
            .map(|b| [index(b.from), index(b.to)])
            .collect();
        SkeletonSpec {
            bones,
            attach: (0..self.bones.len()).map(|k| (k, k)).collect(),
            joints,
        }
    }
}

#[cfg(test)]
mod tests;
