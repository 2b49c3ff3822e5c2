//! J in the editor on characters whose scene gives no `[actor.skeleton]`, driven in process
//! with scripted input on figures this test draws, so every joint's true place is known:
//! - `inbetween new` on a two-legged figure, then J: the rig shown in pose A and in pose B
//!   is the figure's own, every joint within 3 px; a joint dragged on it is saved, after the
//!   character has prepared with it, as the whole rig in `[actor.skeleton]` with that joint
//!   where it was dropped; from then on J edits that written skeleton in place.
//! - a figure with no rig to find (a disc) says so in the status line, and a drag there
//!   writes nothing;
//! - a key-pose sequence: `new` says in a comment why it writes no rig; J shows the rig of
//!   the first two poses, and a drag on it is refused by validation (a skeleton gives two
//!   poses), the file left as it was.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use glam::Vec2;
use inbetween::author::editor::{Editor, Input, Keys};
use inbetween::author::new_scene::{CutOut, NewScene, create};
use inbetween::error::InputError;
use inbetween::raster::Pixmap;
use inbetween::scene::{ActorKind, Cycle};
use testkit::TempDir;

#[path = "support/editor_steps.rs"]
mod editor_steps;
use editor_steps::{drag, mouse, settle};

const OUT: (u32, u32) = (960, 540);

#[path = "support/walker.rs"]
mod walker;
use walker::{Figure, SKIN, draw, outlined, truth, v, walker};

/// Makes a scene folder with `inbetween new`'s own code from `pictures` (saved as PNGs).
fn new_scene(tmp: &TempDir, pictures: &[Pixmap], cycle: Cycle) -> PathBuf {
    let poses: Vec<PathBuf> = pictures
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let path = tmp.path().join(format!("pose{k}.png"));
            p.save_png(&path).unwrap();
            path
        })
        .collect();
    let request = NewScene {
        poses,
        cycle,
        props: Vec::new(),
        background: None,
        matte: CutOut::Refuse,
    };
    let dir = tmp.path().join("scene");
    let (file, ()) = create(&dir, &request, false, |_| Ok::<(), InputError>(())).unwrap();
    file
}

fn press_j(editor: &mut Editor, buffer: &mut [u32]) {
    let j = Input {
        keys: Keys {
            pose_view: true,
            ..Keys::default()
        },
        ..Input::default()
    };
    editor.frame(&j, 0.0, buffer);
    // The rig is found on a thread of its own: the window keeps drawing meanwhile.
    let started = Instant::now();
    while editor.is_finding_rig() {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "finding the rig never finished"
        );
        std::thread::sleep(Duration::from_millis(10));
        editor.frame(&Input::default(), 0.0, buffer);
    }
    editor.frame(&Input::default(), 0.0, buffer);
}

/// Clicks the character (actor 0) at picture point `p` of pose A.
fn select(editor: &mut Editor, buffer: &mut [u32], p: Vec2) {
    let at = editor.scene().actors[0].at;
    let m = editor.to_screen(at + p);
    editor.frame(&mouse(m, true), 0.0, buffer);
    editor.frame(&mouse(m, false), 0.0, buffer);
}

fn joint_index(joints: &[(String, Vec2)], name: &str) -> usize {
    joints
        .iter()
        .position(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("no joint {name} in {joints:?}"))
}

/// The worst distance between the joints shown and the figure's true ones (the arms as a
/// pair, either way round), with a report of each.
fn worst_error(shown: &[(String, Vec2)], f: &Figure) -> (f32, String) {
    let mut report = String::new();
    let mut worst: f32 = 0.0;
    let at = |name: &str| shown[joint_index(shown, name)].1;
    for (name, truth) in truth(f) {
        let e = at(name).distance(truth);
        worst = worst.max(e);
        report += &format!("{name}: shown {} true {truth} error {e:.2}\n", at(name));
    }
    let arms = ["near", "far"].map(|s| [at(&format!("{s}_elbow")), at(&format!("{s}_hand"))]);
    let error = |a: [Vec2; 2], t: [Vec2; 2]| a[0].distance(t[0]).max(a[1].distance(t[1]));
    let e = error(arms[0], f.arms[0])
        .max(error(arms[1], f.arms[1]))
        .min(error(arms[0], f.arms[1]).max(error(arms[1], f.arms[0])));
    worst = worst.max(e);
    report += &format!("arms: shown {arms:?} true {:?} error {e:.2}\n", f.arms);
    (worst, report)
}

fn skeleton_of(editor: &Editor) -> Option<inbetween::scene::SkeletonSpec> {
    match &editor.scene().actors[0].kind {
        ActorKind::Character(c) => c.skeleton.clone(),
        ActorKind::Prop(_) => None,
    }
}

#[test]
fn j_shows_the_found_rig_and_a_drag_writes_it_as_the_skeleton() {
    let tmp = TempDir::new("edit-rig").unwrap();
    let (fa, fb) = (walker(true), walker(false));
    let file = new_scene(&tmp, &[draw(&fa), draw(&fb)], Cycle::PingPong);
    let made = std::fs::read_to_string(&file).unwrap();
    assert!(
        made.contains("# [actor.skeleton]"),
        "`new` comments the rig it found:\n{made}"
    );
    let mut editor = Editor::open(&file, OUT).unwrap();
    assert!(skeleton_of(&editor).is_none());
    let mut buffer = vec![0u32; (OUT.0 * OUT.1) as usize];
    select(&mut editor, &mut buffer, v(64.0, 80.0));
    assert!(editor.rig_joints(0, 0).is_empty(), "nothing before J");

    // J: pose A, the found rig, every joint where the figure has it.
    press_j(&mut editor, &mut buffer);
    assert!(
        editor.status().contains("the rig found"),
        "{}",
        editor.status()
    );
    for (pose, figure) in [(0, &fa), (1, &fb)] {
        let (worst, report) = worst_error(&editor.rig_joints(0, pose), figure);
        eprintln!("pose {pose}: worst joint {worst:.2} px from the truth\n{report}");
        assert!(worst <= 3.0, "pose {pose}:\n{report}");
    }
    // Its joints are drawn where they are (pose A's picture stands at the actor's `at`).
    let shown = editor.rig_joints(0, 0);
    let knee = joint_index(&shown, "near_knee");
    let at = editor.scene().actors[0].at;
    let on_screen = editor
        .joint_position(0, knee, 0)
        .expect("the knee is drawn");
    assert!(on_screen.distance(editor.to_screen(at + shown[knee].1)) < 0.01);
    let drawn = buffer
        .iter()
        .filter(|&&px| px == 0x00ff_60ff || px == 0x00c0_40c0)
        .count();
    assert!(drawn > 100, "the found rig is drawn ({drawn} pixels)");

    // Drag the near knee 5 px right and 3 px up: once prepared, the whole rig is saved.
    let step = editor.to_screen(Vec2::ONE) - editor.to_screen(Vec2::ZERO);
    drag(
        &mut editor,
        &mut buffer,
        on_screen,
        on_screen + v(5.0, -3.0) * step,
    );
    assert!(editor.is_preparing(), "the drop starts preparing");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), made);
    settle(&mut editor, &mut buffer);
    let saved = std::fs::read_to_string(&file).unwrap();
    // The table (its comment, header, joints and bones) is all that was added: every line
    // `new` wrote is kept, its commented rig too.
    let start = saved
        .find("\n# The rig `inbetween` found in the two poses, corrected")
        .unwrap_or_else(|| panic!("no found rig table:\n{saved}"));
    let bones = start + saved[start..].find("\nbones = [").unwrap();
    let end = bones + 2 + saved[bones + 1..].find('\n').unwrap();
    assert!(saved[start..end].contains("\n[actor.skeleton]\njoints = {"));
    assert_eq!(
        format!("{}{}", &saved[..start], &saved[end..]),
        made,
        "only the table was added:\n{saved}"
    );
    let written = skeleton_of(&editor).expect("the rig is the scene's skeleton now");
    let reread = inbetween::scene::load(&file).unwrap();
    assert_eq!(
        match &reread.actors[0].kind {
            ActorKind::Character(c) => c.skeleton.clone(),
            ActorKind::Prop(_) => None,
        },
        Some(written.clone()),
        "the file says what the editor holds"
    );
    assert_eq!(written.joints.len(), shown.len());
    for (j, (name, both)) in written.joints.iter().enumerate() {
        assert_eq!(*name, shown[j].0);
        let expect = if j == knee {
            (shown[j].1 + v(5.0, -3.0)).round()
        } else {
            shown[j].1.round()
        };
        assert_eq!(both[0], expect, "{name} in pose A");
    }

    // J: pose B, now on the written skeleton; a drag there moves that joint in place.
    press_j(&mut editor, &mut buffer);
    assert!(
        editor.status().contains("drag a joint to move it"),
        "{}",
        editor.status()
    );
    let foot = joint_index(&editor.rig_joints(0, 1), "far_foot");
    let foot_b = editor.joint_position(0, foot, 1).unwrap();
    drag(
        &mut editor,
        &mut buffer,
        foot_b,
        foot_b + v(-4.0, 0.0) * step,
    );
    settle(&mut editor, &mut buffer);
    let moved = skeleton_of(&editor).unwrap();
    let was = written.joints[foot].1[1];
    assert_eq!(
        moved.joints[foot].1,
        [written.joints[foot].1[0], was - v(4.0, 0.0)]
    );
    let text = std::fs::read_to_string(&file).unwrap();
    assert_eq!(text.matches("[actor.skeleton]").count(), 2, "{text}");
    assert_eq!(editor.stats().saves, 2);
}

#[test]
fn a_figure_without_a_rig_says_so_and_a_drag_writes_nothing() {
    let tmp = TempDir::new("edit-no-rig").unwrap();
    let mut disc = Pixmap::new(96, 96);
    outlined(&mut disc, v(48.0, 48.0), v(48.0, 48.0), 30.0, SKIN);
    let mut moved = Pixmap::new(96, 96);
    outlined(&mut moved, v(52.0, 50.0), v(52.0, 50.0), 30.0, SKIN);
    let file = new_scene(&tmp, &[disc, moved], Cycle::PingPong);
    let made = std::fs::read_to_string(&file).unwrap();
    let mut editor = Editor::open(&file, OUT).unwrap();
    let mut buffer = vec![0u32; (OUT.0 * OUT.1) as usize];
    select(&mut editor, &mut buffer, v(48.0, 48.0));
    press_j(&mut editor, &mut buffer);
    assert!(
        editor.status().contains("no rig found"),
        "{}",
        editor.status()
    );
    assert!(editor.rig_joints(0, 0).is_empty());
    assert!(editor.joint_position(0, 0, 0).is_none());
    press_j(&mut editor, &mut buffer);
    assert!(editor.status().contains("no rig"), "{}", editor.status());
    let at = editor.scene().actors[0].at;
    let centre = editor.to_screen(at + v(48.0, 48.0));
    drag(&mut editor, &mut buffer, centre, centre + v(6.0, 0.0));
    settle(&mut editor, &mut buffer);
    assert!(skeleton_of(&editor).is_none());
    assert!(
        !std::fs::read_to_string(&file)
            .unwrap()
            .contains("[actor.skeleton]")
    );
    assert!(made.contains("name = "));
}

#[test]
fn a_sequence_shows_the_rig_of_its_first_two_poses_and_refuses_to_save_it() {
    let tmp = TempDir::new("edit-rig-sequence").unwrap();
    let (fa, fb) = (walker(true), walker(false));
    let pictures = [draw(&fa), draw(&fb), draw(&fa)];
    let file = new_scene(&tmp, &pictures, Cycle::Loop);
    let made = std::fs::read_to_string(&file).unwrap();
    assert!(
        made.contains("# No rig is written for a key-pose sequence"),
        "`new` says why it writes no rig:\n{made}"
    );
    let mut editor = Editor::open(&file, OUT).unwrap();
    let mut buffer = vec![0u32; (OUT.0 * OUT.1) as usize];
    select(&mut editor, &mut buffer, v(64.0, 80.0));
    press_j(&mut editor, &mut buffer);
    assert!(
        editor.status().contains("key-pose sequence"),
        "{}",
        editor.status()
    );
    let (worst, report) = worst_error(&editor.rig_joints(0, 0), &fa);
    assert!(worst <= 3.0, "{report}");
    let shown = editor.rig_joints(0, 0);
    let knee = joint_index(&shown, "near_knee");
    let from = editor.joint_position(0, knee, 0).unwrap();
    drag(&mut editor, &mut buffer, from, from + v(8.0, 0.0));
    settle(&mut editor, &mut buffer);
    assert!(
        editor.status().contains("not saved") && editor.status().contains("two poses"),
        "{}",
        editor.status()
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), made);
}
