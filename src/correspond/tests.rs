//! Correspondences on synthetic shapes with known answers.

use glam::Vec2;

use super::*;
use crate::raster::Pixmap;
use crate::shape::{Component, Contour, Matte, extract_components, sample_contour};

/// A component from one analytic outline (the matte is not used by correspondences).
fn component(points: Vec<Vec2>) -> Component {
    Component {
        label: None,
        contours: vec![Contour::new(points)],
        matte: Matte::new(1, 1),
    }
}

/// A clockwise-on-screen star-ish blob with no symmetry, `n` vertices, first at angle `start`.
fn blob(n: usize, start: f32, bump_at: Option<f32>) -> Vec<Vec2> {
    (0..n)
        .map(|i| {
            let t = start + i as f32 / n as f32 * std::f32::consts::TAU;
            let r = match bump_at {
                None => 30.0 + 6.0 * (3.0 * t).cos() + 4.0 * (5.0 * t + 0.4).sin(),
                Some(c) => {
                    let d = (t - c + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU)
                        - std::f32::consts::PI;
                    30.0 + 10.0 * (-(d / 0.18).powi(2)).exp()
                }
            };
            Vec2::new(60.0, 60.0) + r * Vec2::new(t.cos(), t.sin())
        })
        .collect()
}

/// Checks that B = similarity(A), outlined from another start point, maps point to point.
fn check_similar_copy(angle: f32, opts: &AlignOptions) {
    let a = component(blob(720, 0.0, None));
    let (scale, shift) = (1.4f32, Vec2::new(35.0, -12.0));
    let centre = Vec2::new(60.0, 60.0);
    let move_b = |p: Vec2| centre + shift + scale * Vec2::from_angle(angle).rotate(p - centre);
    // B starts its outline elsewhere, so the cyclic offset must be found too.
    let b = component(blob(720, 2.1, None).into_iter().map(move_b).collect());
    let anchors = sample_contour(&a.contours[0], 90, 0);
    let pairs = auto_correspond(&anchors, &a, &b, opts);
    assert_eq!(
        pairs.len(),
        anchors.len(),
        "a similar copy needs no stretching"
    );
    let worst = pairs
        .iter()
        .map(|p| p.b.distance(move_b(p.a)))
        .fold(0.0f32, f32::max);
    // Anchors are about 3 px apart on A (4 px on B); sub-sample refinement gets well below.
    assert!(worst < 0.15, "worst point error {worst} px");
    for (k, p) in pairs.iter().enumerate() {
        assert_eq!(p.anchor, k);
    }
}

#[test]
fn rotated_scaled_shifted_copy_maps_point_to_point() {
    let opts = AlignOptions {
        allow_rotation: true,
        ..AlignOptions::default()
    };
    check_similar_copy(0.6, &opts);
}

#[test]
fn scaled_shifted_copy_maps_point_to_point_by_default() {
    check_similar_copy(0.0, &AlignOptions::default());
}

#[test]
fn bump_moved_along_a_circle_is_followed() {
    let (from, to) = (0.5f32, 0.9f32);
    let a = component(blob(720, 0.0, Some(from)));
    let b = component(blob(720, 0.0, Some(to)));
    let anchors = sample_contour(&a.contours[0], 120, 0);
    let opts = AlignOptions {
        allow_rotation: false,
        ..AlignOptions::default()
    };
    let pairs = auto_correspond(&anchors, &a, &b, &opts);
    let centre = Vec2::new(60.0, 60.0);
    let tip = |t: f32| centre + 40.0 * Vec2::new(t.cos(), t.sin());
    let at_tip = pairs
        .iter()
        .min_by(|x, y| x.a.distance(tip(from)).total_cmp(&y.a.distance(tip(from))))
        .unwrap();
    assert!(at_tip.a.distance(tip(from)) < 1.5);
    assert!(
        at_tip.b.distance(tip(to)) < 2.5,
        "bump tip went to {:?}, want {:?}",
        at_tip.b,
        tip(to)
    );
    // The far side of the circle did not move.
    let far = from + std::f32::consts::PI;
    let back = centre + 30.0 * Vec2::new(far.cos(), far.sin());
    let at_back = pairs
        .iter()
        .min_by(|x, y| x.a.distance(back).total_cmp(&y.a.distance(back)))
        .unwrap();
    assert!(at_back.b.distance(at_back.a) < 2.0, "{at_back:?}");
}

/// An anti-aliased picture of the union of thick segments (capsules of radius `r`).
fn capsules(w: u32, h: u32, bones: &[(Vec2, Vec2)], r: f32) -> Pixmap {
    let mut p = Pixmap::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let c = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
            let d = bones
                .iter()
                .map(|&(s, e)| {
                    let t = ((c - s).dot(e - s) / (e - s).length_squared()).clamp(0.0, 1.0);
                    c.distance(s + t * (e - s)) - r
                })
                .fold(f32::INFINITY, f32::min);
            let a = ((0.5 - d).clamp(0.0, 1.0) * 255.0).round() as u8;
            let i = ((y * w + x) * 4) as usize;
            p.data_mut()[i..i + 4].copy_from_slice(&[a, a, a, a]);
        }
    }
    p
}

fn arm_skeleton(wrist_b: Vec2) -> Skeleton2d {
    let joint = |name: &str, a: Vec2, b: Vec2| Joint {
        name: name.into(),
        pose_a: a,
        pose_b: b,
    };
    let (shoulder, elbow, wrist) = (
        Vec2::new(20.0, 50.0),
        Vec2::new(60.0, 50.0),
        Vec2::new(100.0, 50.0),
    );
    let bone = |from: &str, to: &str| BoneSpec {
        from: from.into(),
        to: to.into(),
        component: Some(0),
    };
    Skeleton2d::new(
        vec![
            joint("shoulder", shoulder, shoulder),
            joint("elbow", elbow, elbow),
            joint("wrist", wrist, wrist_b),
        ],
        &[bone("shoulder", "elbow"), bone("elbow", "wrist")],
    )
    .unwrap()
}

#[test]
fn skeleton_maps_a_bent_forearm_rigidly() {
    let (shoulder, elbow, wrist) = (
        Vec2::new(20.0, 50.0),
        Vec2::new(60.0, 50.0),
        Vec2::new(100.0, 50.0),
    );
    let bend = Vec2::from_angle(1.0);
    let wrist_b = elbow + bend.rotate(wrist - elbow);
    let pic_a = capsules(130, 110, &[(shoulder, elbow), (elbow, wrist)], 7.0);
    let pic_b = capsules(130, 110, &[(shoulder, elbow), (elbow, wrist_b)], 7.0);
    let a = &extract_components(&pic_a, None).unwrap()[0];
    let b = &extract_components(&pic_b, None).unwrap()[0];
    let anchors =
        crate::shape::component_anchors(a, crate::shape::AnchorSpacing::Pixels(2.0), 0).unwrap();
    let skeleton = arm_skeleton(wrist_b);
    let pairs = skeleton_correspond(&skeleton, 0, &anchors, b);
    assert_eq!(pairs.len(), anchors.len());
    let (mut forearm, mut upper) = (0, 0);
    for p in &pairs {
        let t = (p.a.x - elbow.x) / (wrist.x - elbow.x);
        if t > 0.3 {
            // On the forearm (or its cap): rotated about the elbow.
            let want = elbow + bend.rotate(p.a - elbow);
            assert!(
                p.b.distance(want) < 0.6,
                "{:?} -> {:?}, want {want:?}",
                p.a,
                p.b
            );
            forearm += 1;
        } else if t < -0.3 {
            // On the upper arm, which did not move.
            assert!(p.b.distance(p.a) < 0.6, "{:?} -> {:?}", p.a, p.b);
            upper += 1;
        }
    }
    assert!(forearm > 20 && upper > 20, "{forearm} {upper}");
}

#[test]
fn skeleton_falls_back_to_the_nearest_outline_point() {
    // Pose B's outline is far from its bone: no normal ray crosses it on the same side.
    let a = component(blob(360, 0.0, None));
    let b = component(
        blob(360, 0.0, None)
            .into_iter()
            .map(|p| p + Vec2::new(500.0, 0.0))
            .collect(),
    );
    let anchors = sample_contour(&a.contours[0], 40, 0);
    let skeleton = arm_skeleton(Vec2::new(100.0, 50.0));
    let pairs = skeleton_correspond(&skeleton, 0, &anchors, &b);
    assert_eq!(pairs.len(), 40);
    let xs = b.contours[0].points().iter().map(|p| p.x);
    let min_x = xs.fold(f32::INFINITY, f32::min);
    for p in &pairs {
        assert!(p.b.x.is_finite() && p.b.x >= min_x - 1e-3);
    }
}

#[test]
fn skeleton_validation_names_the_problem() {
    let j = |name: &str, a: Vec2| Joint {
        name: name.into(),
        pose_a: a,
        pose_b: a,
    };
    let bone = |from: &str, to: &str| BoneSpec {
        from: from.into(),
        to: to.into(),
        component: None,
    };
    let ok = vec![j("hip", Vec2::ZERO), j("knee", Vec2::new(0.0, 20.0))];
    assert!(Skeleton2d::new(ok.clone(), &[bone("hip", "knee")]).is_ok());
    assert_eq!(
        Skeleton2d::new(ok.clone(), &[]),
        Err(SkeletonError::NoBones)
    );

    let mut nan = ok.clone();
    nan[1].pose_b.y = f32::NAN;
    let err = Skeleton2d::new(nan, &[bone("hip", "knee")]).unwrap_err();
    assert!(matches!(
        err,
        SkeletonError::NonFiniteJoint { pose: Pose::B, .. }
    ));
    assert!(err.to_string().contains("`knee`") && err.to_string().contains("pose B"));
    let mut inf = ok.clone();
    inf[0].pose_a.x = f32::INFINITY;
    assert!(Skeleton2d::new(inf, &[bone("hip", "knee")]).is_err());

    let err = Skeleton2d::new(ok.clone(), &[bone("hip", "ankle")]).unwrap_err();
    assert!(err.to_string().contains("`ankle`"), "{err}");

    let mut flat = ok.clone();
    flat[1].pose_b = Vec2::ZERO;
    let err = Skeleton2d::new(flat, &[bone("hip", "knee")]).unwrap_err();
    assert!(
        matches!(err, SkeletonError::ZeroLengthBone { pose: Pose::B, .. }),
        "{err}"
    );

    let mut twice = ok;
    twice.push(j("hip", Vec2::ONE));
    assert_eq!(
        Skeleton2d::new(twice, &[bone("hip", "knee")]),
        Err(SkeletonError::DuplicateJoint("hip".into()))
    );
}

#[test]
fn densely_anchored_piece_is_aligned_on_fewer_samples() {
    let a = component(blob(1440, 0.0, None));
    let shift = Vec2::new(-20.0, 7.0);
    let b = component(
        blob(1440, 1.3, None)
            .into_iter()
            .map(|p| p + shift)
            .collect(),
    );
    let n = 3 * MAX_ALIGN_SAMPLES;
    let anchors = sample_contour(&a.contours[0], n, 0);
    let pairs = auto_correspond(&anchors, &a, &b, &AlignOptions::default());
    assert_eq!(pairs.len(), n, "one pair per anchor when subsampled");
    let worst = pairs
        .iter()
        .map(|p| p.b.distance(p.a + shift))
        .fold(0.0f32, f32::max);
    assert!(worst < 0.3, "worst point error {worst} px");
}

/// A flat opaque picture of `w` x `h` with the pixel rectangles `rs` ([x0, y0, x1, y1]).
fn rectangles(w: u32, h: u32, rs: &[[u32; 4]]) -> Pixmap {
    let mut p = Pixmap::new(w, h);
    for &[x0, y0, x1, y1] in rs {
        for y in y0..y1 {
            for x in x0..x1 {
                let i = ((y * w + x) * 4) as usize;
                p.data_mut()[i..i + 4].copy_from_slice(&[40, 120, 200, 255]);
            }
        }
    }
    p
}

#[test]
fn a_bar_only_pose_b_has_leaves_the_shared_square_in_place() {
    // Pose A: a 40-px square; pose B: the same square and a 60 x 8 bar on its right side.
    // Every anchor of A's square stays within a quarter of its side (the slack where the
    // bar meets the square); none is dragged along the bar, which is B's alone.
    let pa = rectangles(160, 100, &[[30, 30, 70, 70]]);
    let pb = rectangles(160, 100, &[[30, 30, 70, 70], [70, 46, 130, 54]]);
    let a = &extract_components(&pa, None).unwrap()[0];
    let b = &extract_components(&pb, None).unwrap()[0];
    let anchors =
        crate::shape::component_anchors(a, crate::shape::AnchorSpacing::Pixels(2.0), 0).unwrap();
    let pairs = auto_correspond(&anchors, a, b, &AlignOptions::default());
    let worst = pairs
        .iter()
        .map(|p| p.b.distance(p.a))
        .fold(0.0f32, f32::max);
    assert!(worst < 10.0, "an anchor moved {worst} px");
    let on_bar = pairs.iter().filter(|p| p.b.x > 80.0).count();
    assert_eq!(on_bar, 0, "anchors matched along the bar");
}
