//! The embedded demo's temporary folder: removed when `play` ends normally or by SIGTERM,
//! and a folder left by a SIGKILLed run is removed by the next start, so a kiosk restarted
//! every day does not fill its temporary folder.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A private temporary folder for the runs (`TMPDIR` is what the program's temp dir is).
fn private_temp() -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "inbetween-test-demo-cleanup-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn demo_folders(temp: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(temp)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("inbetween-demo")
        })
        .collect()
}

fn start(temp: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .args(["play", "--seconds", "1", "--sink", "null"])
        .env("DISPLAY", "")
        .env("TMPDIR", temp)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// Waits until the run's demo folder holds its scene (the run is playing or preparing).
fn wait_for_scene(temp: &Path, pid: u32) {
    let started = Instant::now();
    let scene = temp
        .join(format!(
            "inbetween-demo-{}-{pid}",
            env!("CARGO_PKG_VERSION")
        ))
        .join("scene.toml");
    while !scene.is_file() {
        assert!(
            started.elapsed() < Duration::from_secs(30),
            "no {}",
            scene.display()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[derive(Clone, Copy, Debug)]
enum End {
    Normal,
    Term,
    Kill,
}

#[test]
fn twenty_runs_with_sigterm_and_sigkill_leave_at_most_one_demo_folder() {
    let temp = private_temp();
    // Kills spread over the 20 runs; the last is a SIGKILL, whose folder may stay.
    let ends: Vec<End> = (0..20)
        .map(|i| match i % 4 {
            1 => End::Term,
            3 => End::Kill,
            _ => End::Normal,
        })
        .collect();
    assert_eq!(ends.iter().filter(|e| matches!(e, End::Kill)).count(), 5);
    assert_eq!(ends.iter().filter(|e| matches!(e, End::Term)).count(), 5);
    for (i, end) in ends.iter().enumerate() {
        let mut child = start(&temp);
        match end {
            End::Normal => {}
            End::Term | End::Kill => {
                wait_for_scene(&temp, child.id());
                // Some kills land during preparation, some during playback.
                std::thread::sleep(Duration::from_millis(150 * (i as u64 % 5)));
                let signal = if matches!(end, End::Term) {
                    "-TERM"
                } else {
                    "-KILL"
                };
                Command::new("kill")
                    .args([signal, &child.id().to_string()])
                    .status()
                    .unwrap();
            }
        }
        let status = child.wait().unwrap();
        match end {
            End::Kill => assert_eq!(status.code(), None, "run {i}: {status}"),
            _ => assert_eq!(status.code(), Some(0), "run {i} ({end:?}): {status}"),
        }
        let left = demo_folders(&temp);
        let allowed = usize::from(matches!(end, End::Kill));
        assert!(left.len() <= allowed, "after run {i} ({end:?}): {left:?}");
    }
    let left = demo_folders(&temp);
    println!(
        "after 20 runs (5 SIGTERM, 5 SIGKILL): {} demo folder(s) left",
        left.len()
    );
    assert!(left.len() <= 1, "{left:?}");
    std::fs::remove_dir_all(&temp).unwrap();
}
