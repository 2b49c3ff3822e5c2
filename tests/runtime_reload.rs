//! Reload under fire, on real scene files: a copy of the demo scene plays headless for 20 s
//! while another thread rewrites its scene.toml 30 times, 0.55 s apart (wider than the
//! debounce), alternately valid and broken (truncated TOML, a missing picture, a corrupt
//! PNG, a path outside the folder, motion keys out of range, a `path` CSV with NaN), and
//! alternately by atomic rename and by one in-place write; some valid versions give the
//! robot a path. The daemon must keep playing, present a picture at every deadline, and
//! count exactly the applied and rejected reloads.

use std::path::{Path, PathBuf};
use std::time::Duration;

use inbetween::runtime::scene_content::SceneLoader;
use inbetween::runtime::{Loader, NullSink, Options, Runtime, StopReason, watcher};
use testkit::write_whole;

/// A fresh copy of `scenes/demo/` in `demo/` of a new temporary folder; returns its scene
/// file.
fn copy_demo(name: &str) -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/demo");
    let base = std::env::temp_dir().join(format!("inbetween-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let dir = base.join("demo");
    std::fs::create_dir_all(&dir).unwrap();
    for entry in std::fs::read_dir(&src).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), dir.join(entry.file_name())).unwrap();
    }
    dir.join("scene.toml")
}

/// Replaces the first occurrence of `from` (which must be there) by `to`.
fn edit(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "the demo scene has `{from}`");
    text.replacen(from, to, 1)
}

/// The `k`-th broken rewrite of the demo text (seven kinds in turn); files it needs beside
/// the scene (a corrupt PNG) are written first, completely, under their final name.
fn broken(demo: &str, dir: &Path, k: usize) -> String {
    match k % 7 {
        // Truncated TOML: cut inside an inline table, at a different place each time.
        0 => {
            let cut = demo.find("sway = {").unwrap() + 12 + k;
            demo[..cut].to_string()
        }
        // A picture that does not exist.
        1 => edit(demo, "\"bush.png\"", &format!("\"bush-gone-{k}.png\"")),
        // A PNG whose data is cut short after a valid header.
        2 => {
            let name = format!("corrupt-{k}.png");
            let png = std::fs::read(dir.join("bush.png")).unwrap();
            std::fs::write(dir.join(&name), &png[..png.len() / 3]).unwrap();
            edit(demo, "\"plantPurple.png\"", &format!("\"{name}\""))
        }
        // A path leaving the scene's folder (to a file that exists there).
        3 => edit(demo, "\"bush.png\"", "\"../outside-bush.png\""),
        // The robot's motion keys out of range: more than the fitted innovations, or a
        // negative overshoot.
        4 => edit(demo, "period = 0.9", "period = 0.9\nvariation = 2"),
        5 => edit(demo, "period = 0.9", "period = 0.9\novershoot = -0.1"),
        // A path whose CSV holds NaN.
        _ => {
            let name = format!("walk-{k}.csv");
            std::fs::write(dir.join(&name), "t,x\n0,0\n1,NaN\n2,3\n").unwrap();
            edit(
                demo,
                "period = 0.9",
                &format!(
                    "period = 0.9\npath = {{ to = [20, 0], source = \"{name}\", column = \"x\" }}"
                ),
            )
        }
    }
}

#[test]
fn thirty_rewrites_of_the_demo_half_broken_never_stop_playback() {
    // The watcher's log lines (one per reload) show with `--nocapture`.
    let _ = tracing_subscriber::fmt().with_test_writer().try_init();
    let file = copy_demo("fire");
    let dir = file.parent().unwrap().to_path_buf();
    std::fs::copy(
        dir.join("bush.png"),
        dir.parent().unwrap().join("outside-bush.png"),
    )
    .unwrap();
    let demo = std::fs::read_to_string(&file).unwrap();
    let initial = SceneLoader::default().load(&file).unwrap();
    let fps = 30;
    let runtime = Runtime::new(
        initial.clone(),
        Options {
            fps,
            frames: Some(20 * fps as u64),
            ..Options::default()
        },
    );
    let spec = watcher::WatchSpec {
        main: file.clone(),
        side: None,
    };
    let w = watcher::spawn(
        SceneLoader::default(),
        &spec,
        initial,
        runtime.swapper(),
        runtime.metrics(),
    )
    .unwrap();
    let (writer_file, writer_dir) = (file.clone(), dir.clone());
    let writer = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(500));
        for i in 0..30usize {
            // Valid and broken alternate; the way of writing alternates every two rewrites,
            // so both kinds are written both ways.
            let text = if i % 2 == 0 {
                let moved = edit(
                    &demo,
                    "at = [196, 96]",
                    &format!("at = [{}, 96]", 150 + 3 * i),
                );
                if i % 4 == 0 {
                    edit(
                        &moved,
                        "period = 0.9",
                        "period = 0.9\npath = { to = [30, 0], source = \"pendulum\" }",
                    )
                } else {
                    moved
                }
            } else {
                broken(&demo, &writer_dir, i / 2)
            };
            write_whole(&writer_file, text.as_bytes(), (i / 2) % 2 == 0);
            std::thread::sleep(Duration::from_millis(550));
        }
    });
    let (reason, stats) = runtime.run(&mut NullSink).unwrap();
    writer.join().unwrap();
    drop(w);
    println!("{}", serde_json::to_string_pretty(&stats).unwrap());
    assert_eq!(reason, StopReason::Limit);
    assert_eq!(stats.frames_presented, 600, "a picture at every deadline");
    // Deadlines the display loop itself was late for depend on the machine's scheduling:
    // reported (in the stats printed above), asserted only by the bench.
    assert_eq!(stats.reloads_applied, 15);
    assert_eq!(stats.reloads_rejected, 15);
    std::fs::remove_dir_all(dir.parent().unwrap()).unwrap();
}
