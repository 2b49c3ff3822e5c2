//! Key-pose sequences end to end: each shared toon character's eight walk drawings become a
//! scene with `new --poses` (a loop), `export` writes 3 s of it at 30 fps as exactly 90
//! PNGs, and every step is continuous: no frame-to-frame change is more than 1.5 times the
//! median one, at the pose boundaries (where one step hands over to the next) as anywhere.

use std::path::{Path, PathBuf};
use std::process::Command;

use inbetween::content::scene::SceneLoader;
use inbetween::content::scene::motion::{MotionState, Rates};
use inbetween::runtime::Loader;
use testkit::{TempDir, run_ok, shared_data};

fn inbetween() -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_inbetween"));
    cmd.env("DISPLAY", "");
    cmd
}

/// The shared toon characters: folder and file prefix of their walk drawings.
const WALKS: [(&str, &str); 4] = [
    ("robot", "robot"),
    ("zombie", "zombie"),
    ("female_adventurer", "femaleAdventurer"),
    ("male_adventurer", "maleAdventurer"),
];

/// The largest frame-to-frame change allowed, as a multiple of the median one.
const MAX_CHANGE_OVER_MEDIAN: f64 = 1.5;

/// `inbetween new SCENE_DIR --poses` on the eight walk drawings `{prefix}_walk0..7.png` of
/// the folder `walk`: a scene that loops them.
fn new_walk_loop(walk: &Path, prefix: &str, scene_dir: &Path) {
    let poses: Vec<PathBuf> = (0..8)
        .map(|k| walk.join(format!("{prefix}_walk{k}.png")))
        .collect();
    run_ok(
        inbetween()
            .arg("new")
            .arg(scene_dir)
            .arg("--poses")
            .args(&poses),
    );
}

/// Mean absolute difference per channel (straight RGBA) of two frames.
fn change(a: &image::RgbaImage, b: &image::RgbaImage) -> f64 {
    let sum: u64 = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(x, y)| x.abs_diff(*y) as u64)
        .sum();
    sum as f64 / a.as_raw().len() as f64
}

fn frames(dir: &Path) -> Vec<PathBuf> {
    let mut names: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .collect();
    names.sort();
    names
}

#[test]
fn an_eight_pose_walk_loop_exports_90_continuous_frames() {
    let Some(data) = shared_data() else {
        return;
    };
    for (folder, prefix) in WALKS {
        let tmp = TempDir::new("pose-sequence").unwrap();
        let scene_dir = tmp.path().join("walk");
        new_walk_loop(&data.join("registry/toon").join(folder), prefix, &scene_dir);
        let scene = scene_dir.join("scene.toml");
        let text = std::fs::read_to_string(&scene).unwrap();
        assert!(text.contains("cycle = \"loop\""), "{text}");
        let out = tmp.path().join("frames");
        run_ok(
            inbetween()
                .arg("export")
                .arg(&scene)
                .args(["--seconds", "3", "-o"])
                .arg(&out),
        );
        let files = frames(&out);
        assert_eq!(files.len(), 90, "{folder}: 3 s at 30 fps");

        // Where the walk is at each frame, to find the frames either side of a pose.
        let content = SceneLoader::default().load(&scene).unwrap();
        let rates = Rates {
            scene: 30,
            play: 30,
        };
        let mut state = MotionState::new(content.motions(), rates, 1);
        let position: Vec<f64> = (0..90)
            .map(|n| state.sample(content.motions(), n).poses[0])
            .collect();
        assert!(
            (position[30] - 8.0).abs() < 1e-9,
            "{folder}: one cycle of eight poses a second ({})",
            position[30]
        );

        let pictures: Vec<image::RgbaImage> = files
            .iter()
            .map(|f| image::open(f).unwrap().to_rgba8())
            .collect();
        let changes: Vec<f64> = pictures.windows(2).map(|w| change(&w[0], &w[1])).collect();
        let mut sorted = changes.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        assert!(median > 0.0, "{folder}: the walk moves");
        let boundaries: Vec<usize> = (0..89)
            .filter(|&n| position[n].floor() != position[n + 1].floor())
            .collect();
        assert!(boundaries.len() >= 20, "{folder}: 24 poses passed in 3 s");
        let at_poses = boundaries.iter().map(|&n| changes[n]).fold(0.0, f64::max);
        let largest = changes.iter().copied().fold(0.0, f64::max);
        println!(
            "{folder}: 90 frames, median change {median:.3}, largest {largest:.3} ({:.2} x), \
             largest across a pose {at_poses:.3} ({:.2} x), {} pose boundaries",
            largest / median,
            at_poses / median,
            boundaries.len()
        );
        assert!(
            at_poses <= MAX_CHANGE_OVER_MEDIAN * median,
            "{folder}: a jump at a pose: {at_poses} vs median {median}"
        );
        assert!(
            largest <= MAX_CHANGE_OVER_MEDIAN * median,
            "{folder}: a jump: {largest} vs median {median} ({changes:?})"
        );
    }
}

#[test]
fn eval_of_a_loop_scores_the_triplets_across_its_seam() {
    let Some(data) = shared_data() else {
        return;
    };
    let tmp = TempDir::new("pose-sequence-eval").unwrap();
    let json = tmp.path().join("report.json");
    let walk = data.join("registry/toon/robot");
    run_ok(
        inbetween()
            .arg("eval")
            .arg(&walk)
            .args(["--glob", "*walk*", "--motion", "direct", "--cycle", "loop"])
            .arg("--json")
            .arg(&json),
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let triplets = report["triplets"].as_array().unwrap();
    let names = |t: &serde_json::Value| {
        ["first", "middle", "last"].map(|k| t[k].as_str().unwrap().to_string())
    };
    assert_eq!(triplets.len(), 8, "eight poses round: eight triplets");
    assert_eq!(
        names(&triplets[6]),
        ["robot_walk6.png", "robot_walk7.png", "robot_walk0.png"].map(String::from)
    );
    assert_eq!(
        names(&triplets[7]),
        ["robot_walk7.png", "robot_walk0.png", "robot_walk1.png"].map(String::from)
    );
}

#[test]
fn the_editor_plays_a_walk_loop_and_saves_it_with_every_pose() {
    use glam::Vec2;
    use inbetween::author::editor::{Editor, Input};
    use inbetween::scene::{ActorKind, Cycle};

    let Some(data) = shared_data() else {
        return;
    };
    let tmp = TempDir::new("pose-sequence-edit").unwrap();
    let scene_dir = tmp.path().join("walk");
    new_walk_loop(&data.join("registry/toon/zombie"), "zombie", &scene_dir);
    let file = scene_dir.join("scene.toml");
    let before = inbetween::scene::load(&file).unwrap();
    let at = before.actors[0].at;

    let out = (960, 540);
    let mut editor = Editor::open(&file, out).unwrap();
    let mut buffer = vec![0u32; (out.0 * out.1) as usize];
    // It plays: a quarter of a second on, the walk has moved.
    editor.frame(&Input::default(), 0.0, &mut buffer);
    let first = buffer.clone();
    for _ in 0..8 {
        editor.frame(&Input::default(), 1.0 / 30.0, &mut buffer);
    }
    assert_ne!(first, buffer, "the walk plays in the editor");

    // Drag the character 40 canvas pixels right: the move is saved, the poses kept.
    let mouse = |p: Vec2, left: bool| Input {
        mouse: Some(p),
        left,
        ..Input::default()
    };
    let from = editor.to_screen(at + Vec2::new(48.0, 64.0));
    let to = editor.to_screen(at + Vec2::new(88.0, 64.0));
    for k in 0..=8 {
        editor.frame(
            &mouse(from.lerp(to, k as f32 / 8.0), true),
            0.0,
            &mut buffer,
        );
    }
    editor.frame(&mouse(to, false), 0.0, &mut buffer);
    let after = inbetween::scene::load(&file).unwrap();
    let moved = after.actors[0].at - at;
    assert!(
        (moved.x - 40.0).abs() <= 1.0 && moved.y.abs() <= 1.0,
        "moved by {moved}"
    );
    let (ActorKind::Character(was), ActorKind::Character(now)) =
        (&before.actors[0].kind, &after.actors[0].kind)
    else {
        panic!("a character");
    };
    assert_eq!(now.poses, was.poses, "every pose kept, in order");
    assert_eq!(now.poses.len(), 8);
    assert_eq!(now.cycle, Cycle::Loop);
}

#[test]
fn a_retarget_drives_a_walk_loop_through_its_whole_cycle() {
    use inbetween::content::scene::RETARGET_FILE;

    let Some(data) = shared_data() else {
        return;
    };
    let tmp = TempDir::new("pose-sequence-retarget").unwrap();
    let scene_dir = tmp.path().join("walk");
    new_walk_loop(&data.join("registry/toon/robot"), "robot", &scene_dir);
    let file = scene_dir.join("scene.toml");
    let content = SceneLoader::default().load(&file).unwrap();
    // A CSV column rising from 2 to 5 over 121 rows: its range maps onto the whole cycle,
    // pose 0 to pose 0 again eight poses on (not just pose A to pose B). The first half is
    // checked, well before the looped series' seam cross-fade.
    let mut csv = String::from("frame,x\n");
    for k in 0..=120 {
        csv += &format!("{k},{}\n", 2.0 + 3.0 * k as f64 / 120.0);
    }
    std::fs::write(scene_dir.join("walk.csv"), csv).unwrap();
    let retarget = scene_dir.join(RETARGET_FILE);
    std::fs::write(
        &retarget,
        "[stride]\ncomponent = \"robot_walk0\"\nlayer = \"all\"\nsource = \"walk.csv\"\ncolumn = \"x\"\n",
    )
    .unwrap();
    let driven = content.retargeted(&retarget).unwrap();
    let rates = Rates {
        scene: 30,
        play: 30,
    };
    let mut state = MotionState::new(driven.motions(), rates, 1);
    for n in 0..=60u64 {
        let phase = state.sample(driven.motions(), n).layers.phases[0];
        let want = 8.0 * n as f64 / 120.0;
        assert!((phase - want).abs() < 1e-9, "frame {n}: {phase} vs {want}");
    }
}

#[test]
fn every_step_is_fitted_once_and_the_model_file_serves_the_next_run() {
    let Some(data) = shared_data() else {
        return;
    };
    let tmp = TempDir::new("pose-sequence-model").unwrap();
    let scene_dir = tmp.path().join("walk");
    new_walk_loop(
        &data.join("registry/toon/male_adventurer"),
        "maleAdventurer",
        &scene_dir,
    );
    let scene = scene_dir.join("scene.toml");
    let render = |name: &str| {
        let out = run_ok(
            inbetween()
                .arg("render")
                .arg(&scene)
                .args(["--phase", "0.3", "-o"])
                .arg(tmp.path().join(name)),
        );
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let first = render("first.png");
    assert!(first.contains("fitted 8 component(s)"), "{first}");
    let second = render("second.png");
    assert!(second.contains("using the fitted model"), "{second}");
    let read = |name: &str| std::fs::read(tmp.path().join(name)).unwrap();
    assert_eq!(read("first.png"), read("second.png"), "the same in-between");
}
