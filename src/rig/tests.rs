use glam::Vec2;

use super::*;
use crate::keymotion::SkeletonMotion;

const INK: [u8; 4] = [20, 20, 30, 255];
const SKIN: [u8; 4] = [230, 190, 150, 255];
const SHIRT: [u8; 4] = [200, 40, 40, 255];
const LEG: [u8; 4] = [40, 60, 190, 255];

/// Paints a capsule (segment `a`-`b`, radius `r`) in `rgba`.
fn capsule(p: &mut Pixmap, a: Vec2, b: Vec2, r: f32, rgba: [u8; 4]) {
    for y in 0..p.height() {
        for x in 0..p.width() {
            let q = Vec2::new(x as f32, y as f32);
            if trace::segment_distance(q, a, b) <= r {
                p.fill_rect([x, y, x + 1, y + 1], rgba);
            }
        }
    }
}

/// A capsule with an ink outline `k` times two pixels wide, its segment and radius scaled
/// by `k`, drawn over what is there.
fn outlined(p: &mut Pixmap, k: f32, a: Vec2, b: Vec2, r: f32, rgba: [u8; 4]) {
    capsule(p, a * k, b * k, r * k, INK);
    capsule(p, a * k, b * k, (r - 2.0) * k, rgba);
}

/// The joints of a test figure: pelvis, neck, head centre, and per leg (knee, foot), per
/// arm (elbow, hand), near limb first.
struct Figure {
    pelvis: Vec2,
    neck: Vec2,
    head: Vec2,
    legs: [[Vec2; 2]; 2],
    arms: [[Vec2; 2]; 2],
}

/// Radii of the trunk and the head.
const TRUNK: f32 = 8.0;
const HEAD: f32 = 10.0;

/// Where the head's circle meets the trunk's top cap: the narrowest place between them,
/// which the rig calls the neck (the head turns about it).
fn neck_of(f: &Figure) -> Vec2 {
    // |q - head| = HEAD and |q - trunk top| = TRUNK on the vertical line through both.
    let (h, t) = (f.head.y, f.neck.y);
    let y = (HEAD * HEAD - TRUNK * TRUNK - h * h + t * t) / (2.0 * (t - h));
    v(f.head.x, y)
}

fn v(x: f32, y: f32) -> Vec2 {
    Vec2::new(x, y)
}

/// Draws `f` back to front: far arm, far leg, trunk, head, near leg, near arm; both legs
/// one colour, both arms the trunk's colour.
fn draw(f: &Figure) -> Pixmap {
    draw_at(f, 1.0)
}

/// [`draw`] with every length (canvas, joints, radii, outlines) `k` times as large.
fn draw_at(f: &Figure, k: f32) -> Pixmap {
    let mut p = Pixmap::new((128.0 * k) as u32, (170.0 * k) as u32);
    let limb = |p: &mut Pixmap, root: Vec2, [m, e]: [Vec2; 2], r: f32, c: [u8; 4]| {
        outlined(p, k, root, m, r, c);
        outlined(p, k, m, e, r, c);
    };
    limb(&mut p, f.neck, f.arms[1], 4.0, SHIRT);
    limb(&mut p, f.pelvis, f.legs[1], 5.5, LEG);
    outlined(&mut p, k, f.pelvis, f.neck, TRUNK, SHIRT);
    outlined(&mut p, k, f.head, f.head, HEAD, SKIN);
    limb(&mut p, f.pelvis, f.legs[0], 5.5, LEG);
    limb(&mut p, f.neck, f.arms[0], 4.0, SHIRT);
    p
}

/// A walker: the near leg forward and the far leg back when `near_forward`, else swapped.
fn walker(near_forward: bool) -> Figure {
    let forward = [v(80.0, 120.0), v(84.0, 155.0)];
    let back = [v(52.0, 120.0), v(26.0, 142.0)];
    let arm_forward = [v(86.0, 62.0), v(92.0, 86.0)];
    let arm_back = [v(42.0, 62.0), v(38.0, 86.0)];
    let (legs, arms) = if near_forward {
        ([forward, back], [arm_back, arm_forward])
    } else {
        ([back, forward], [arm_forward, arm_back])
    };
    Figure {
        pelvis: v(64.0, 92.0),
        neck: v(64.0, 48.0),
        head: v(64.0, 36.0),
        legs,
        arms,
    }
}

fn traced(p: &Pixmap) -> Traced {
    let mask = p.data().chunks_exact(4).map(|px| px[3] >= 128).collect();
    Traced::new(mask, p.width() as usize, p.height() as usize).expect("not empty")
}

fn joint(rig: &FoundRig, name: &str, pose: usize) -> Vec2 {
    rig.skeleton
        .joints
        .iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("no joint {name} in {:?}", rig.skeleton.joints))
        .1[pose]
}

#[test]
fn the_joints_of_a_drawn_figure_are_found_within_three_pixels() {
    let figure = walker(true);
    let picture = draw(&figure);
    let rig = find_rig([&picture, &picture], Vec2::ZERO).expect("a rig");
    let expect = [
        ("pelvis", figure.pelvis),
        ("neck", neck_of(&figure)),
        ("head", figure.head),
        ("near_knee", figure.legs[0][0]),
        ("near_foot", figure.legs[0][1]),
        ("far_knee", figure.legs[1][0]),
        ("far_foot", figure.legs[1][1]),
    ];
    let mut report = String::new();
    let mut worst: f32 = 0.0;
    for (name, truth) in expect {
        let found = joint(&rig, name, 0);
        let e = found.distance(truth);
        worst = worst.max(e);
        report += &format!("{name}: found {found} true {truth} error {e:.2}\n");
    }
    // Arms are told apart by depth only where an outline shows it: compare them as a pair.
    let found_arms = ["near", "far"].map(|side| {
        [
            joint(&rig, &format!("{side}_elbow"), 0),
            joint(&rig, &format!("{side}_hand"), 0),
        ]
    });
    let error = |f: [Vec2; 2], t: [Vec2; 2]| f[0].distance(t[0]).max(f[1].distance(t[1]));
    let arms = [figure.arms[0], figure.arms[1]];
    let e = (error(found_arms[0], arms[0]).max(error(found_arms[1], arms[1])))
        .min(error(found_arms[0], arms[1]).max(error(found_arms[1], arms[0])));
    worst = worst.max(e);
    report += &format!("arms: found {found_arms:?} true {arms:?} error {e:.2}\n");
    assert!(worst <= 3.0, "{report}");
}

#[test]
fn the_near_leg_stays_the_near_leg_when_it_swings_from_front_to_back() {
    let (a, b) = (walker(true), walker(false));
    let rig = find_rig([&draw(&a), &draw(&b)], Vec2::ZERO).expect("a rig");
    // Pose A's near foot is in front, pose B's near foot behind: the same leg.
    assert!(joint(&rig, "near_foot", 0).distance(a.legs[0][1]) <= 3.0);
    assert!(joint(&rig, "near_foot", 1).distance(b.legs[0][1]) <= 3.0);
    // Half-way, the rig's two feet pass each other under the pelvis, at the mid angles.
    let point = |v: Vec2| nalgebra::Point2::new(v.x as f64, v.y as f64);
    let motion = SkeletonMotion::new(
        rig.skeleton
            .joints
            .iter()
            .map(|(_, [pa, pb])| [point(*pa), point(*pb)])
            .collect(),
        rig.skeleton.bones.clone(),
    )
    .expect("a tree");
    let mid = motion.joints_at(0.5);
    let at = |name: &str| {
        let k = rig.skeleton.joints.iter().position(|(n, _)| n == name);
        mid[k.expect("joint")]
    };
    let pelvis = at("pelvis");
    for side in ["near", "far"] {
        let foot = at(&format!("{side}_foot"));
        let thigh_a = joint(&rig, &format!("{side}_knee"), 0) - joint(&rig, "pelvis", 0);
        let thigh_b = joint(&rig, &format!("{side}_knee"), 1) - joint(&rig, "pelvis", 1);
        let knee = at(&format!("{side}_knee"));
        let mid_angle = (thigh_a.to_angle() + thigh_b.to_angle()) / 2.0;
        let angle = ((knee.y - pelvis.y) as f32).atan2((knee.x - pelvis.x) as f32);
        assert!(
            (angle - mid_angle).abs() < 0.05,
            "{side} thigh at {angle} rad, the mid angle is {mid_angle}"
        );
        assert!(
            (foot.x - pelvis.x).abs() < 12.0,
            "{side} foot {foot} is under the pelvis {pelvis}"
        );
    }
    // The near leg is drawn over the far one.
    let layer = |name: &str| {
        let k = rig.bones.iter().position(|b| b == name).expect("bone");
        rig.order.iter().position(|&o| o == k).expect("ordered")
    };
    assert!(layer("near_thigh") > layer("far_thigh"));
    assert!(layer("near_shin") > layer("spine"));
    assert!(layer("far_thigh") < layer("spine"));
}

#[test]
fn pixels_of_the_near_leg_over_the_far_one_belong_to_the_near_leg() {
    let figure = walker(true);
    let picture = draw(&figure);
    let rig = find_rig([&picture, &picture], Vec2::ZERO).expect("a rig");
    let label_at = |q: Vec2| {
        let px = rig.labels[0].pixel(q.x as u32, q.y as u32);
        (0..rig.bones.len())
            .find(|&k| FoundParts::label_colour(k) == [px[0], px[1], px[2]])
            .map(|k| rig.bones[k].clone())
    };
    // Middles of the two shins: each its own leg's.
    let shin = |leg: [Vec2; 2]| leg[0].lerp(leg[1], 0.5);
    assert_eq!(label_at(shin(figure.legs[0])).as_deref(), Some("near_shin"));
    assert_eq!(label_at(shin(figure.legs[1])).as_deref(), Some("far_shin"));
}

#[test]
fn figures_without_two_legs_have_no_rig() {
    // One blob, and a bar lying down: no two feet below a head.
    let mut blob = Pixmap::new(60, 60);
    capsule(&mut blob, v(30.0, 30.0), v(30.0, 30.0), 20.0, LEG);
    let mut bar = Pixmap::new(80, 30);
    capsule(&mut bar, v(10.0, 15.0), v(70.0, 15.0), 6.0, LEG);
    assert!(find_rig([&blob, &blob], Vec2::ZERO).is_err());
    assert!(find_rig([&bar, &blob], Vec2::ZERO).is_err());
    assert!(find_rig([&Pixmap::new(10, 10), &bar], Vec2::ZERO).is_err());
    // A figure's joints are where its drawing is.
    let t = traced(&draw(&walker(true)));
    assert!(find::find_pose(&t, &draw(&walker(true))).is_ok());
}

/// A figure standing with its legs side by side: they overlap into one blob down to the
/// ankles, and the arms hang inside the trunk's outline.
fn standing() -> Figure {
    Figure {
        pelvis: v(64.0, 92.0),
        neck: v(64.0, 48.0),
        head: v(64.0, 36.0),
        legs: [
            [v(69.0, 122.0), v(68.0, 155.0)],
            [v(57.0, 122.0), v(58.0, 155.0)],
        ],
        arms: [
            [v(66.0, 66.0), v(68.0, 86.0)],
            [v(62.0, 66.0), v(60.0, 86.0)],
        ],
    }
}

#[test]
fn legs_that_overlap_into_one_blob_are_told_apart_by_their_outlines() {
    let figure = standing();
    let picture = draw(&figure);
    // The opaque mask's skeleton has no two legs: the blob parts only at the ankles.
    let whole = find::find_pose(&traced(&picture), &picture);
    assert!(whole.is_err(), "{whole:?}");
    // Cut along the ink, its parts' bones end in the two feet and the head. (Where the
    // thighs hide each other the fork of the joined bones, and so the pelvis and the
    // legs' depth order, is not yet where it is drawn: not asserted.)
    let rig = find_rig([&picture, &picture], Vec2::ZERO).expect("a rig");
    let head = joint(&rig, "head", 0);
    assert!(head.distance(figure.head) <= 3.0, "head {head}");
    let feet = [joint(&rig, "near_foot", 0), joint(&rig, "far_foot", 0)];
    let truth = [figure.legs[0][1], figure.legs[1][1]];
    let error = |a: Vec2, b: Vec2, c: Vec2, d: Vec2| a.distance(c).max(b.distance(d));
    let e = error(feet[0], feet[1], truth[0], truth[1])
        .min(error(feet[0], feet[1], truth[1], truth[0]));
    assert!(e <= 3.0, "feet {feet:?}, true {truth:?}");
}

#[test]
fn the_same_figure_drawn_four_times_as_large_gets_the_same_rig_and_parts() {
    let (a, b) = (walker(true), walker(false));
    let rigs = [1.0, 4.0].map(|k| {
        find_rig([&draw_at(&a, k), &draw_at(&b, k)], Vec2::ZERO)
            .unwrap_or_else(|e| panic!("no rig at {k}x: {e}"))
    });
    assert_eq!(rigs[0].bones, rigs[1].bones);
    assert_eq!(rigs[0].skeleton.bones, rigs[1].skeleton.bones);
    // Every joint at the same place (in the small figure's pixels, within 2 of them).
    let mut worst: f32 = 0.0;
    for ((name, small), (_, large)) in rigs[0].skeleton.joints.iter().zip(&rigs[1].skeleton.joints)
    {
        for p in 0..2 {
            let e = small[p].distance(large[p] / 4.0);
            assert!(
                e <= 2.0,
                "{name} in pose {p}: {} at 1x, {} at 4x / 4",
                small[p],
                large[p] / 4.0
            );
            worst = worst.max(e);
        }
    }
    // Every pixel of the small figure in the same part as the middle of its 4 x 4 block.
    for p in 0..2 {
        let (small, large) = (&rigs[0].labels[p], &rigs[1].labels[p]);
        let (mut same, mut opaque) = (0, 0);
        for y in 0..small.height() {
            for x in 0..small.width() {
                let s = small.pixel(x, y);
                let l = large.pixel(4 * x + 2, 4 * y + 2);
                if s[3] > 0 && l[3] > 0 {
                    opaque += 1;
                    same += usize::from(s == l);
                }
            }
        }
        let share = same as f32 / opaque as f32;
        assert!(
            share >= 0.95,
            "pose {p}: {share:.3} of pixels in the same part (worst joint {worst:.2} px)"
        );
    }
}

#[test]
fn the_found_rig_is_written_as_a_commented_skeleton_that_parses_uncommented() {
    let (a, b) = (draw(&walker(true)), draw(&walker(false)));
    let rig = find_rig([&a, &b], Vec2::ZERO).expect("a rig");
    let text = scene_text::skeleton_comment([&a, &b]).expect("a comment");
    assert!(text.lines().all(|l| l.starts_with('#')), "{text}");
    let uncommented: String = text
        .lines()
        .skip_while(|l| *l != "# [actor.skeleton]")
        .map(|l| format!("{}\n", &l[2..]))
        .collect();
    let value: toml::Value = toml::from_str(&uncommented).expect("valid TOML");
    let skeleton = &value["actor"]["skeleton"];
    for (name, [pa, pb]) in &rig.skeleton.joints {
        let at = &skeleton["joints"][name.as_str()];
        for (p, q) in [pa, pb].into_iter().enumerate() {
            let x = at[p][0]
                .as_float()
                .or(at[p][0].as_integer().map(|i| i as f64));
            assert_eq!(x, Some(q.x.round() as f64), "{name}: {uncommented}");
        }
    }
    let bones = skeleton["bones"].as_array().expect("bones");
    assert_eq!(bones.len(), rig.skeleton.bones.len());
    // A bar has no rig, so nothing is written.
    let mut bar = Pixmap::new(80, 30);
    capsule(&mut bar, v(10.0, 15.0), v(70.0, 15.0), 6.0, LEG);
    assert_eq!(scene_text::skeleton_comment([&bar, &bar]), None);
}

#[test]
fn arms_that_stretch_between_the_poses_leave_the_rig_to_the_legs_and_trunk() {
    let a = walker(true);
    let mut b = walker(false);
    // Pose B's arms 0.6 as long: no turn of pose A's arms draws them (a rig with arms is
    // refused as stretched).
    for arm in &mut b.arms {
        for j in arm.iter_mut() {
            *j = b.neck + (*j - b.neck) * 0.6;
        }
    }
    let rig = find_rig([&draw(&a), &draw(&b)], Vec2::ZERO).expect("a rig of legs and trunk");
    assert!(
        rig.bones.iter().all(|n| !n.contains("arm")),
        "{:?}",
        rig.bones
    );
    assert!(
        rig.bones.iter().any(|n| n == "near_thigh"),
        "{:?}",
        rig.bones
    );
}
