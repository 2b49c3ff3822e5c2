//! `render --frames N` streams its frames to disk (issue 26, finding 6): the peak resident
//! memory of 400 frames of the demo is that of 40 frames (it used to hold all N, 0.5 MB
//! each, before writing any), and every frame is written.
//!
//! `INBETWEEN_UNDER_TEST=/path/to/inbetween` runs it against another build.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use testkit::{TempDir, scene_copy};

fn inbetween() -> Command {
    let bin = std::env::var_os("INBETWEEN_UNDER_TEST").map_or_else(
        || PathBuf::from(env!("CARGO_BIN_EXE_inbetween")),
        PathBuf::from,
    );
    Command::new(bin)
}

/// Runs `render SCENE --frames n -o OUT` (and `--gif` beside it) and returns its peak
/// resident memory in KiB, as the kernel reports it for this child alone (wait4).
fn render_peak_kib(scene: &Path, n: u32, out: &Path, gif: &Path) -> i64 {
    // Reaped by wait4 below, which (unlike Child::wait) reports this child's own peak.
    #[allow(clippy::zombie_processes)]
    let child = inbetween()
        .arg("render")
        .arg(scene)
        .args(["--frames", &n.to_string(), "-o"])
        .arg(out)
        .arg("--gif")
        .arg(gif)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value, filled in by wait4 for our own child.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: wait4 on the pid of a child this test started and has not waited for.
    let pid = unsafe { libc::wait4(child.id() as i32, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as i32);
    assert!(
        libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
        "render --frames {n} failed: status {status}"
    );
    usage.ru_maxrss
}

#[test]
fn render_frames_streams_so_memory_does_not_grow_with_the_count() {
    let dir = scene_copy("demo", "render-stream").unwrap();
    let scene = dir.path().join("scene.toml");
    let out = TempDir::new("render-stream-out").unwrap();
    let (few, many) = (40, 400);
    let small = render_peak_kib(
        &scene,
        few,
        &out.path().join("few"),
        &out.path().join("few.gif"),
    );
    let big = render_peak_kib(
        &scene,
        many,
        &out.path().join("many"),
        &out.path().join("many.gif"),
    );
    let written = std::fs::read_dir(out.path().join("many")).unwrap().count();
    assert_eq!(written, many as usize, "every frame written");
    let gif = std::fs::read(out.path().join("many.gif")).unwrap();
    assert!(gif.starts_with(b"GIF89a"), "the GIF is whole");
    println!("peak RSS: {few} frames {small} KiB, {many} frames {big} KiB");
    // Holding the 360 extra frames (480 x 270 RGBA) would add 180 MiB.
    assert!(
        big - small < 40 * 1024,
        "{many} frames peak at {big} KiB, {few} at {small} KiB"
    );
}
