//! Per-bone rigid key-motions: an arm of two components (upper arm, forearm) hanging on
//! two bones that share the elbow. Each component's field is fitted by the regression;
//! in every key-motion both components put the elbow at the same place (the skeleton's
//! forward kinematics), limbs keep their length, and following each component's own global
//! similarity instead pulls the elbow apart by several pixels (4.7 here).

use glam::Vec2;
use inbetween::keymotion::{AttachedBone, Interpolation, KeyMotions, SkeletonMotion, key_motions};
use inbetween::regress::{FieldSettings, SamplerSettings, fit_displacement_field};
use nalgebra::{Point2, Rotation2};

/// The outline of a limb of `width` from `from` to `to` (along x), one point per pixel.
fn limb_outline(from: f64, to: f64, width: f64) -> Vec<Point2<f64>> {
    let h = width / 2.0;
    let corners = [(from, -h), (to, -h), (to, h), (from, h)];
    let mut out = Vec::new();
    for k in 0..4 {
        let (a, b) = (corners[k], corners[(k + 1) % 4]);
        let steps = ((b.0 - a.0).abs() + (b.1 - a.1).abs()).ceil() as usize;
        for i in 0..steps {
            let t = i as f64 / steps as f64;
            out.push(Point2::new(a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t));
        }
    }
    out
}

const SHOULDER: Point2<f64> = Point2::new(0.0, 0.0);
const ELBOW: Point2<f64> = Point2::new(40.0, 0.0);
const WRIST: Point2<f64> = Point2::new(70.0, 0.0);
const UPPER_TURN: f64 = 1.3;
const FORE_TURN: f64 = -2.0;

/// Pose B: the upper arm turns about the shoulder, the forearm about the elbow on top.
fn upper_b(u: &Point2<f64>) -> Point2<f64> {
    SHOULDER + Rotation2::new(UPPER_TURN) * (u - SHOULDER)
}

fn fore_b(u: &Point2<f64>) -> Point2<f64> {
    upper_b(&ELBOW) + Rotation2::new(UPPER_TURN + FORE_TURN) * (u - ELBOW)
}

fn skeleton() -> SkeletonMotion {
    SkeletonMotion::new(
        vec![
            [SHOULDER, upper_b(&SHOULDER)],
            [ELBOW, upper_b(&ELBOW)],
            [WRIST, fore_b(&WRIST)],
        ],
        vec![[0, 1], [1, 2]],
    )
    .unwrap()
}

/// Key-motions of one limb, with the elbow added as a one-point piece so its image can be
/// read back from every key-motion.
fn limb_key_motions(
    outline: &[Point2<f64>],
    pose_b: fn(&Point2<f64>) -> Point2<f64>,
    bone: Option<AttachedBone>,
) -> KeyMotions {
    let targets: Vec<Point2<f64>> = outline.iter().map(pose_b).collect();
    let settings = FieldSettings {
        sampler: SamplerSettings {
            burn_in: 1000,
            samples: 2000,
            seed: 4,
            ..SamplerSettings::default()
        },
        ..FieldSettings::default()
    };
    let field = fit_displacement_field(outline, &targets, &settings).unwrap();
    let f32s = |p: &Point2<f64>| Vec2::new(p.x as f32, p.y as f32);
    let pieces = vec![outline.iter().map(f32s).collect(), vec![f32s(&ELBOW)]];
    key_motions(&pieces, &field, Interpolation::Rigid, bone.as_ref()).unwrap()
}

fn elbow_gaps(upper: &KeyMotions, fore: &KeyMotions) -> Vec<f32> {
    upper
        .contours
        .iter()
        .zip(&fore.contours)
        .map(|(u, f)| u[1].control(0).distance(f[1].control(0)))
        .collect()
}

#[test]
fn components_on_neighbouring_bones_stay_stitched_at_their_joint() {
    let skeleton = skeleton();
    let upper_outline = limb_outline(-5.0, 44.0, 12.0);
    let fore_outline = limb_outline(36.0, 74.0, 9.0);
    let on = |bone| {
        Some(AttachedBone {
            skeleton: skeleton.clone(),
            bone,
        })
    };
    let upper = limb_key_motions(&upper_outline, upper_b, on(0));
    let fore = limb_key_motions(&fore_outline, fore_b, on(1));
    for (i, (gap, s)) in elbow_gaps(&upper, &fore)
        .iter()
        .zip(&upper.phases)
        .enumerate()
    {
        assert!(*gap < 1e-3, "key-motion {i}: the elbows are {gap} px apart");
        let joint = skeleton.joints_at(*s)[1];
        let at = upper.contours[i][1].control(0);
        assert!(
            (at - Vec2::new(joint.x as f32, joint.y as f32)).length() < 1e-3,
            "key-motion {i}: the elbow is off the skeleton's"
        );
        // The forearm stays rigid: its far end keeps its distance from the elbow.
        let far = fore.contours[i][0].control(fore_outline.len() / 8);
        let rest = (fore_outline[fore_outline.len() / 8] - ELBOW).norm() as f32;
        assert!(
            (far.distance(at) - rest).abs() < 0.5,
            "key-motion {i}: the forearm stretched ({} vs {rest})",
            far.distance(at)
        );
    }

    // Without the skeleton each limb follows its own global similarity: the elbow tears.
    let upper_free = limb_key_motions(&upper_outline, upper_b, None);
    let fore_free = limb_key_motions(&fore_outline, fore_b, None);
    let worst = elbow_gaps(&upper_free, &fore_free)
        .into_iter()
        .fold(0.0f32, f32::max);
    assert!(
        worst > 3.0,
        "global similarities kept the elbow within {worst} px"
    );
    // Both ways end at pose B.
    let end = upper.end[1].control(0);
    let want = upper_b(&ELBOW);
    assert!((end - Vec2::new(want.x as f32, want.y as f32)).length() < 0.5);
}
