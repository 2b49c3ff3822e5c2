//! Determinism of playback: the picture of frame n is a function of the content, the seed
//! and n, for the test pattern and for the demo scene. Frames drawn straight through equal
//! frames drawn with skips (also when the real runtime skips because the producer fell
//! behind), a frame near n = 10^8 drawn directly equals the one stepped to from its block
//! start, the seed (the scene's own, or `--seed`) decides the motion, and two daemons on the
//! same `--epoch` started 3 s apart write identical PNGs for the same frame indices.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use inbetween::content::scene::{SceneContent, SceneLoader};
use inbetween::content::test_pattern::TestPattern;
use inbetween::raster::{Pixmap, load_straight_rgba};
use inbetween::render::Renderer;
use inbetween::runtime::sink::PngDirSink;
use inbetween::runtime::{Content, Loader, Options, Playback, Rotation, Runtime, View};

const SIZE: (u32, u32) = (320, 180);

/// Block length of every blocked motion (60 s at 30 fps) and the fade into the next block.
const BLOCK: u64 = 1800;
const FADE: u64 = 30;

fn demo() -> Arc<SceneContent> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/demo/scene.toml");
    SceneLoader::default().load(&path).unwrap()
}

fn garden() -> Arc<SceneContent> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/garden/scene.toml");
    SceneLoader::default().load(&path).unwrap()
}

fn playback<C: Content>(content: Arc<C>, seed: Option<u64>) -> Playback<C> {
    Playback::new(content, seed, SIZE, 30, Rotation::None, 0)
}

fn frame<C: Content>(p: &mut Playback<C>, n: u64) -> Pixmap {
    let mut out = Pixmap::new(SIZE.0, SIZE.1);
    p.render(n, &mut out);
    out
}

fn straight_equals_skipping<C: Content>(content: Arc<C>) {
    let mut straight = playback(content.clone(), Some(42));
    let all: Vec<Pixmap> = (0..2000).map(|n| frame(&mut straight, n)).collect();
    let mut skipping = playback(content, Some(42));
    for n in [0u64, 1, 2, 50, 51, 1769, 1770, 1799, 1800, 1801, 300, 1999] {
        assert!(frame(&mut skipping, n) == all[n as usize], "frame {n}");
    }
}

#[test]
fn straight_through_and_skipping_draw_identical_frames() {
    straight_equals_skipping(TestPattern::default().shared());
}

#[test]
fn straight_through_and_skipping_draw_identical_frames_of_the_demo() {
    straight_equals_skipping(demo());
}

/// A frame pool hands the renderer the same few buffers again and again; it then restores
/// only what the actors covered. The frames must equal frames drawn into fresh buffers,
/// also after someone else wrote into a buffer and after a frame was skipped.
#[test]
fn reused_pool_buffers_draw_the_same_frames_as_fresh_ones_on_the_demo() {
    let mut fresh = playback(demo(), Some(7));
    let mut pooled = playback(demo(), Some(7));
    let mut pool: Vec<Pixmap> = (0..3).map(|_| Pixmap::new(SIZE.0, SIZE.1)).collect();
    let mut changed = 0;
    let mut previous = frame(&mut fresh, 0);
    for n in (0..240u64).filter(|n| n % 37 != 36) {
        let buffer = &mut pool[n as usize % 3];
        if n % 50 == 49 {
            buffer.data_mut()[..4000].fill(200);
        }
        pooled.render(n, buffer);
        let expected = frame(&mut fresh, n);
        assert!(*buffer == expected, "frame {n}");
        changed += usize::from(expected != previous);
        previous = expected;
    }
    assert!(
        changed > 150,
        "the demo moves: {changed} frames differ from the one before"
    );
}

/// A frame drawn in two bands on two threads is byte for byte the frame drawn whole, at
/// every split the renderer picks as the actors move, letterboxed and turned.
#[test]
fn frames_drawn_in_two_bands_equal_frames_drawn_on_one_thread() {
    let content = demo();
    let scene = content.prepared();
    let (mut one, mut two) = (Renderer::new(), Renderer::parallel());
    let mut pool: Vec<Pixmap> = (0..2).map(|_| Pixmap::new(1280, 720)).collect();
    for (k, rotation) in (0..60).zip([Rotation::None, Rotation::Cw90].iter().cycle()) {
        let view = View::fit(scene.size, (1280, 720), *rotation);
        let poses: Vec<f64> = (0..scene.actors.len())
            .map(|i| (k as f64 * 0.21 + i as f64).sin() * 0.7 + 0.3)
            .collect();
        let mut whole = Pixmap::new(1280, 720);
        one.render(scene, &poses, &view, [0, 0, 0, 255], &mut whole);
        let banded = &mut pool[k % 2];
        two.render(scene, &poses, &view, [0, 0, 0, 255], banded);
        assert!(*banded == whole, "frame {k}");
    }
}

fn near_1e8_equals_stepping<C: Content>(content: Arc<C>) {
    let n = 100_000_017u64;
    let direct = frame(&mut playback(content.clone(), Some(42)), n);
    let mut stepped = playback(content, Some(42));
    let block_start = (n / BLOCK) * BLOCK - FADE;
    let mut last = None;
    for k in block_start..=n {
        last = Some(frame(&mut stepped, k));
    }
    assert!(last.unwrap() == direct);
}

#[test]
fn frame_near_1e8_drawn_directly_equals_stepping_from_its_block_start() {
    near_1e8_equals_stepping(TestPattern::default().shared());
}

#[test]
fn demo_frame_near_1e8_drawn_directly_equals_stepping_from_its_block_start() {
    near_1e8_equals_stepping(demo());
}

#[test]
fn garden_frame_near_1e8_drawn_directly_equals_stepping_from_its_block_start() {
    // The adventurer forecasts its layer by BARMA (variation = 1).
    near_1e8_equals_stepping(garden());
}

#[test]
fn the_seed_decides_the_demo_motion_and_defaults_to_the_scene_seed() {
    let content = demo();
    let frames = [0u64, 45, 900, 5000];
    let draw = |seed: Option<u64>| -> Vec<Pixmap> {
        let mut p = playback(content.clone(), seed);
        frames.iter().map(|&n| frame(&mut p, n)).collect()
    };
    let (one, one_again, two) = (draw(Some(1)), draw(Some(1)), draw(Some(2)));
    for (k, n) in frames.iter().enumerate() {
        assert!(one[k] == one_again[k], "seed 1 twice, frame {n}");
        if *n > 0 {
            // Frame 0 may agree: each sway starts from its own warm-up, but the gusts
            // differ from then on.
            assert!(one[k] != two[k], "seeds 1 and 2 draw frame {n} alike");
        }
    }
    // The demo's scene.toml says `seed = 2026`: no seed means that one.
    assert!(
        draw(None) == draw(Some(2026)),
        "the scene's seed is the default"
    );
}

/// A content slow to draw on some frames, so the real producer falls behind.
struct Sluggish<C>(Arc<C>);

impl<C: Content> Content for Sluggish<C> {
    type State = C::State;
    fn canvas_size(&self) -> (u32, u32) {
        self.0.canvas_size()
    }
    fn new_state(&self, seed: Option<u64>, out: (u32, u32), fps: u32) -> Self::State {
        self.0.new_state(seed, out, fps)
    }
    fn render(&self, state: &mut Self::State, n: u64, view: &View, out: &mut Pixmap) {
        if n % 9 == 4 {
            std::thread::sleep(Duration::from_millis(90));
        }
        self.0.render(state, n, view, out);
    }
}

fn presented_after_skips_equal_straight<C: Content>(content: Arc<C>, name: &str) {
    let dir = std::env::temp_dir().join(format!("inbetween-skips-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let runtime = Runtime::new(
        Arc::new(Sluggish(content.clone())),
        Options {
            seed: Some(42),
            out_size: Some(SIZE),
            frames: Some(90),
            ..Options::default()
        },
    );
    let (_, stats) = runtime.run(&mut PngDirSink::create(&dir).unwrap()).unwrap();
    println!(
        "{name}: {} misses, {} skipped",
        stats.misses, stats.frames_skipped
    );
    assert!(stats.frames_skipped > 0, "the producer skipped frames");
    let mut straight = playback(content, Some(42));
    let mut compared = 0;
    for n in 0..200u64 {
        let path = PngDirSink::frame_path(&dir, n);
        let want = frame(&mut straight, n);
        if path.exists() {
            let got = load_straight_rgba(&path).unwrap().into_raw();
            assert!(got == want.to_straight(), "frame {n}");
            compared += 1;
        }
    }
    assert!(compared > 30, "compared {compared} frames");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn frames_the_runtime_presents_after_skipping_equal_straight_through_frames() {
    presented_after_skips_equal_straight(TestPattern::default().shared(), "pattern");
}

#[test]
fn demo_frames_the_runtime_presents_after_skipping_equal_straight_through_frames() {
    presented_after_skips_equal_straight(demo(), "demo");
}

fn pngs(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// `inbetween play` of `scene` (the embedded demo when empty) for 7 s on `epoch` into a PNG
/// folder, small frames so that a loaded machine still writes most of them.
fn start_daemon(
    base: &Path,
    scene: &str,
    name: &str,
    epoch: u64,
) -> (std::process::Child, PathBuf) {
    let dir = base.join(name);
    let child = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .arg("play")
        .args((!scene.is_empty()).then_some(scene))
        .args(["--seconds", "7", "--size", "160x90", "--epoch"])
        .arg(epoch.to_string())
        .arg("--sink")
        .arg(format!("png:{}", dir.display()))
        .env("DISPLAY", "")
        .spawn()
        .unwrap();
    (child, dir)
}

#[test]
fn two_daemons_on_one_epoch_started_3_s_apart_write_identical_frames_of_the_demo() {
    two_daemons_3_s_apart_agree("", "demo");
}

#[test]
fn two_daemons_on_one_epoch_started_3_s_apart_write_identical_frames_of_the_garden() {
    // The adventurer's layer forecasts by BARMA: fit its model first (stored beside the
    // scene), so both daemons start playing at once.
    garden();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/garden/scene.toml");
    two_daemons_3_s_apart_agree(scene.to_str().unwrap(), "garden");
}

fn two_daemons_3_s_apart_agree(scene: &str, name: &str) {
    let base = std::env::temp_dir().join(format!("inbetween-epoch-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let epoch = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_secs()
        - 10;
    let (mut first, dir_a) = start_daemon(&base, scene, "a", epoch);
    std::thread::sleep(Duration::from_secs(3));
    let (mut second, dir_b) = start_daemon(&base, scene, "b", epoch);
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
