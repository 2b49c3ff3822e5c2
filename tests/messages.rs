//! Messages a scene author acts on: a wrongly typed value is named by its key path in
//! `check` and on reload, a broken retarget by its line and key, and an actor placed
//! entirely outside the canvas gets a warning from `check` and in `play`'s log.

use std::path::{Path, PathBuf};
use std::process::Command;

use inbetween::content::scene::SceneLoader;
use inbetween::runtime::Loader as _;
use testkit::TempDir;

/// The demo scene's files in `dir`, with `edit` applied to the scene text.
fn demo_with(dir: &Path, edit: impl Fn(&str) -> String) -> PathBuf {
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/demo");
    for entry in std::fs::read_dir(&demo).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), dir.join(entry.file_name())).unwrap();
    }
    let scene = dir.join("scene.toml");
    let text = std::fs::read_to_string(&scene).unwrap();
    let edited = edit(&text);
    assert_ne!(edited, text, "the edit changed nothing");
    std::fs::write(&scene, edited).unwrap();
    scene
}

fn inbetween(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .args(args)
        .env("DISPLAY", "")
        .output()
        .unwrap()
}

#[test]
fn a_wrongly_typed_value_is_named_by_its_key_path_in_check_and_on_reload() {
    let dir = TempDir::new("msg-type").unwrap();
    let scene = demo_with(dir.path(), |t| {
        t.replace("amplitude_deg = 9,", "amplitude_deg = \"fast\",")
    });
    let out = inbetween(&["check", scene.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("scene.toml: key `actor[1].sway.amplitude_deg`: line 22")
            && err.contains("expected a number"),
        "{err}"
    );
    // A reload parses with the same loader `play` uses.
    let bytes = std::fs::read(&scene).unwrap();
    let reload = SceneLoader::default()
        .parse(&scene, &bytes)
        .err()
        .unwrap()
        .to_string();
    assert!(
        reload.contains("key `actor[1].sway.amplitude_deg`"),
        "{reload}"
    );
}

#[test]
fn a_broken_retarget_names_its_line_and_key() {
    let dir = TempDir::new("msg-retarget").unwrap();
    let scene = demo_with(dir.path(), |t| t.replace("seed = 2026", "seed = 2027"));
    std::fs::write(
        dir.path().join("retarget.toml"),
        "[bush]\ncomponent = \"bush\"\nsource = \"pendulum\"\namplitude_deg = fast\n",
    )
    .unwrap();
    let out = inbetween(&["check", scene.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("retarget.toml: key `bush.amplitude_deg`: line 4, column 17"),
        "{err}"
    );
}

#[test]
fn an_actor_off_the_canvas_is_warned_about_by_check_and_play() {
    let dir = TempDir::new("msg-off").unwrap();
    let scene = demo_with(dir.path(), |t| {
        t.replace("at = [330, 126]", "at = [900, 126]")
    });
    let out = inbetween(&["check", scene.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("warning:")
            && stdout.contains("actor `flower`")
            && stdout.contains("entirely outside the 480 x 270 canvas"),
        "{stdout}"
    );
    let out = inbetween(&[
        "play",
        scene.to_str().unwrap(),
        "--frames",
        "2",
        "--sink",
        "null",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("WARN") && err.contains("actor `flower`"),
        "{err}"
    );
    // On the canvas, no warning.
    let out = inbetween(&["check", "scenes/demo/scene.toml"]);
    assert!(!String::from_utf8_lossy(&out.stdout).contains("warning"));
}
