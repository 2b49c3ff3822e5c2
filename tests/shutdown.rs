//! One exit policy for the long-running commands: Ctrl-C (SIGINT to the whole foreground
//! process group) on `play --sink y4m:- | ffmpeg`, a reader that closes the pipe early, and
//! Ctrl-C on `style play` each exit 0 with the stats written.

use std::os::unix::process::CommandExt as _;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use testkit::{TempDir, tools_or_skip};

fn inbetween() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_inbetween"));
    c.env("DISPLAY", "");
    c
}

/// A child that must not outlive a failed test.
struct KillOnDrop(Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Waits until `path` holds at least `bytes` bytes (the pipeline is running).
fn wait_for_output(path: &Path, bytes: u64) {
    let started = Instant::now();
    while std::fs::metadata(path).map_or(0, |m| m.len()) < bytes {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no output in {}",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Sends SIGINT to every process of group `pgid`, as a terminal's Ctrl-C does.
fn ctrl_c(pgid: u32) {
    let sent = Command::new("kill")
        .args(["-INT", "--", &format!("-{pgid}")])
        .status()
        .unwrap();
    assert!(sent.success());
}

fn frames_presented(stats: &Path) -> u64 {
    let text =
        std::fs::read_to_string(stats).unwrap_or_else(|e| panic!("{}: {e}", stats.display()));
    let s: serde_json::Value = serde_json::from_str(&text).unwrap();
    s["frames_presented"].as_u64().unwrap()
}

#[test]
fn ctrl_c_on_a_y4m_pipe_to_ffmpeg_exits_0_with_the_stats() {
    if !tools_or_skip(&["ffmpeg"]) {
        return;
    }
    let dir = TempDir::new("shutdown-y4m").unwrap();
    let stats = dir.path().join("stats.json");
    let video = dir.path().join("out.mkv");
    let mut play = inbetween();
    play.args(["play", "--size", "160x90", "--sink", "y4m:-", "--stats"])
        .arg(&stats)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .process_group(0);
    let mut play = KillOnDrop(play.spawn().unwrap());
    let pgid = play.0.id();
    let ffmpeg = Command::new("ffmpeg")
        .args([
            "-v",
            "error",
            "-f",
            "yuv4mpegpipe",
            "-i",
            "-",
            "-c:v",
            "ffv1",
            "-y",
        ])
        .arg(&video)
        .stdin(play.0.stdout.take().unwrap())
        .process_group(pgid as i32)
        .spawn()
        .unwrap();
    let mut ffmpeg = KillOnDrop(ffmpeg);
    wait_for_output(&video, 2000);
    ctrl_c(pgid);
    let status = play.0.wait().unwrap();
    let _ = ffmpeg.0.wait();
    assert_eq!(status.code(), Some(0), "play after Ctrl-C: {status}");
    assert!(frames_presented(&stats) > 0);
}

#[test]
fn a_reader_that_closes_the_pipe_early_ends_playback_with_exit_0() {
    let dir = TempDir::new("shutdown-pipe").unwrap();
    let stats = dir.path().join("stats.json");
    let mut play = inbetween();
    play.args(["play", "--size", "160x90", "--sink", "y4m:-", "--stats"])
        .arg(&stats)
        .stdout(Stdio::piped())
        .stderr(Stdio::null());
    let mut play = KillOnDrop(play.spawn().unwrap());
    // Read a few frames' worth, then close the pipe as `head -c` would.
    let mut out = play.0.stdout.take().unwrap();
    let mut buf = vec![0u8; 3 * 160 * 90];
    std::io::Read::read_exact(&mut out, &mut buf).unwrap();
    drop(out);
    let status = play.0.wait().unwrap();
    assert_eq!(status.code(), Some(0), "{status}");
    assert!(frames_presented(&stats) > 0);
}

#[test]
fn ctrl_c_on_style_play_exits_0_with_the_stats() {
    let Some(data) = testkit::shared_data() else {
        return;
    };
    let dir = TempDir::new("shutdown-style").unwrap();
    let model = dir.path().join("boxer.json");
    let fit = inbetween()
        .args(["style", "fit"])
        .arg(data.join("public/mocap/Boxing_Toes.bvh"))
        .args(["--style", "height", "--max-components", "2", "-o"])
        .arg(&model)
        .output()
        .unwrap();
    assert!(
        fit.status.success(),
        "{}",
        String::from_utf8_lossy(&fit.stderr)
    );
    let stats = dir.path().join("stats.json");
    let mut play = inbetween();
    // Steered by the mouse (no --path): it plays until stopped.
    play.args(["style", "play"])
        .arg(&model)
        .args(["--sink", "null", "--stats"])
        .arg(&stats)
        .stderr(Stdio::null())
        .process_group(0);
    let mut play = KillOnDrop(play.spawn().unwrap());
    std::thread::sleep(Duration::from_secs(2));
    ctrl_c(play.0.id());
    let status = play.0.wait().unwrap();
    assert_eq!(status.code(), Some(0), "style play after Ctrl-C: {status}");
    assert!(frames_presented(&stats) > 0);
}
