//! `inbetween new`: from two shared toon poses and a tile to a scene that plays at once
//! (frames show the character and the prop moving, nothing blank), and bad use refused
//! with exit code 2 and a message naming the problem.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use inbetween::scene::{self, ActorKind};
use testkit::{TempDir, run_ok, shared_data};

fn inbetween() -> Command {
    Command::new(env!("CARGO_BIN_EXE_inbetween"))
}

fn poses(data: &Path) -> [PathBuf; 2] {
    let dir = data.join("registry/toon/robot");
    [dir.join("robot_walk0.png"), dir.join("robot_walk2.png")]
}

fn new_scene(dir: &Path, data: &Path, extra: &[&str]) -> Output {
    let [a, b] = poses(data);
    inbetween()
        .arg("new")
        .arg(dir)
        .arg("--poses")
        .args([&a, &b])
        .arg("--prop")
        .arg(data.join("registry/tiles/bush.png"))
        .args(extra)
        .output()
        .unwrap()
}

/// The canvas rectangle `[x0, y0, x1, y1)` of each actor (its picture, the larger pose).
fn actor_boxes(scene_file: &Path) -> Vec<(String, [u32; 4])> {
    let scene = scene::load(scene_file).unwrap();
    scene
        .actors
        .iter()
        .map(|a| {
            let picture = match &a.kind {
                ActorKind::Character(c) => c.poses[0].clone(),
                ActorKind::Prop(p) => p.picture.clone(),
            };
            let (w, h) = inbetween::raster::picture_size(&picture).unwrap();
            let (x, y) = (a.at.x.max(0.0) as u32, a.at.y.max(0.0) as u32);
            (a.name.clone(), [x, y, x + w, y + h])
        })
        .collect()
}

/// Pixels of `r` in `frame` that are not the sky colour of the canvas's top-left corner.
fn drawn(frame: &image::RgbaImage, r: [u32; 4]) -> usize {
    let sky = *frame.get_pixel(0, 0);
    (r[1]..r[3].min(frame.height()))
        .flat_map(|y| (r[0]..r[2].min(frame.width())).map(move |x| (x, y)))
        .filter(|&(x, y)| *frame.get_pixel(x, y) != sky)
        .count()
}

/// Pixels of `r` that differ between two frames.
fn changed(a: &image::RgbaImage, b: &image::RgbaImage, r: [u32; 4]) -> usize {
    (r[1]..r[3].min(a.height()))
        .flat_map(|y| (r[0]..r[2].min(a.width())).map(move |x| (x, y)))
        .filter(|&(x, y)| a.get_pixel(x, y) != b.get_pixel(x, y))
        .count()
}

#[test]
fn a_new_scene_from_two_poses_and_a_tile_plays_with_the_character_and_the_prop_moving() {
    let Some(data) = shared_data() else { return };
    let dir = TempDir::new("author-new").unwrap();
    let folder = dir.path().join("robot");
    let out = new_scene(&folder, &data, &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let scene_file = folder.join("scene.toml");
    let text = std::fs::read_to_string(&scene_file).unwrap();
    assert!(
        text.lines().filter(|l| l.contains('#')).count() >= 10,
        "{text}"
    );
    for file in ["robot_walk0.png", "robot_walk2.png", "bush.png"] {
        assert!(folder.join(file).is_file(), "{file} copied");
    }
    run_ok(inbetween().arg("check").arg(&scene_file));

    let frames = dir.path().join("frames");
    run_ok(
        inbetween()
            .arg("play")
            .arg(&scene_file)
            .arg(format!("--sink=png:{}", frames.display()))
            .args(["--seconds", "2"]),
    );
    let mut names: Vec<PathBuf> = std::fs::read_dir(&frames)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    names.sort();
    assert_eq!(names.len(), 60, "2 s at 30 fps");
    let images: Vec<image::RgbaImage> = names
        .iter()
        .map(|p| image::open(p).unwrap().to_rgba8())
        .collect();
    let boxes = actor_boxes(&scene_file);
    assert_eq!(boxes.len(), 2);
    for (name, r) in &boxes {
        let area = ((r[2] - r[0]) * (r[3] - r[1])) as usize;
        // Nothing blank: every frame draws the actor over a good part of its box.
        let least = images.iter().map(|f| drawn(f, *r)).min().unwrap();
        assert!(least * 10 > area, "{name}: {least} of {area} px drawn");
        // It moves: some frame differs from the first over many pixels.
        let most = images[1..]
            .iter()
            .map(|f| changed(&images[0], f, *r))
            .max()
            .unwrap();
        assert!(most > 50, "{name}: at most {most} px changed in 2 s");
        eprintln!("{name}: at least {least} of {area} px drawn, up to {most} px changed");
    }
}

fn refused(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(needle), "{needle}: {err}");
}

#[test]
fn bad_use_exits_2_naming_the_problem_and_force_writes_into_a_folder() {
    let Some(data) = shared_data() else { return };
    let dir = TempDir::new("author-new-bad").unwrap();
    let folder = dir.path().join("scene");
    std::fs::create_dir(&folder).unwrap();
    refused(&new_scene(&folder, &data, &[]), "already exists");
    assert!(
        std::fs::read_dir(&folder).unwrap().next().is_none(),
        "nothing written into the existing folder"
    );

    let fresh = dir.path().join("fresh");
    let missing = dir.path().join("missing.png");
    let out = new_scene(&fresh, &data, &["--prop", missing.to_str().unwrap()]);
    refused(&out, "missing.png: file not found");
    let text = dir.path().join("notes.png");
    std::fs::write(&text, "not a picture at all").unwrap();
    let out = new_scene(&fresh, &data, &["--background", text.to_str().unwrap()]);
    refused(&out, "notes.png: not a picture");
    assert!(!fresh.exists(), "a refused picture leaves no folder behind");

    let out = new_scene(&folder, &data, &["--force"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(folder.join("scene.toml").is_file());
}
