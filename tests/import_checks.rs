//! A pose or prop picture with no transparent pixel would be drawn as one opaque block: the
//! JPEG photo as a pose, a JPEG prop and an opaque PNG prop are refused by `check`, `play`
//! and `new` (exit 2, naming the file and saying how to cut it out), while `matte = {}` and
//! `new --matte` cut the subject out and play.

use std::path::Path;
use std::process::Command;

use testkit::{TempDir, run_ok, shared_data};

fn inbetween() -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_inbetween"));
    cmd.env("DISPLAY", "");
    cmd
}

/// Runs `cmd`, expects exit 2 and returns its standard error.
fn refused(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{err}");
    err
}

fn write_scene(dir: &Path, actor: &str) -> std::path::PathBuf {
    let file = dir.join("scene.toml");
    std::fs::write(
        &file,
        format!("[scene]\nsize = [640, 480]\n\n[[actor]]\nname = \"it\"\nat = [0, 0]\n{actor}\n"),
    )
    .unwrap();
    file
}

#[test]
fn pictures_without_alpha_are_refused_with_what_to_do() {
    let Some(data) = shared_data() else { return };
    let dir = TempDir::new("import-checks").unwrap();
    std::fs::copy(
        data.join("registry/photos/rocket.jpg"),
        dir.path().join("rocket.jpg"),
    )
    .unwrap();
    let opaque = image::RgbaImage::from_pixel(64, 48, image::Rgba([200, 120, 40, 255]));
    opaque.save(dir.path().join("opaque.png")).unwrap();
    let cases = [
        ("poses = [\"rocket.jpg\", \"rocket.jpg\"]", "rocket.jpg"),
        ("picture = \"rocket.jpg\"", "rocket.jpg"),
        ("picture = \"opaque.png\"", "opaque.png"),
    ];
    for (actor, picture) in cases {
        let scene = write_scene(dir.path(), actor);
        for cmd in [
            inbetween().arg("check").arg(&scene),
            inbetween()
                .args(["play", "--sink", "null", "--frames", "1", "--no-watch"])
                .arg(&scene),
        ] {
            let err = refused(cmd);
            assert!(err.contains(picture), "{actor}: {err}");
            assert!(err.contains("no transparent pixel"), "{actor}: {err}");
            assert!(err.contains("matte = { rect"), "{actor}: {err}");
            assert!(err.contains("inbetween edit"), "{actor}: {err}");
            assert!(err.contains("new --matte"), "{actor}: {err}");
        }
    }
    let made = dir.path().join("made");
    let err = refused(
        inbetween()
            .arg("new")
            .arg(&made)
            .arg("--poses")
            .arg(dir.path().join("rocket.jpg"))
            .arg(dir.path().join("rocket.jpg")),
    );
    assert!(
        err.contains("rocket.jpg") && err.contains("--matte"),
        "{err}"
    );
    assert!(!made.exists(), "nothing is written for a refused picture");
}

#[test]
fn an_automatic_matte_cuts_the_subject_out() {
    let Some(data) = shared_data() else { return };
    let dir = TempDir::new("import-matte").unwrap();
    let rocket = dir.path().join("rocket.jpg");
    std::fs::copy(data.join("registry/photos/rocket.jpg"), &rocket).unwrap();

    // `matte = {}`: the whole picture, its background learnt from the picture's edges.
    let scene = write_scene(dir.path(), "picture = \"rocket.jpg\"\nmatte = {}");
    run_ok(inbetween().arg("check").arg(&scene));

    // `new --matte --rect`: the scene says so, checks and draws a cut-out, not the photo.
    let made = dir.path().join("made");
    run_ok(
        inbetween()
            .arg("new")
            .arg(&made)
            .arg("--poses")
            .arg(&rocket)
            .arg(&rocket)
            .args(["--matte", "--rect", "230,40,200,380"]),
    );
    let text = std::fs::read_to_string(made.join("scene.toml")).unwrap();
    assert!(
        text.contains("matte = { rect = [230, 40, 200, 380] }"),
        "{text}"
    );
    let frames = dir.path().join("frames");
    run_ok(
        inbetween()
            .arg("export")
            .arg(made.join("scene.toml"))
            .args(["--seconds", "0.1", "-o"])
            .arg(&frames),
    );
    let frame = image::open(frames.join("frame-00000000.png"))
        .unwrap()
        .to_rgba8();
    // The photo is 640 x 427; its cut-out (the rocket and its tower) covers a small part.
    let photo_like = frame
        .pixels()
        .filter(|p| p.0 != [0x9f, 0xd3, 0xf0, 255])
        .count();
    assert!(
        photo_like > 2_000 && photo_like < 640 * 427 / 4,
        "{photo_like} pixels differ from the sky: the rocket, not the whole photo"
    );
}
