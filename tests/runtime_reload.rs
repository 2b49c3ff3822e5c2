//! Reload under fire: 20 s of headless playback while another thread rewrites the watched
//! file 30 times, 0.6 s apart (wider than the debounce), alternately valid and broken, and
//! alternately by atomic rename and by one in-place write. The daemon must keep playing,
//! present a picture at every deadline, and count exactly the applied and rejected reloads.

use std::path::Path;
use std::time::Duration;

use inbetween::runtime::test_pattern::TestPatternLoader;
use inbetween::runtime::{Loader, NullSink, Options, Runtime, StopReason, watcher};

const BROKEN: [&[u8]; 5] = [
    // Truncated TOML.
    b"[test_pattern]\ncanvas = [320, ",
    // A value that fails validation.
    b"[test_pattern]\ncanvas = [0, 240]\n",
    // An unknown key.
    b"[test_pattern]\ncanvass = [320, 240]\n",
    // Not text at all.
    b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xff",
    // A bar larger than the canvas.
    b"[test_pattern]\ncanvas = [320, 240]\nbar_size = [10, 999]\n",
];

fn write(path: &Path, bytes: &[u8], atomic: bool) {
    if atomic {
        let tmp = path.with_extension("toml.tmp");
        std::fs::write(&tmp, bytes).unwrap();
        std::fs::rename(&tmp, path).unwrap();
    } else {
        std::fs::write(path, bytes).unwrap();
    }
}

#[test]
fn thirty_rewrites_half_broken_never_stop_playback() {
    let dir = std::env::temp_dir().join(format!("inbetween-fire-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("scene.toml");
    std::fs::write(&file, "[test_pattern]\ncanvas = [320, 240]\n").unwrap();
    let initial = TestPatternLoader.load(&file).unwrap();
    let fps = 30;
    let runtime = Runtime::new(
        initial.clone(),
        Options {
            fps,
            frames: Some(20 * fps as u64),
            out_size: Some((320, 240)),
            ..Options::default()
        },
    );
    let spec = watcher::WatchSpec {
        main: file.clone(),
        side: None,
    };
    let w = watcher::spawn(
        TestPatternLoader,
        &spec,
        initial,
        runtime.swapper(),
        runtime.metrics(),
    )
    .unwrap();
    let writer_file = file.clone();
    let writer = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(500));
        for i in 0..30usize {
            // Valid and broken alternate; the way of writing alternates every two rewrites,
            // so both kinds are written both ways.
            let valid = i % 2 == 0;
            let atomic = (i / 2) % 2 == 0;
            let bytes: Vec<u8> = if valid {
                format!(
                    "[test_pattern]\ncanvas = [320, 240]\nbar = [{}, 10, 10]\n",
                    i * 8
                )
                .into_bytes()
            } else {
                BROKEN[(i / 2) % BROKEN.len()].to_vec()
            };
            write(&writer_file, &bytes, atomic);
            std::thread::sleep(Duration::from_millis(600));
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
    std::fs::remove_dir_all(&dir).unwrap();
}
