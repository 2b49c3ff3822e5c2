//! Every kind of bad input gives a clear error naming the problem and exit code 2, never a
//! panic: missing file, not a picture, fully transparent picture, a path escaping the scene
//! folder, unknown TOML keys, a picture whose header claims 50000 x 50000 pixels.

use std::path::Path;
use std::process::Command;

use testkit::{TempDir, crc32};

fn inbetween(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .args(args)
        .output()
        .expect("the binary runs");
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(
        !stderr.contains("panicked"),
        "inbetween {args:?} panicked:\n{stderr}"
    );
    (out.status.code().unwrap_or(-1), stderr)
}

fn write_rgba(path: &Path, w: u32, h: u32, alpha: u8) {
    let mut data = Vec::with_capacity((w * h * 4) as usize);
    for y in 0..h {
        for x in 0..w {
            let inside = x > w / 4 && x < 3 * w / 4 && y > h / 4 && y < 3 * h / 4;
            data.extend_from_slice(&[200, 80, 40, if inside { alpha } else { 0 }]);
        }
    }
    image::save_buffer(path, &data, w, h, image::ColorType::Rgba8).unwrap();
}

/// A scene folder with two good poses and the given scene text.
fn scene_with(text: &str) -> (TempDir, String) {
    let dir = TempDir::new("bad-input").unwrap();
    write_rgba(&dir.path().join("a.png"), 40, 40, 255);
    write_rgba(&dir.path().join("b.png"), 40, 40, 255);
    let scene = dir.path().join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    let s = scene.to_str().unwrap().to_string();
    (dir, s)
}

const SCENE: &str = r#"
[scene]
size = [64, 64]

[[actor]]
name = "blob"
poses = ["a.png", "b.png"]
at = [10, 10]
"#;

#[test]
fn a_good_scene_checks_out() {
    let (_dir, scene) = scene_with(SCENE);
    let (code, err) = inbetween(&["check", &scene]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn missing_file() {
    let (code, err) = inbetween(&["check", "/nonexistent/scene.toml"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("/nonexistent/scene.toml") && err.contains("not found"),
        "{err}"
    );
    let dir = TempDir::new("bad-input").unwrap();
    let a = dir.path().join("a.png");
    write_rgba(&a, 20, 20, 255);
    let out = dir.path().join("out.png");
    let (code, err) = inbetween(&[
        "render",
        a.to_str().unwrap(),
        "/nonexistent/b.png",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("/nonexistent/b.png"), "{err}");
}

#[test]
fn not_a_picture() {
    let (dir, scene) = scene_with(SCENE);
    std::fs::write(dir.path().join("b.png"), "this is text, not a PNG\n").unwrap();
    let (code, err) = inbetween(&["check", &scene]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("b.png") && err.contains("not a picture"),
        "{err}"
    );
}

#[test]
fn fully_transparent_picture() {
    let (dir, scene) = scene_with(SCENE);
    write_rgba(&dir.path().join("b.png"), 40, 40, 0);
    let (code, err) = inbetween(&["check", &scene]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("b.png") && err.contains("transparent"),
        "{err}"
    );
}

#[test]
fn character_motion_keys_out_of_range_are_named() {
    for (extra, key, needle) in [
        (
            "variation = 2",
            "actor[0].variation",
            "between 0 (the exact cycle) and 1",
        ),
        ("variation = -0.5", "actor[0].variation", "between 0"),
        (
            "overshoot = -0.1",
            "actor[0].overshoot",
            "between 0 and 0.5",
        ),
        ("overshoot = 3", "actor[0].overshoot", "between 0 and 0.5"),
    ] {
        let (_dir, scene) = scene_with(&format!("{SCENE}{extra}\n"));
        let (code, err) = inbetween(&["check", &scene]);
        assert_eq!(code, 2, "{extra}: {err}");
        assert!(
            err.contains("scene.toml") && err.contains(key) && err.contains(needle),
            "{extra}: {err}"
        );
    }
}

#[test]
fn path_escaping_the_scene_folder() {
    let (_dir, scene) = scene_with(&SCENE.replace("\"b.png\"", "\"../b.png\""));
    let (code, err) = inbetween(&["check", &scene]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("actor[0].poses[1]") && err.contains("leaves the scene's folder"),
        "{err}"
    );
}

#[test]
fn unknown_keys() {
    let (_dir, scene) = scene_with(&SCENE.replace("at = [10, 10]", "at = [10, 10]\nsclae = 2"));
    let (code, err) = inbetween(&["check", &scene]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("unknown field `sclae`") && err.contains("scene.toml"),
        "{err}"
    );
}

#[test]
fn truncated_toml() {
    let (_dir, scene) = scene_with(&SCENE[..SCENE.len() / 2]);
    let (code, err) = inbetween(&["check", &scene]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("scene.toml") && err.contains("line "), "{err}");
}

#[test]
fn a_header_claiming_50000_by_50000_pixels() {
    let (dir, scene) = scene_with(SCENE);
    let b = dir.path().join("b.png");
    let mut png = std::fs::read(&b).unwrap();
    // Signature (8), IHDR length (4), "IHDR" (4), width (4), height (4), ... CRC after 13 bytes.
    png[16..20].copy_from_slice(&50_000u32.to_be_bytes());
    png[20..24].copy_from_slice(&50_000u32.to_be_bytes());
    let crc = crc32(&png[12..29]);
    png[29..33].copy_from_slice(&crc.to_be_bytes());
    std::fs::write(&b, &png).unwrap();
    let (code, err) = inbetween(&["check", &scene]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("b.png") && err.contains("too large"), "{err}");
}

#[test]
fn bad_flag_values() {
    let (_dir, scene) = scene_with(SCENE);
    let (code, err) = inbetween(&["render", &scene, "--frames", "1", "-o", "/tmp/x"]);
    assert_eq!(code, 2, "{err}");
    let (code, err) = inbetween(&["render", &scene]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--output"), "{err}");
}

#[test]
fn a_path_csv_with_nan_and_an_unknown_retarget_layer_are_named() {
    let path = "path = { to = [20, 0], source = \"walk.csv\", column = \"x\" }";
    let (dir, scene) = scene_with(&format!("{SCENE}{path}\n"));
    std::fs::write(dir.path().join("walk.csv"), "t,x\n0,0\n1,NaN\n2,4\n").unwrap();
    let (code, err) = inbetween(&["check", &scene]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("scene.toml")
            && err.contains("key `actor[0].path.source`")
            && err.contains("walk.csv: line 3: `NaN` in column `x` is not a number"),
        "{err}"
    );
    std::fs::write(dir.path().join("walk.csv"), "t,x\n0,0\n1,2\n2,4\n").unwrap();
    let (code, err) = inbetween(&["check", &scene]);
    assert_eq!(code, 0, "the same path with numbers checks out: {err}");
    for (table, needle) in [
        (
            "[wave]\ncomponent = \"blob\"\nlayer = \"arm\"\nsource = \"pendulum\"\n",
            "key `wave.layer`: no layer of `blob` holds a component `arm` (its layers: all)",
        ),
        (
            "[wave]\ncomponent = \"blob\"\nsource = \"pendulum\"\n",
            "key `wave.component`: `blob` is a character: give `layer = NAME`",
        ),
    ] {
        std::fs::write(dir.path().join("retarget.toml"), table).unwrap();
        let (code, err) = inbetween(&["check", &scene]);
        assert_eq!(code, 2, "{err}");
        assert!(
            err.contains("retarget.toml") && err.contains(needle),
            "{needle}: {err}"
        );
    }
}
