//! A biped read from one drawing's skeleton: head, neck, pelvis, two legs (hip, knee,
//! foot) and up to two arms (shoulder at the neck, elbow, hand).
//!
//! The head is the skeleton's topmost end; the feet are the two ends in the lowest part of
//! the figure whose paths to the head part longest apart (two spurs of one foot part at
//! the foot, two legs at the pelvis); the pelvis is where those paths meet. An arm is
//! another end whose path joins the head-pelvis path between the two, far enough away.
//! The head's centre is its widest point below the skeleton's top end, the neck the
//! narrowest point between it and where the arms join (or the spine's middle).
//! A limb's middle joint is the split that fits its path best by two straight segments.
//! Every threshold is a fraction of the figure's height.

use glam::Vec2;

use crate::raster::Pixmap;

use super::pelvis::where_legs_end;
use super::segments::fit;
use super::trace::{Traced, arc_length, segment_distance};

/// Feet are ends in this lowest fraction of the figure.
const FOOT_ZONE: f32 = 0.45;
/// A leg is at least this long (fraction of the figure's height).
const MIN_LEG: f32 = 0.2;
/// An arm is at least this long.
const MIN_ARM: f32 = 0.12;
/// At most this many foot candidates are paired (the lowest ones).
const MAX_FOOT_CANDIDATES: usize = 12;

/// A two- or three-bone limb: root joint, middle joint, end joint, for a leg with a foot
/// the toe, and its half-width.
#[derive(Clone, Debug, PartialEq)]
pub struct Limb {
    /// Hip or shoulder.
    pub root: Vec2,
    /// Knee or elbow.
    pub middle: Vec2,
    /// Foot or hand; the ankle when the limb has a [`Limb::tip`].
    pub end: Vec2,
    /// The toe of a leg whose foot is a bone of its own.
    pub tip: Option<Vec2>,
    /// Median distance to the outside along the limb's skeleton.
    pub radius: f32,
    /// The skeleton path it was fitted to, root first (its joints are re-chosen across
    /// poses, [`super::knees`]).
    pub path: Vec<Vec2>,
}

/// The biped found in one drawing, in its picture's pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseRig {
    /// Where the legs meet the spine.
    pub pelvis: Vec2,
    /// Where the arms meet the spine.
    pub neck: Vec2,
    /// The head's centre (its widest point above the neck).
    pub head: Vec2,
    /// Half-width of the trunk.
    pub spine_radius: f32,
    /// Half-width of the head.
    pub head_radius: f32,
    /// The two legs, in the order found.
    pub legs: [Limb; 2],
    /// Zero to two arms.
    pub arms: Vec<Limb>,
    /// The figure's height in pixels (the unit its measures scale with).
    pub height: f32,
}

/// Reads the biped in `traced`, drawn in `picture` (whose colours place the pelvis where
/// the legs' colour ends, [`where_legs_end`]); the error says what was missing.
pub fn find_pose(t: &Traced, picture: &Pixmap) -> Result<PoseRig, String> {
    let height = t.figure_height();
    let head_end = *t
        .ends
        .iter()
        .min_by_key(|&&i| (i / t.width, i % t.width))
        .ok_or("the skeleton has no ends")?;
    let tree = t.search(head_end);
    let chain = |from: usize| -> Vec<usize> {
        // From `from` up the search tree to the head's end.
        let mut c = vec![from];
        while let Some(&last) = c.last() {
            if last == head_end {
                break;
            }
            c.push(tree[last]);
        }
        c
    };
    let foot_line = t.bounds[3] as f32 - FOOT_ZONE * height;
    let mut feet: Vec<usize> = t
        .ends
        .iter()
        .copied()
        .filter(|&i| i != head_end && tree[i] != usize::MAX && (i / t.width) as f32 >= foot_line)
        .collect();
    feet.sort_by_key(|&i| std::cmp::Reverse(i / t.width));
    feet.truncate(MAX_FOOT_CANDIDATES);
    let chains: Vec<Vec<usize>> = feet.iter().map(|&f| chain(f)).collect();
    // The pair whose shorter leg (foot to where the two chains meet) is longest.
    let mut best: Option<(f32, usize, usize, usize)> = None;
    for a in 0..chains.len() {
        for b in a + 1..chains.len() {
            let (ca, cb) = (&chains[a], &chains[b]);
            let common = ca
                .iter()
                .rev()
                .zip(cb.iter().rev())
                .take_while(|(x, y)| x == y)
                .count();
            let (la, lb) = (ca.len() - common + 1, cb.len() - common + 1);
            let shorter = la.min(lb) as f32;
            if best.is_none_or(|(s, ..)| shorter > s) {
                best = Some((shorter, a, b, ca[ca.len() - common]));
            }
        }
    }
    let (shorter, fa, fb, fork) = best.ok_or("fewer than two feet")?;
    if shorter < MIN_LEG * height {
        return Err(format!(
            "the two lowest limbs part only {shorter:.0} px above the feet"
        ));
    }
    let points = |c: &[usize]| -> Vec<Vec2> { c.iter().map(|&i| t.point(i)).collect() };
    let up = chain(fork);
    let below: Vec<usize> = [fa, fb]
        .iter()
        .flat_map(|&l| chains[l].iter().take_while(|&&i| i != fork).copied())
        .collect();
    let by_colour = where_legs_end(picture, t, &up, &below);
    let pelvis_px = by_colour.unwrap_or(fork);
    let leg_path = |c: &[usize]| -> Vec<Vec2> {
        let k = c
            .iter()
            .position(|&i| i == pelvis_px)
            .unwrap_or(c.len() - 1);
        let mut p = points(&c[..=k]);
        p.reverse();
        p
    };
    let mut paths = [leg_path(&chains[fa]), leg_path(&chains[fb])];
    if by_colour.is_none() {
        // The skeleton forks below the hip (where the crotch is); the hip is where the two
        // thighs' axes meet.
        let knees = [0, 1].map(|l| limb(t, &paths[l], false).middle);
        let pelvis = hip(&paths, knees, height);
        for p in &mut paths {
            p[0] = pelvis;
        }
    }
    let pelvis = paths[0][0];
    let legs = paths.map(|p| limb(t, &p, true));
    // The spine: from the pelvis up to the head's end.
    let spine_chain = chain(pelvis_px);
    let on_spine = |i: usize| spine_chain.iter().position(|&s| s == i);
    let mut arms: Vec<(f32, usize, Vec<Vec2>)> = Vec::new();
    for &e in &t.ends {
        if e == head_end || feet.contains(&e) || tree[e] == usize::MAX {
            continue;
        }
        let c = chain(e);
        let Some(k) = c.iter().position(|&i| on_spine(i).is_some()) else {
            continue;
        };
        let at = on_spine(c[k]).unwrap_or(0);
        let mut p = points(&c[..=k]);
        p.reverse();
        let length = arc_length(&p);
        if at > 0 && at + 1 < spine_chain.len() && length >= MIN_ARM * height {
            arms.push((length, at, p));
        }
    }
    arms.sort_by(|x, y| y.0.total_cmp(&x.0));
    arms.truncate(2);
    let spine = points(&spine_chain);
    let depth_at = |p: Vec2| t.depth[p.y as usize * t.width + p.x as usize];
    // The head's centre: down from the skeleton's top end while the figure widens.
    let mut head_index = spine.len() - 1;
    while head_index > 0 && depth_at(spine[head_index - 1]) >= depth_at(spine[head_index]) {
        head_index -= 1;
    }
    // The neck: the narrowest place between the head and where the arms join (without
    // arms, the spine's middle).
    let low = arms
        .iter()
        .map(|a| a.1)
        .max()
        .unwrap_or(spine.len() / 2)
        .min(head_index);
    // Where the head is cut from the trunk along an outline, the narrowest place is a
    // run of equal depths: its middle.
    let narrowest = (low..=head_index)
        .map(|k| depth_at(spine[k]))
        .fold(f32::INFINITY, f32::min);
    let at_narrowest: Vec<usize> = (low..=head_index)
        .filter(|&k| depth_at(spine[k]) == narrowest)
        .collect();
    let neck_index = at_narrowest
        .get(at_narrowest.len() / 2)
        .copied()
        .unwrap_or(low);
    let (neck, head, head_radius) = (
        spine[neck_index],
        spine[head_index],
        depth_at(spine[head_index]),
    );
    if neck_index == 0 || neck_index >= head_index {
        return Err("no head above the neck".into());
    }
    let spine_radius = median(spine[..=neck_index].iter().map(|&p| depth_at(p)).collect());
    // An arm hangs from the neck; its skeleton inside the trunk runs along the trunk, not
    // the arm, so only the part outside it is fitted.
    let arms = arms
        .into_iter()
        .filter_map(|(_, _, p)| {
            let mut outside: Vec<Vec2> = p
                .into_iter()
                .filter(|&q| segment_distance(q, pelvis, neck) > spine_radius)
                .collect();
            outside.insert(0, neck);
            (outside.len() >= 3).then(|| limb(t, &outside, false))
        })
        .collect();
    Ok(PoseRig {
        pelvis,
        neck,
        head,
        spine_radius,
        head_radius,
        legs,
        arms,
        height,
    })
}

/// Where the axes of the two legs' thighs cross, when that is above the skeleton's fork
/// and near it (within a tenth of the figure's height); else the fork. A thigh's axis is
/// the line fitted to its path from a third of the way to the knee on (the skeleton bends
/// into the fork before that).
fn hip(paths: &[Vec<Vec2>; 2], knees: [Vec2; 2], height: f32) -> Vec2 {
    let fork = paths[0][0];
    let axes = [0, 1].map(|l| {
        let path = &paths[l];
        let k = path
            .iter()
            .position(|&p| p == knees[l])
            .unwrap_or(path.len() - 1);
        axis(&path[k / 3..=k])
    });
    let [(p, r), (q, s)] = axes;
    let cross = r.perp_dot(s);
    if cross.abs() <= 1e-3 {
        return fork;
    }
    let t = (q - p).perp_dot(s) / cross;
    let at = p + r * t;
    if at.y <= fork.y && at.distance(fork) <= 0.1 * height {
        at
    } else {
        fork
    }
}

/// The least-squares line through `points`: their mean and unit principal direction.
fn axis(points: &[Vec2]) -> (Vec2, Vec2) {
    let n = points.len().max(1) as f32;
    let mean = points.iter().copied().sum::<Vec2>() / n;
    let (mut xx, mut xy, mut yy) = (0.0, 0.0, 0.0);
    for p in points {
        let d = *p - mean;
        xx += d.x * d.x;
        xy += d.x * d.y;
        yy += d.y * d.y;
    }
    let angle = 0.5 * (2.0 * xy).atan2(xx - yy);
    (mean, Vec2::from_angle(angle))
}

/// A limb along `path` (root first): its joints are the splits that fit the path best by
/// straight bones ([`fit`]; a leg may keep a foot), its radius the median depth past its
/// root.
fn limb(t: &Traced, path: &[Vec2], leg: bool) -> Limb {
    let skip = path.len() / 5;
    let depths: Vec<f32> = path[skip..]
        .iter()
        .map(|p| t.depth[p.y as usize * t.width + p.x as usize])
        .collect();
    let radius = median(depths);
    let f = fit(path, radius, leg);
    Limb {
        root: f.root,
        middle: f.middle,
        end: f.end,
        tip: f.tip,
        radius,
        path: path.to_vec(),
    }
}

/// The median of `v` (0 for none).
fn median(mut v: Vec<f32>) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f32::total_cmp);
    v[v.len() / 2]
}
