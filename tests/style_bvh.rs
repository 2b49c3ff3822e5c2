//! BVH parsing and forward kinematics on the two shared motion-capture files, and malformed
//! inputs that must give clear errors with line numbers, never a panic.

use inbetween::style::bvh::{self, Channel};
use inbetween::style::fk::{Figure, Pose};
use inbetween::style::values::{BodyJoints, StyleKind, style_values};
use proptest::prelude::*;

fn mocap(name: &str) -> Option<bvh::Motion> {
    let dir = testkit::shared_data()?;
    Some(bvh::load(&dir.join("public/mocap").join(name)).expect("shared BVH parses"))
}

#[test]
fn walking_file_has_31_joints_994_frames_at_120_fps() {
    let Some(m) = mocap("131_01.bvh") else { return };
    assert_eq!(m.skeleton.joints.len(), 31);
    assert_eq!(m.frame_count(), 994);
    assert_eq!(m.fps(), 120);
    assert_eq!(m.skeleton.values_per_frame, 6 + 30 * 3);
    // The shoulders list their rotations in a different order than the legs.
    let shoulder = &m.skeleton.joints[m.skeleton.find("LeftShoulder").unwrap()];
    assert_eq!(shoulder.channels[1], Channel::Rotation(bvh::Axis::X));
    let hip = &m.skeleton.joints[m.skeleton.find("LeftHip").unwrap()];
    assert_eq!(hip.channels[1], Channel::Rotation(bvh::Axis::Y));
}

#[test]
fn boxing_file_has_21_joints_3069_frames_at_100_fps() {
    let Some(m) = mocap("Boxing_Toes.bvh") else {
        return;
    };
    assert_eq!(m.skeleton.joints.len(), 21);
    assert_eq!(m.frame_count(), 3069);
    assert_eq!(m.fps(), 100);
    let ends: usize = m.skeleton.joints.iter().map(|j| j.end_sites.len()).sum();
    assert_eq!(ends, 5, "head, two wrists, two toes");
}

#[test]
fn forward_kinematics_keeps_bone_lengths_and_stands_the_boxer_upright() {
    let Some(m) = mocap("Boxing_Toes.bvh") else {
        return;
    };
    let sk = &m.skeleton;
    let mut fig = Figure::new(sk);
    let mut pose = Pose::rest(sk);
    for n in [0, 1000, 2500] {
        pose.set_frame(sk, m.frame(n));
        fig.solve(sk, &pose);
        for (j, joint) in sk.joints.iter().enumerate().skip(1) {
            let p = joint.parent.unwrap();
            let len = (fig.joints[j] - fig.joints[p]).norm();
            assert!(
                (len - joint.offset.norm()).abs() < 1e-9,
                "bone {} frame {n}",
                joint.name
            );
        }
    }
    pose.set_frame(sk, m.frame(0));
    fig.solve(sk, &pose);
    let head = fig.joints[sk.find("Head").unwrap()];
    let foot = fig.joints[sk.find("LeftAnkle").unwrap()];
    // Head above the feet by roughly the rest skeleton's height (legs 85 + trunk 64 units).
    assert!(
        head.y - foot.y > 120.0 && head.y - foot.y < 170.0,
        "{}",
        head.y - foot.y
    );
}

#[test]
fn style_values_have_physical_ranges_on_both_skeletons() {
    for (name, lo, hi) in [("131_01.bvh", 10.0, 40.0), ("Boxing_Toes.bvh", 60.0, 200.0)] {
        let Some(m) = mocap(name) else { return };
        let body = BodyJoints::find(&m.skeleton).unwrap();
        let kinds = [
            StyleKind::Height,
            StyleKind::Reach,
            StyleKind::Stride,
            StyleKind::Speed,
        ];
        let v = style_values(&m, &kinds, &body);
        let column = |k: usize| v.chunks_exact(4).map(move |r| r[k]);
        let (hmin, hmax) = column(0).fold((f64::MAX, f64::MIN), |a, x| (a.0.min(x), a.1.max(x)));
        assert!(
            hmin > lo * 0.3 && hmax < hi * 1.5,
            "{name}: height {hmin}..{hmax}"
        );
        assert!(hmax - hmin > 0.05 * hmax, "{name}: height varies");
        assert!(column(1).all(|r| r >= 0.0));
        assert!(column(3).all(|s| s >= 0.0 && s.is_finite()));
    }
}

const SMALL: &str = "HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Knee
  {
    OFFSET 0 -1 0
    CHANNELS 3 Xrotation Yrotation Zrotation
    End Site
    {
      OFFSET 0 -1 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.5
0 2 0 0 0 0 90 0 0
1 2 0 0 0 0 0 0 0
";

#[test]
fn a_small_file_gives_the_expected_positions() {
    let m = bvh::parse(SMALL).unwrap();
    assert_eq!(m.frame_count(), 2);
    let mut fig = Figure::new(&m.skeleton);
    fig.solve(&m.skeleton, &Pose::from_frame(&m.skeleton, m.frame(0)));
    // The knee bends 90 degrees about x: the tip points along +z... rotated -y by +90 about x.
    let tip = fig.tips[0].1;
    assert!(
        (tip - nalgebra::Vector3::new(0.0, 1.0, -1.0)).norm() < 1e-9,
        "{tip:?}"
    );
}

fn error_of(text: &str) -> bvh::ParseError {
    bvh::parse(text).expect_err("malformed input must fail")
}

#[test]
fn truncated_file_names_the_line_and_the_missing_frames() {
    let cut = &SMALL[..SMALL.len() - "1 2 0 0 0 0 0 0 0\n".len()];
    let e = error_of(cut);
    assert!(e.what.contains("after 1 of 2 frames"), "{e}");
    assert_eq!(e.line, 19);
    let e = error_of(&SMALL[..60]);
    assert!(e.what.contains("file ends early"), "{e}");
}

#[test]
fn wrong_channel_count_is_reported_on_its_line() {
    let e = error_of(&SMALL.replace("CHANNELS 3 Xrotation", "CHANNELS 4 Xrotation"));
    assert_eq!(e.line, 9);
    assert!(e.what.contains("3 or 6"), "{e}");
    let e = error_of(&SMALL.replace(
        "CHANNELS 3 Xrotation Yrotation Zrotation",
        "CHANNELS 3 Xrotation Yrotation",
    ));
    assert_eq!(e.line, 9, "{e}");
    let e = error_of(&SMALL.replace("1 2 0 0 0 0 0 0 0", "1 2 0 0 0 0 0 0"));
    assert_eq!(e.line, 20);
    assert!(
        e.what.contains("8 values") && e.what.contains("needs 9"),
        "{e}"
    );
}

#[test]
fn non_numeric_motion_data_and_zero_frames_are_errors() {
    let e = error_of(&SMALL.replace("1 2 0 0 0 0 0 0 0", "1 2 0 zero 0 0 0 0 0"));
    assert_eq!(e.line, 20);
    assert!(e.what.contains("`zero` is not a number"), "{e}");
    let e = error_of(&SMALL.replace("Frames: 2", "Frames: 0"));
    assert_eq!(e.line, 17);
    assert!(e.what.contains("zero frames"), "{e}");
    let e = error_of(&SMALL.replace("0 2 0 0 0 0 90", "0 2 0 0 0 0 NaN"));
    assert!(e.what.contains("not a number"), "{e}");
}

#[test]
fn load_names_the_file() {
    let dir = std::env::temp_dir().join(format!("inbetween-bvh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.bvh");
    std::fs::write(&path, SMALL.replace("Frames: 2", "Frames: 0")).unwrap();
    let msg = bvh::load(&path).unwrap_err().to_string();
    assert!(msg.contains("bad.bvh") && msg.contains("line 17"), "{msg}");
    std::fs::remove_dir_all(&dir).ok();
}

proptest! {
    #[test]
    fn malformed_inputs_never_panic(cut in 0usize..SMALL.len(), byte in 0u8..128, at in 0usize..SMALL.len()) {
        let mut text = SMALL.as_bytes()[..cut].to_vec();
        if at < text.len() { text[at] = byte; }
        let text = String::from_utf8_lossy(&text);
        if let Err(e) = bvh::parse(&text) {
            prop_assert!(e.line >= 1 || text.trim().is_empty());
        }
    }

    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,400}") {
        let _ = bvh::parse(&text);
    }
}
