//! What `play` does without being told: a scene's own `fps` is its clock (the flag
//! overrides), and log lines carry no colour codes when stderr is not a terminal.

use std::path::{Path, PathBuf};
use std::process::Command;

use testkit::TempDir;

/// The demo scene copied into `dir` with its `fps` line replaced.
fn demo_at_fps(dir: &Path, fps: u32) -> PathBuf {
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/demo");
    for entry in std::fs::read_dir(&demo).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), dir.join(entry.file_name())).unwrap();
    }
    let scene = dir.join("scene.toml");
    let text = std::fs::read_to_string(&scene).unwrap();
    assert!(text.contains("fps = 30"));
    std::fs::write(&scene, text.replace("fps = 30", &format!("fps = {fps}"))).unwrap();
    scene
}

/// Plays `scene` for one second headless and returns the frames presented.
fn frames_in_one_second(scene: &Path, extra: &[&str], stats: &Path) -> u64 {
    let out = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .arg("play")
        .arg(scene)
        .args(["--seconds", "1", "--sink", "null", "--no-watch", "--stats"])
        .arg(stats)
        .args(extra)
        .env("DISPLAY", "")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(stats).unwrap()).unwrap();
    s["frames_presented"].as_u64().unwrap()
}

#[test]
fn a_scenes_fps_is_the_default_clock_and_the_flag_overrides_it() {
    let dir = TempDir::new("scene-fps").unwrap();
    let scene = demo_at_fps(dir.path(), 15);
    let stats = dir.path().join("stats.json");
    assert_eq!(frames_in_one_second(&scene, &[], &stats), 15);
    assert_eq!(frames_in_one_second(&scene, &["--fps", "24"], &stats), 24);
}

#[test]
fn logs_to_a_pipe_have_no_escape_codes() {
    let out = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .args(["play", "--frames", "3", "--sink", "null", "-v"])
        .env("DISPLAY", "")
        .env_remove("NO_COLOR")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("INFO"), "{err}");
    assert!(
        !err.contains('\u{1b}'),
        "escape codes in a piped log: {err:?}"
    );
}

/// The log of a short run on a pseudo-terminal (util-linux `script`), or `None` without it.
fn log_on_a_terminal(no_color: Option<&str>) -> Option<String> {
    let command = format!(
        "{} play --frames 3 --sink null -v",
        env!("CARGO_BIN_EXE_inbetween")
    );
    let mut cmd = Command::new("script");
    cmd.args(["-qec", &command, "/dev/null"]).env("DISPLAY", "");
    match no_color {
        Some(v) => cmd.env("NO_COLOR", v),
        None => cmd.env_remove("NO_COLOR"),
    };
    let out = cmd.output().ok()?;
    assert!(out.status.success(), "{out:?}");
    Some(String::from_utf8_lossy(&out.stdout).into_owned())
}

#[test]
fn a_terminal_gets_colours_unless_no_color_is_set() {
    let Some(coloured) = log_on_a_terminal(None) else {
        eprintln!("skipping: util-linux `script` not found");
        return;
    };
    assert!(
        coloured.contains("INFO") && coloured.contains('\u{1b}'),
        "{coloured:?}"
    );
    let plain = log_on_a_terminal(Some("1")).unwrap();
    assert!(
        plain.contains("INFO") && !plain.contains('\u{1b}'),
        "{plain:?}"
    );
}
