//! In-between rendering end to end: two pictures, a scene with components and a skeleton,
//! and the identity case.

use std::path::{Path, PathBuf};
use std::process::Command;

use inbetween::prepare::PrepareSettings;
use inbetween::raster::{Pixmap, load_picture};
use inbetween::render::{PreparedScene, Renderer, View};
use testkit::{TempDir, shared_data};

fn run(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .args(args)
        .output()
        .expect("the binary runs");
    assert!(
        out.status.success(),
        "inbetween {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn toon(name: &str, frame: usize) -> Option<PathBuf> {
    let dir = shared_data()?.join("registry/toon").join(name);
    let prefix = match name {
        "female_adventurer" => "femaleAdventurer",
        "male_adventurer" => "maleAdventurer",
        other => other,
    };
    Some(dir.join(format!("{prefix}_walk{frame}.png")))
}

fn silhouette_iou(a: &Pixmap, b: &Pixmap) -> f64 {
    let (mut inter, mut union) = (0u32, 0u32);
    for (x, y) in a.data().chunks_exact(4).zip(b.data().chunks_exact(4)) {
        let (p, q) = (x[3] >= 128, y[3] >= 128);
        inter += (p && q) as u32;
        union += (p || q) as u32;
    }
    inter as f64 / union.max(1) as f64
}

/// Asserts `got` reproduces `want`: alpha exact, colour within 1 per channel.
fn assert_reproduces(got: &Pixmap, want: &Pixmap, what: &str) {
    assert_eq!((got.width(), got.height()), (want.width(), want.height()));
    let mut worst = 0;
    for (i, (g, w)) in got
        .data()
        .chunks_exact(4)
        .zip(want.data().chunks_exact(4))
        .enumerate()
    {
        assert_eq!(
            g[3], w[3],
            "{what}: alpha differs at pixel {i}: {g:?} vs {w:?}"
        );
        for c in 0..3 {
            worst = worst.max((g[c] as i32 - w[c] as i32).abs());
        }
    }
    assert!(worst <= 1, "{what}: colour off by {worst}");
}

#[test]
fn two_picture_render_writes_an_rgba_in_between_the_size_of_the_inputs() {
    let (Some(a), Some(b), Some(mid)) = (toon("robot", 0), toon("robot", 2), toon("robot", 1))
    else {
        return;
    };
    let dir = TempDir::new("render").unwrap();
    let out = dir.path().join("mid.png");
    run(&[
        "render",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--phase",
        "0.5",
        "-o",
        out.to_str().unwrap(),
    ]);
    let got = image::open(&out).unwrap();
    assert_eq!(got.color(), image::ColorType::Rgba8);
    let got = load_picture(&out).unwrap();
    let (pa, pb, truth) = (
        load_picture(&a).unwrap(),
        load_picture(&b).unwrap(),
        load_picture(&mid).unwrap(),
    );
    assert_eq!((got.width(), got.height()), (pa.width(), pa.height()));
    // Transparent where there is no character.
    assert_eq!(got.alpha(0, 0), 0);
    assert_eq!(got.alpha(got.width() - 1, 0), 0);
    // Closer to the real middle frame than either end pose is.
    let iou = silhouette_iou(&got, &truth);
    assert!(
        iou > silhouette_iou(&pa, &truth).min(silhouette_iou(&pb, &truth)),
        "iou {iou}"
    );
    // And closer than the cross-dissolve baseline.
    let dissolve = inbetween::eval::score(
        &inbetween::eval::cross_dissolve(&pa, &pb),
        &inbetween::eval::FloatFrame::from_pixmap(&truth),
    );
    assert!(
        iou > dissolve.iou,
        "iou {iou} vs cross-dissolve {}",
        dissolve.iou
    );

    // --frames writes a folder of frames from A to B, and --gif an animation.
    let frames = dir.path().join("frames");
    let gif = dir.path().join("walk.gif");
    run(&[
        "render",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--frames",
        "5",
        "-o",
        frames.to_str().unwrap(),
        "--gif",
        gif.to_str().unwrap(),
        "--debug",
    ]);
    assert!(
        frames.join("frame-00000000.png").is_file() && frames.join("frame-00000004.png").is_file()
    );
    assert!(std::fs::metadata(&gif).unwrap().len() > 1000);
}

#[test]
fn identical_poses_give_back_the_picture_at_any_phase() {
    let Some(a) = toon("zombie", 3) else { return };
    let pa = load_picture(&a).unwrap();
    let scene = PreparedScene::from_two_pictures(
        (&a, pa.clone()),
        (&a, pa.clone()),
        &PrepareSettings::default(),
    )
    .unwrap();
    let mut r = Renderer::new();
    for s in [0.0, 0.25, 0.5, 0.9, 1.0] {
        let mut out = Pixmap::new(pa.width(), pa.height());
        r.render(&scene, &[s], &View::identity(scene.size), [0; 4], &mut out);
        assert_reproduces(&out, &pa, &format!("phase {s}"));
    }
}

/// Writes a label image for `picture`: everything above row `split` is "body" (red),
/// below is "legs" (green).
fn write_labels(picture: &Path, split: u32, out: &Path) {
    let p = load_picture(picture).unwrap();
    let mut data = Vec::with_capacity(p.data().len());
    for y in 0..p.height() {
        for x in 0..p.width() {
            let colour: [u8; 4] = if p.alpha(x, y) == 0 {
                [0, 0, 0, 0]
            } else if y < split {
                [255, 0, 0, 255]
            } else {
                [0, 255, 0, 255]
            };
            data.extend_from_slice(&colour);
        }
    }
    image::save_buffer(out, &data, p.width(), p.height(), image::ColorType::Rgba8).unwrap();
}

#[test]
fn a_scene_with_components_and_a_skeleton_renders_both_layers() {
    let (Some(a), Some(b), Some(mid)) = (
        toon("male_adventurer", 0),
        toon("male_adventurer", 2),
        toon("male_adventurer", 1),
    ) else {
        return;
    };
    let dir = TempDir::new("render-scene").unwrap();
    std::fs::copy(&a, dir.path().join("a.png")).unwrap();
    std::fs::copy(&b, dir.path().join("b.png")).unwrap();
    write_labels(&a, 84, &dir.path().join("la.png"));
    write_labels(&b, 84, &dir.path().join("lb.png"));
    let scene = dir.path().join("scene.toml");
    std::fs::write(
        &scene,
        r##"
[scene]
size = [96, 128]

[[actor]]
name = "hero"
poses = ["a.png", "b.png"]
labels = ["la.png", "lb.png"]
components = { body = "#ff0000", legs = "#00ff00" }
layers = [["legs"], ["body"]]
at = [0, 0]

[actor.skeleton]
joints = { neck = [[48, 40], [48, 40]], hip = [[48, 84], [48, 84]], foot = [[40, 124], [52, 124]] }
bones = [["neck", "hip"], ["hip", "foot"]]
attach = { body = "neck-hip", legs = "hip-foot" }
"##,
    )
    .unwrap();
    run(&["check", scene.to_str().unwrap()]);
    let loaded = inbetween::scene::load(&scene).unwrap();
    let prepared = PreparedScene::prepare(&loaded, &PrepareSettings::default()).unwrap();
    let mut r = Renderer::new();
    let view = View::identity(prepared.size);
    let mut out = Pixmap::new(96, 128);
    // At phase 0 the two layers together are exactly pose A.
    r.render(&prepared, &[0.0], &view, [0; 4], &mut out);
    assert_reproduces(&out, &load_picture(&a).unwrap(), "phase 0");
    r.render(&prepared, &[0.5], &view, [0; 4], &mut out);
    let truth = load_picture(&mid).unwrap();
    let iou = silhouette_iou(&out, &truth);
    assert!(iou > 0.75, "iou {iou}");
    let png = dir.path().join("mid.png");
    run(&[
        "render",
        scene.to_str().unwrap(),
        "--phase",
        "0.5",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert!(png.is_file());
}

/// `--debug` draws over the character without hiding it: most of the in-between's opaque
/// pixels keep their colour (the grid is every fifth line, translucent; the full grid at
/// its old opacity covered nearly every other pixel row and column of a 96 x 128 robot).
#[test]
fn the_debug_overlay_leaves_most_of_the_character_visible() {
    let dir = TempDir::new("debug-overlay").unwrap();
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/demo");
    let (a, b) = (demo.join("robot_walk0.png"), demo.join("robot_walk2.png"));
    let (plain, debug) = (dir.path().join("plain.png"), dir.path().join("debug.png"));
    let (a, b) = (a.to_str().unwrap(), b.to_str().unwrap());
    run(&[
        "render",
        a,
        b,
        "--phase",
        "0.5",
        "-o",
        plain.to_str().unwrap(),
    ]);
    run(&[
        "render",
        a,
        b,
        "--phase",
        "0.5",
        "--debug",
        "-o",
        debug.to_str().unwrap(),
    ]);
    let (plain, debug) = (load_picture(&plain).unwrap(), load_picture(&debug).unwrap());
    let (mut opaque, mut changed) = (0u32, 0u32);
    for (p, d) in plain
        .data()
        .chunks_exact(4)
        .zip(debug.data().chunks_exact(4))
    {
        if p[3] >= 128 {
            opaque += 1;
            let far = p.iter().zip(d).any(|(x, y)| x.abs_diff(*y) > 38);
            changed += far as u32;
        }
    }
    let share = changed as f64 / opaque as f64;
    println!("debug overlay changes {changed} of {opaque} character pixels ({share:.2})");
    assert!(opaque > 2000, "the robot is drawn: {opaque}");
    assert!(share < 0.35, "the overlay hides the character: {share:.2}");
}
