//! The editor's tools for what is prepared, driven in process with scripted input (the
//! window test drives the same editor with xdotool):
//! - J holds a character in pose A, then pose B; a joint dragged there is saved, after the
//!   character has prepared with it, as exactly the picture pixels it was dragged to, in
//!   that pose's entry, with every comment kept; the correspondences it makes are the ones
//!   drawn; undo brings the old joint and the old correspondences back.
//! - M on a photo without alpha draws a matte rectangle; the saved `matte.rect` is the one
//!   drawn, and the cut-out follows it: what lies outside the new rectangle shows the
//!   backdrop, not the picture; a rectangle that cannot be matted (the photo broke on
//!   disk) is not saved and the last cut-out plays on.

use glam::Vec2;
use inbetween::author::editor::{Editor, Input, Keys};
use testkit::{TempDir, scene_copy};

#[path = "support/editor_steps.rs"]
mod editor_steps;
use editor_steps::{drag, mouse, settle};

const OUT: (u32, u32) = (960, 540);

fn copy_scene(name: &str, tag: &str) -> TempDir {
    scene_copy(name, tag).unwrap()
}

fn keys(keys: Keys) -> Input {
    Input {
        keys,
        ..Input::default()
    }
}

/// The demo with a commented skeleton on the robot (joints sorted by name: foot, hip,
/// neck).
const SKELETON: &str = "correspondence = \"skeleton\"   # bones decide the correspondences\n\
\n\
# The robot's skeleton: [pose A, pose B] per joint, in each pose's picture pixels.\n\
[actor.skeleton]\n\
joints = { neck = [[48, 40], [48, 40]], hip = [[48, 84], [48, 84]], foot = [[40, 124], [58, 124]] }   # three joints\n\
bones = [[\"neck\", \"hip\"], [\"hip\", \"foot\"]]\n";

fn comment_lines(text: &str) -> Vec<&str> {
    text.lines()
        .filter_map(|l| l.find('#').map(|k| &l[k..]))
        .collect()
}

#[test]
fn a_joint_dragged_in_pose_a_or_b_is_saved_where_it_was_dropped() {
    let dir = copy_scene("demo", "edit-joints");
    let file = dir.path().join("scene.toml");
    let original = std::fs::read_to_string(&file).unwrap() + SKELETON;
    std::fs::write(&file, &original).unwrap();
    let mut editor = Editor::open(&file, OUT).unwrap();
    let mut buffer = vec![0u32; (OUT.0 * OUT.1) as usize];
    let px = |editor: &Editor| editor.to_screen(Vec2::ONE) - editor.to_screen(Vec2::ZERO);
    let (view, robot_scale) = (px(&editor).x, 1.15f32);

    // Select the robot, pause, and look at a mid-phase frame with the correspondences.
    let robot = editor.to_screen(Vec2::new(196.0 + 55.0, 96.0 + 70.0));
    editor.frame(&mouse(robot, true), 0.0, &mut buffer);
    editor.frame(&mouse(robot, false), 0.0, &mut buffer);
    for input in [
        keys(Keys {
            pause: true,
            ..Keys::default()
        }),
        keys(Keys {
            overlay: true,
            ..Keys::default()
        }),
    ] {
        editor.frame(&input, 0.0, &mut buffer);
    }
    for _ in 0..7 {
        editor.frame(
            &keys(Keys {
                step: 1,
                ..Keys::default()
            }),
            0.0,
            &mut buffer,
        );
    }
    let before = buffer.clone();

    // J: pose A. Drag the hip (joint 1) 20 picture pixels right and 10 down.
    let hold = keys(Keys {
        pose_view: true,
        ..Keys::default()
    });
    editor.frame(&hold, 0.0, &mut buffer);
    let hip_a = editor.joint_position(2, 1, 0).expect("the hip is drawn");
    let step = view * robot_scale;
    drag(
        &mut editor,
        &mut buffer,
        hip_a,
        hip_a + Vec2::new(20.0, 10.0) * step,
    );
    assert!(editor.is_preparing(), "the drop starts preparing the robot");
    assert_eq!(
        std::fs::read_to_string(&file).unwrap(),
        original,
        "nothing is saved before the robot has prepared"
    );
    settle(&mut editor, &mut buffer);
    let saved = std::fs::read_to_string(&file).unwrap();
    assert!(
        saved.contains("hip = [[68, 94], [48, 84]]"),
        "pose A's hip is where it was dropped:\n{saved}"
    );

    // J again: pose B. Drag the foot (joint 0) 6 pixels left.
    editor.frame(&hold, 0.0, &mut buffer);
    let foot_b = editor.joint_position(2, 0, 1).expect("the foot is drawn");
    drag(
        &mut editor,
        &mut buffer,
        foot_b,
        foot_b - Vec2::new(6.0, 0.0) * step,
    );
    settle(&mut editor, &mut buffer);
    let saved = std::fs::read_to_string(&file).unwrap();
    assert!(
        saved.contains("foot = [[40, 124], [52, 124]]"),
        "pose B's foot is where it was dropped:\n{saved}"
    );
    assert_eq!(
        saved,
        original
            .replace("hip = [[48, 84], [48, 84]]", "hip = [[68, 94], [48, 84]]")
            .replace(
                "foot = [[40, 124], [58, 124]]",
                "foot = [[40, 124], [52, 124]]"
            ),
        "only the two positions changed"
    );
    assert_eq!(comment_lines(&saved), comment_lines(&original));
    assert_eq!(editor.stats().saves, 2);

    // Back to playing, paused at the same frame: the new joints made new correspondences.
    editor.frame(&hold, 0.0, &mut buffer);
    let after = buffer.clone();
    let changed = before.iter().zip(&after).filter(|(a, b)| a != b).count();
    assert!(
        changed > 200,
        "the in-between and its correspondences changed ({changed} pixels)"
    );

    // Undo twice: the file is the original again, and once the robot has prepared from it
    // the frame is the one before the drags (but for the status text at the top).
    for _ in 0..2 {
        editor.frame(
            &keys(Keys {
                undo: true,
                ..Keys::default()
            }),
            0.0,
            &mut buffer,
        );
        settle(&mut editor, &mut buffer);
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), original);
    let panel = 130 * OUT.0 as usize;
    let restored = before[panel..]
        .iter()
        .zip(&buffer[panel..])
        .filter(|(a, b)| a != b)
        .count();
    assert_eq!(restored, 0, "undo brings the old correspondences back");
}

/// Share of pixels in the output rectangle `lo..hi` that show the matte mode's backdrop.
fn backdrop_share(buffer: &[u32], lo: Vec2, hi: Vec2) -> f64 {
    let (mut backdrop, mut all) = (0usize, 0usize);
    for y in lo.y as usize..hi.y as usize {
        for x in lo.x as usize..hi.x as usize {
            let p = buffer[y * OUT.0 as usize + x];
            let (r, g, b) = ((p >> 16) & 255, (p >> 8) & 255, p & 255);
            all += 1;
            backdrop +=
                usize::from(r.abs_diff(40) <= 2 && g.abs_diff(120) <= 2 && b.abs_diff(60) <= 2);
        }
    }
    backdrop as f64 / all.max(1) as f64
}

#[test]
fn a_matte_rectangle_drawn_on_a_photo_is_saved_and_cuts_it_out() {
    let dir = copy_scene("chelsea", "edit-matte");
    let file = dir.path().join("scene.toml");
    let original = std::fs::read_to_string(&file).unwrap();
    let mut editor = Editor::open(&file, OUT).unwrap();
    let mut buffer = vec![0u32; (OUT.0 * OUT.1) as usize];
    let face = editor.to_screen(Vec2::new(250.0, 150.0));
    editor.frame(&mouse(face, true), 0.0, &mut buffer);
    editor.frame(&mouse(face, false), 0.0, &mut buffer);
    editor.frame(
        &keys(Keys {
            matte: true,
            ..Keys::default()
        }),
        0.0,
        &mut buffer,
    );
    // The cat's right half (picture x 260..360, y 60..240) is inside the scene's rectangle
    // [20, 0, 372, 300]: mostly cut-out, little backdrop.
    let right = (
        editor.to_screen(Vec2::new(260.0, 60.0)),
        editor.to_screen(Vec2::new(360.0, 240.0)),
    );
    let share_before = backdrop_share(&buffer, right.0, right.1);
    assert!(share_before < 0.5, "backdrop {share_before:.3} before");

    // Draw a rectangle around the left half only: [20, 0] to [220, 300].
    let (from, to) = (
        editor.to_screen(Vec2::new(20.0, 0.0)),
        editor.to_screen(Vec2::new(220.0, 300.0)),
    );
    drag(&mut editor, &mut buffer, from, to);
    assert!(
        editor.is_preparing(),
        "the rectangle starts matting the photo"
    );
    settle(&mut editor, &mut buffer);
    let saved = std::fs::read_to_string(&file).unwrap();
    assert_eq!(
        saved,
        original.replace(
            "matte = { rect = [20, 0, 372, 300] }",
            "matte = { rect = [20, 0, 200, 300] }"
        )
    );
    let share_after = backdrop_share(&buffer, right.0, right.1);
    assert!(
        share_after > 0.98,
        "outside the new rectangle only the backdrop shows ({share_after:.3}, was {share_before:.3})"
    );

    // The photo is broken on disk meanwhile: a new rectangle cannot be matted, so it is
    // not saved, and the last cut-out keeps playing.
    std::fs::write(dir.path().join("chelsea.png"), b"not a picture any more").unwrap();
    let (from, to) = (
        editor.to_screen(Vec2::new(30.0, 10.0)),
        editor.to_screen(Vec2::new(300.0, 290.0)),
    );
    drag(&mut editor, &mut buffer, from, to);
    settle(&mut editor, &mut buffer);
    assert_eq!(std::fs::read_to_string(&file).unwrap(), saved, "not saved");
    let share_kept = backdrop_share(&buffer, right.0, right.1);
    assert!(
        share_kept > 0.98,
        "the last cut-out plays on ({share_kept:.3})"
    );

    // A click without a drag explains and saves nothing.
    editor.frame(&mouse(face, true), 0.0, &mut buffer);
    editor.frame(&mouse(face, false), 0.0, &mut buffer);
    assert!(!editor.is_preparing());
    assert_eq!(std::fs::read_to_string(&file).unwrap(), saved);
    editor.close();
    assert_eq!(editor.stats().saves, 1);
}
