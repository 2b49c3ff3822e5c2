//! Knees (and elbows) chosen jointly across a rig's limbs and poses.
//!
//! A limb found alone bends where its path bends most; a leg drawn straight does not bend,
//! so its knee lands wherever the even-bones prior puts it, and the same thigh comes out
//! 29 px long in one pose and 15 px in the other (the rig is then refused as stretched, or
//! it turns the wrong length of leg). The thigh takes the same share of the leg in every
//! pose and in both legs of one figure, so one share is chosen for all of them together:
//! the share whose best splits cost least summed over every leg of both poses. The legs
//! that bend clearly pin the share; a straight one bends where they say.

use glam::Vec2;

use super::find::{Limb, PoseRig};
use super::segments::Splits;

/// The upper bone's shares of a limb that are tried, in hundredths.
const SHARES: std::ops::RangeInclusive<u32> = 30..=70;

/// Moves the middle joint of every leg of both poses to its split at one shared thigh
/// share, and likewise the arms.
pub fn choose_jointly(poses: &mut [PoseRig; 2]) {
    let [a, b] = poses;
    refit(a.legs.iter_mut().chain(b.legs.iter_mut()).collect());
    refit(a.arms.iter_mut().chain(b.arms.iter_mut()).collect());
}

/// Refits `limbs` at their one best shared share (nothing for no limbs, or when a limb's
/// path is too short to bend).
fn refit(mut limbs: Vec<&mut Limb>) {
    let Some(splits) = limbs
        .iter()
        .map(|l| Splits::new(upper_path(l), l.radius))
        .collect::<Option<Vec<_>>>()
    else {
        return;
    };
    let total = |share: f32| splits.iter().map(|s| s.best(share).0).sum::<f32>();
    let Some(share) = SHARES
        .map(|c| c as f32 / 100.0)
        .min_by(|&x, &y| total(x).total_cmp(&total(y)))
    else {
        return;
    };
    for (l, s) in limbs.iter_mut().zip(&splits) {
        l.middle = s.best(share).1;
    }
}

/// A limb's path from its root to its end joint (the ankle of a leg with a foot): the two
/// bones the share divides.
fn upper_path(l: &Limb) -> &[Vec2] {
    if l.tip.is_none() {
        return &l.path;
    }
    let end = l
        .path
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.distance(l.end).total_cmp(&y.1.distance(l.end)))
        .map_or(l.path.len() - 1, |(k, _)| k);
    &l.path[..=end]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A limb along the polyline `joints` (one point per pixel), its middle joint where
    /// [`super::super::segments::fit`] would put it on its own.
    fn limb(joints: &[Vec2]) -> Limb {
        let mut path = Vec::new();
        for w in joints.windows(2) {
            let n = w[0].distance(w[1]).round() as usize;
            path.extend((0..n).map(|k| w[0].lerp(w[1], k as f32 / n as f32)));
        }
        path.push(joints[joints.len() - 1]);
        let f = super::super::segments::fit(&path, 4.0, false);
        Limb {
            root: f.root,
            middle: f.middle,
            end: f.end,
            tip: None,
            radius: 4.0,
            path,
        }
    }

    fn pose(legs: [Limb; 2]) -> PoseRig {
        PoseRig {
            pelvis: legs[0].root,
            neck: Vec2::ZERO,
            head: Vec2::ZERO,
            spine_radius: 6.0,
            head_radius: 8.0,
            legs,
            arms: Vec::new(),
            height: 120.0,
        }
    }

    #[test]
    fn a_straight_leg_bends_where_the_bent_legs_say_its_knee_is() {
        // Thighs 24 px and shins 36 px in all four legs; three bend at the knee, pose B's
        // second leg is straight, so alone its knee would be mid-way (30 px down).
        let hip = Vec2::new(50.0, 20.0);
        let bent = |dx: f32| {
            let knee = hip + Vec2::new(dx, (24.0f32 * 24.0 - dx * dx).sqrt());
            limb(&[
                hip,
                knee,
                knee + Vec2::new(-dx, (36.0f32 * 36.0 - dx * dx).sqrt()),
            ])
        };
        let straight = limb(&[hip, hip + Vec2::new(0.0, 60.0)]);
        assert!(straight.middle.distance(hip + Vec2::new(0.0, 30.0)) <= 1.5);
        let mut poses = [pose([bent(9.0), bent(-9.0)]), pose([bent(12.0), straight])];
        let before = poses.clone();
        choose_jointly(&mut poses);
        // The straight leg's thigh is as long as the bent legs', near its true 24 px, not
        // the 30 px of even bones.
        let thigh = |p: usize, l: usize| poses[p].legs[l].middle.distance(hip);
        let bent_thighs = [thigh(0, 0), thigh(0, 1), thigh(1, 0)];
        let straight_thigh = thigh(1, 1);
        assert!(
            bent_thighs
                .iter()
                .all(|t| (t - straight_thigh).abs() <= 1.5)
                && straight_thigh <= 26.0,
            "bent thighs {bent_thighs:?}, the straight leg's {straight_thigh}"
        );
        // The bent legs' knees stay on their bends (the shared share is theirs).
        for (p, l) in [(0, 0), (0, 1), (1, 0)] {
            let (was, is) = (before[p].legs[l].middle, poses[p].legs[l].middle);
            assert!(is.distance(was) <= 3.0, "pose {p} leg {l}: {was} -> {is}");
        }
    }
}
