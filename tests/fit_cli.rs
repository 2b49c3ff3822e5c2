//! `inbetween fit` and the model file as `render` uses it: written beside the scene, loaded
//! while the inputs hash matches, refitted when an input changes, a clear error (exit 2,
//! "run `inbetween fit`") when it is corrupt.

use std::path::{Path, PathBuf};
use std::process::Command;

use testkit::TempDir;

fn inbetween(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .args(args)
        .output()
        .expect("the binary runs");
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!stderr.contains("panicked"), "{args:?} panicked:\n{stderr}");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).to_string(),
        stderr,
    )
}

/// A scene folder with the demo robot's two poses.
fn robot_scene(dir: &Path) -> PathBuf {
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/demo");
    for name in ["robot_walk0.png", "robot_walk2.png"] {
        std::fs::copy(demo.join(name), dir.join(name)).unwrap();
    }
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        "[scene]\nsize = [120, 140]\n\n[[actor]]\nname = \"robot\"\n\
         poses = [\"robot_walk0.png\", \"robot_walk2.png\"]\nat = [10, 6]\n",
    )
    .unwrap();
    scene
}

#[test]
fn fit_writes_the_model_beside_the_scene_and_render_uses_it_while_current() {
    let tmp = TempDir::new("fit-cli").unwrap();
    let scene = robot_scene(tmp.path());
    let s = scene.to_str().unwrap();
    let (code, out, err) = inbetween(&["fit", s]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("robot/all"), "{out}");
    assert!(out.contains("wall time"), "{out}");
    let model = tmp.path().join("scene.model");
    assert!(model.is_file());
    let png = tmp.path().join("mid.png");
    let render = [
        "render",
        s,
        "--motion",
        "linear",
        "-o",
        png.to_str().unwrap(),
    ];
    let (code, _, err) = inbetween(&render);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("using the fitted model"), "{err}");

    // An input changes (file times are not consulted): render refits and rewrites.
    let text = std::fs::read_to_string(&scene).unwrap();
    std::fs::write(&scene, format!("# edited\n{text}")).unwrap();
    let (code, _, err) = inbetween(&render);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("fitted 1 component"), "{err}");
    let (_, _, err) = inbetween(&render);
    assert!(err.contains("using the fitted model"), "{err}");

    // A corrupt model: a clear error naming the file and how to rebuild it.
    let bytes = std::fs::read(&model).unwrap();
    std::fs::write(&model, &bytes[..bytes.len() / 2]).unwrap();
    let (code, _, err) = inbetween(&render);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("scene.model") && err.contains("inbetween fit"),
        "{err}"
    );
    let (code, _, err) = inbetween(&["fit", s]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = inbetween(&render);
    assert_eq!(code, 0, "{err}");
}

const BANDS: [(&str, [u8; 3], u32); 4] = [
    ("head", [255, 0, 0], 40),
    ("torso", [0, 255, 0], 70),
    ("hips", [0, 0, 255], 92),
    ("legs", [255, 255, 0], 128),
];

/// A pixel with an opaque 6 x 6 block around it in both poses, inside the torso band.
fn opaque_spot(dir: &Path) -> (u32, u32) {
    let poses = ["robot_walk0.png", "robot_walk2.png"]
        .map(|n| inbetween::raster::load_picture(&dir.join(n)).unwrap());
    let opaque = |x: u32, y: u32| {
        poses
            .iter()
            .all(|p| p.data()[((y * p.width() + x) * 4 + 3) as usize] == 255)
    };
    (44..66)
        .flat_map(|y| (30..66).map(move |x| (x, y)))
        .find(|&(x, y)| (x - 2..x + 4).all(|i| (y - 2..y + 4).all(|j| opaque(i, j))))
        .expect("the robot's torso is opaque somewhere")
}

/// A label image for a 96 x 128 pose: horizontal bands, one colour each, and optionally a
/// 3 x 3 pixel `finger` (too small for 8 anchors) at `finger`.
fn write_labels(path: &Path, finger: Option<(u32, u32)>) {
    let (w, h) = (96u32, 128u32);
    let mut data = Vec::with_capacity((w * h * 4) as usize);
    for y in 0..h {
        for x in 0..w {
            let band = BANDS.iter().find(|b| y < b.2).unwrap();
            let tiny = finger
                .is_some_and(|(fx, fy)| (fx..fx + 3).contains(&x) && (fy..fy + 3).contains(&y));
            let c = if tiny { [255, 0, 255] } else { band.1 };
            data.extend_from_slice(&[c[0], c[1], c[2], 255]);
        }
    }
    image::save_buffer(path, &data, w, h, image::ColorType::Rgba8).unwrap();
}

/// The robot in four labelled components (plus a tiny one when `finger`), optional extra
/// TOML for the actor.
fn four_component_scene(dir: &Path, finger: bool, extra: &str) -> PathBuf {
    let scene = robot_scene(dir);
    let spot = finger.then(|| opaque_spot(dir));
    write_labels(&dir.join("labels_a.png"), spot);
    write_labels(&dir.join("labels_b.png"), spot);
    let mut components = String::from("components = { ");
    for (name, c, _) in BANDS {
        components += &format!("{name} = \"#{:02x}{:02x}{:02x}\", ", c[0], c[1], c[2]);
    }
    if finger {
        components += "finger = \"#ff00ff\", ";
    }
    components.truncate(components.len() - 2);
    components += " }\n";
    let text = std::fs::read_to_string(&scene).unwrap()
        + "labels = [\"labels_a.png\", \"labels_b.png\"]\n"
        + &components
        + extra;
    std::fs::write(&scene, text).unwrap();
    scene
}

#[test]
fn a_four_component_scene_fits_every_component_and_reports_wall_time() {
    let tmp = TempDir::new("fit-four").unwrap();
    let scene = four_component_scene(tmp.path(), false, "");
    let (code, out, err) = inbetween(&["fit", scene.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    for (name, _, _) in BANDS {
        assert!(out.contains(&format!("robot/{name}")), "{out}");
    }
    assert!(
        out.contains("4 component(s)") && out.contains("wall time"),
        "{out}"
    );
    let png = tmp.path().join("mid.png");
    let (code, _, err) = inbetween(&[
        "render",
        scene.to_str().unwrap(),
        "-o",
        png.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("using the fitted model"), "{err}");
}

#[test]
fn a_component_with_too_few_anchors_is_a_clear_error() {
    let tmp = TempDir::new("fit-finger").unwrap();
    let scene = four_component_scene(tmp.path(), true, "");
    let (code, _, err) = inbetween(&["fit", scene.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("anchor"), "{err}");
}

#[test]
fn nan_in_a_skeleton_is_a_clear_error() {
    let tmp = TempDir::new("fit-nan").unwrap();
    let scene = robot_scene(tmp.path());
    let text = std::fs::read_to_string(&scene).unwrap()
        + "\n[actor.skeleton]\njoints = { hip = [[48, 70], [48, 70]], knee = [[48, nan], [50, 100]] }\n\
           bones = [[\"hip\", \"knee\"]]\n";
    std::fs::write(&scene, text).unwrap();
    let (code, _, err) = inbetween(&["fit", scene.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("skeleton") && err.contains("knee"), "{err}");
}

#[test]
fn a_refit_keeps_other_stages_series() {
    use inbetween::keymotion::file::KeyMotionModel;
    let tmp = TempDir::new("fit-series").unwrap();
    let scene = robot_scene(tmp.path());
    let s = scene.to_str().unwrap();
    assert_eq!(inbetween(&["fit", s]).0, 0);
    let path = tmp.path().join("scene.model");
    let mut model = KeyMotionModel::load(&path).unwrap();
    model
        .series
        .insert("sway".into(), serde_json::json!({"phi": [0.5]}));
    model.save(&path).unwrap();
    // An edit makes the model stale: render refits and keeps the series.
    let text = std::fs::read_to_string(&scene).unwrap();
    std::fs::write(&scene, format!("# edited\n{text}")).unwrap();
    let png = tmp.path().join("mid.png");
    let (code, _, err) = inbetween(&["render", s, "-o", png.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("fitted 1 component"), "{err}");
    assert!(
        KeyMotionModel::load(&path)
            .unwrap()
            .series
            .contains_key("sway")
    );
    assert_eq!(inbetween(&["fit", s]).0, 0);
    assert!(
        KeyMotionModel::load(&path)
            .unwrap()
            .series
            .contains_key("sway")
    );
}
