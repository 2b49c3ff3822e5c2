//! Determinism of playback: the picture of frame n is a function of the content, the seed
//! and n. Frames drawn straight through equal frames drawn with skips (also when the real
//! runtime skips because the producer fell behind), a frame near n = 10^8 drawn directly
//! equals the one stepped to from its block start, and two daemons on the same `--epoch`
//! started 3 s apart write identical PNGs for the same frame indices.

use std::path::Path;
use std::process::Command;
use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use inbetween::raster::{Pixmap, load_straight_rgba};
use inbetween::runtime::sink::PngDirSink;
use inbetween::runtime::{Content, Options, Playback, Rotation, Runtime, TestPattern, View};

const SIZE: (u32, u32) = (320, 180);

fn playback(content: Arc<TestPattern>) -> Playback<TestPattern> {
    Playback::new(content, 42, SIZE, Rotation::None, 0)
}

fn frame(p: &mut Playback<TestPattern>, n: u64) -> Pixmap {
    let mut out = Pixmap::new(SIZE.0, SIZE.1);
    p.render(n, &mut out);
    out
}

#[test]
fn straight_through_and_skipping_draw_identical_frames() {
    let content = TestPattern::default().shared();
    let mut straight = playback(content.clone());
    let all: Vec<Pixmap> = (0..2000).map(|n| frame(&mut straight, n)).collect();
    let mut skipping = playback(content);
    for n in [0u64, 1, 2, 50, 51, 1769, 1770, 1799, 1800, 1801, 300, 1999] {
        assert_eq!(frame(&mut skipping, n), all[n as usize], "frame {n}");
    }
}

#[test]
fn frame_near_1e8_drawn_directly_equals_stepping_from_its_block_start() {
    let content = TestPattern::default().shared();
    let n = 100_000_017u64;
    let direct = frame(&mut playback(content.clone()), n);
    let mut stepped = playback(content);
    let block_start = (n / 1800) * 1800 - 30;
    let mut last = None;
    for k in block_start..=n {
        last = Some(frame(&mut stepped, k));
    }
    assert_eq!(last.unwrap(), direct);
}

/// The test pattern, slow to draw on some frames, so the real producer falls behind.
struct Sluggish(TestPattern);

impl Content for Sluggish {
    type State = <TestPattern as Content>::State;
    fn canvas_size(&self) -> (u32, u32) {
        self.0.canvas_size()
    }
    fn new_state(&self, seed: u64, out: (u32, u32)) -> Self::State {
        self.0.new_state(seed, out)
    }
    fn render(&self, state: &mut Self::State, n: u64, view: &View, out: &mut Pixmap) {
        if n % 9 == 4 {
            std::thread::sleep(Duration::from_millis(90));
        }
        self.0.render(state, n, view, out);
    }
}

#[test]
fn frames_the_runtime_presents_after_skipping_equal_straight_through_frames() {
    let dir = std::env::temp_dir().join(format!("inbetween-skips-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let runtime = Runtime::new(
        Arc::new(Sluggish(TestPattern::default())),
        Options {
            seed: 42,
            out_size: Some(SIZE),
            frames: Some(90),
            ..Options::default()
        },
    );
    let (_, stats) = runtime.run(&mut PngDirSink::create(&dir).unwrap()).unwrap();
    println!("{} misses, {} skipped", stats.misses, stats.frames_skipped);
    assert!(stats.frames_skipped > 0, "the producer skipped frames");
    let mut straight = playback(TestPattern::default().shared());
    let mut compared = 0;
    for n in 0..200u64 {
        let path = PngDirSink::frame_path(&dir, n);
        let want = frame(&mut straight, n);
        if path.exists() {
            let got = load_straight_rgba(&path).unwrap().into_raw();
            assert_eq!(got, want.to_straight(), "frame {n}");
            compared += 1;
        }
    }
    assert!(compared > 30, "compared {compared} frames");
    std::fs::remove_dir_all(&dir).unwrap();
}

fn pngs(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn two_daemons_on_one_epoch_started_3_s_apart_write_identical_frames() {
    let base = std::env::temp_dir().join(format!("inbetween-epoch-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let epoch = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_secs()
        - 10;
    let start = |name: &str| {
        let dir = base.join(name);
        let child = Command::new(env!("CARGO_BIN_EXE_inbetween"))
            .args(["play", "--seconds", "5", "--size", "320x180", "--epoch"])
            .arg(epoch.to_string())
            .arg("--sink")
            .arg(format!("png:{}", dir.display()))
            .spawn()
            .unwrap();
        (child, dir)
    };
    let (mut first, dir_a) = start("a");
    std::thread::sleep(Duration::from_secs(3));
    let (mut second, dir_b) = start("b");
    assert!(first.wait().unwrap().success());
    assert!(second.wait().unwrap().success());
    let (a, b) = (pngs(&dir_a), pngs(&dir_b));
    let common: Vec<&String> = a.iter().filter(|f| b.contains(f)).collect();
    println!(
        "first wrote {} .. {}, second {} .. {}, {} in common",
        a[0],
        a[a.len() - 1],
        b[0],
        b[b.len() - 1],
        common.len()
    );
    assert!(b[0] > a[0], "the second daemon joined the clock later");
    assert!(common.len() >= 20, "only {} frames in common", common.len());
    for f in common {
        let (x, y) = (
            std::fs::read(dir_a.join(f)).unwrap(),
            std::fs::read(dir_b.join(f)).unwrap(),
        );
        assert!(x == y, "{f} differs");
    }
    std::fs::remove_dir_all(&base).unwrap();
}
