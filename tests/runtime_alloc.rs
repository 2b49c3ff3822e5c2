//! Heap discipline of the runtime, measured by a counting global allocator: steady-state
//! playback (of the test pattern and of the demo scene) allocates nothing per frame, and
//! 100 hot reloads leak nothing.
//!
//! The counter is one for the whole process, so this test has no libtest harness
//! (`harness = false` in Cargo.toml): the harness's own threads allocate (its "has been
//! running for over 60 seconds" notice for tests waiting their turn fell into a
//! measurement once). `main` runs the cases one after another; an argument that is not a
//! flag runs only the cases whose names contain it.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::PathBuf;
use std::sync::atomic::{AtomicI64, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use inbetween::content::scene::SceneLoader;
use inbetween::content::test_pattern::TestPattern;
use inbetween::runtime::pool::Frame;
use inbetween::runtime::{Content, Loader, Options, Runtime, Sink, StopReason, watcher};

struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);
static LIVE_BYTES: AtomicI64 = AtomicI64::new(0);

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        LIVE_BYTES.fetch_add(layout.size() as i64, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE_BYTES.fetch_sub(layout.size() as i64, Ordering::Relaxed);
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        LIVE_BYTES.fetch_add(layout.size() as i64, Ordering::Relaxed);
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        LIVE_BYTES.fetch_add(new_size as i64 - layout.size() as i64, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

/// Records the allocation counter at two presentation counts.
struct Probe {
    presented: u64,
    marks: [u64; 2],
    at: [u64; 2],
    fresh: u64,
}

impl Sink for Probe {
    fn present(&mut self, frame: &Frame, fresh: bool) -> anyhow::Result<()> {
        std::hint::black_box(frame.pixmap.data()[0]);
        self.presented += 1;
        self.fresh += fresh as u64;
        for k in 0..2 {
            if self.presented == self.marks[k] {
                self.at[k] = ALLOCATIONS.load(Ordering::Relaxed);
            }
        }
        Ok(())
    }
}

/// Plays `content` for 240 deadlines and returns the allocations counted between
/// presentation 60 and 230 (after warm-up: first frames, a cross-fade's first use).
fn steady_state_allocations<C: Content>(content: Arc<C>, out_size: (u32, u32), fps: u32) -> u64 {
    let options = Options {
        fps,
        frames: Some(240),
        out_size: Some(out_size),
        crossfade_frames: 8,
        ..Options::default()
    };
    let runtime = Runtime::new(content, options);
    let mut probe = Probe {
        presented: 0,
        marks: [60, 230],
        at: [0, 0],
        fresh: 0,
    };
    let (reason, stats) = runtime.run(&mut probe).unwrap();
    assert_eq!(reason, StopReason::Limit);
    assert_eq!(stats.frames_presented, 240);
    assert!(
        probe.fresh > 40,
        "the producer drew frames: {} fresh",
        probe.fresh
    );
    println!(
        "allocations between presentation 60 and 230: {} ({} misses)",
        probe.at[1] - probe.at[0],
        stats.misses
    );
    probe.at[1] - probe.at[0]
}

fn steady_state_playback_allocates_nothing_per_frame() {
    assert_eq!(
        steady_state_allocations(TestPattern::default().shared(), (640, 480), 30),
        0
    );
}

fn demo_scene() -> PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/demo/scene.toml")
}

fn steady_state_playback_of_the_demo_scene_allocates_nothing_per_frame() {
    let demo = SceneLoader::default().load(&demo_scene()).unwrap();
    let size = demo.canvas_size();
    assert_eq!(steady_state_allocations(demo, size, 30), 0);
}

fn steady_state_playback_of_the_garden_with_forecast_layers_allocates_nothing_per_frame() {
    // The adventurer's layer is forecast by BARMA (variation = 1) and resampled when the
    // clock is faster than the scene: 60 fps here.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/garden/scene.toml");
    let garden = SceneLoader::default().load(&path).unwrap();
    assert_eq!(steady_state_allocations(garden, (480, 270), 60), 0);
}

fn steady_state_playback_of_a_character_with_a_path_and_a_retarget_allocates_nothing() {
    // The garden's adventurer travels along a CSV path and a retarget drives her layer by a
    // pendulum (her layer's own forecast aside). At 30 fps: a pendulum keeps her layer
    // mid-way between the poses, so every frame is a full morph.
    let dir = testkit::scene_copy("garden", "alloc-path").unwrap();
    let scene = dir.path().join("scene.toml");
    let text = std::fs::read_to_string(&scene).unwrap().replacen(
        "overshoot = 0.05",
        "path = { to = [80, -10], source = \"walk.csv\", column = \"x\" }\novershoot = 0.05",
        1,
    );
    std::fs::write(&scene, text).unwrap();
    let walk: String = (0..90)
        .map(|k| format!("{k},{}\n", (k as f64 * 0.07).sin()))
        .collect();
    std::fs::write(dir.path().join("walk.csv"), format!("frame,x\n{walk}")).unwrap();
    let retarget = std::fs::read_to_string(dir.path().join("retarget.toml")).unwrap();
    std::fs::write(
        dir.path().join("retarget.toml"),
        format!(
            "{retarget}\n[wave]\ncomponent = \"adventurer\"\nlayer = \"all\"\n\
             source = \"pendulum\"\namplitude_deg = 15\nlength_m = 0.3\n"
        ),
    )
    .unwrap();
    let garden = SceneLoader::default().load(&scene).unwrap();
    let adventurer = &garden.motions()[3];
    assert!(adventurer.path.is_some() && adventurer.layers[0].drive.is_some());
    assert_eq!(steady_state_allocations(garden, (480, 270), 30), 0);
}

fn steady_state_playback_of_a_varied_walk_loop_allocates_nothing() {
    // Eight key poses round, each step's timing varied by the phase model (variation 1):
    // every frame picks its step and draws it.
    let Some(data) = testkit::shared_data() else {
        return;
    };
    let dir = testkit::TempDir::new("alloc-walk").unwrap();
    let mut names = Vec::new();
    for k in 0..8 {
        let name = format!("robot_walk{k}.png");
        std::fs::copy(
            data.join("registry/toon/robot").join(&name),
            dir.path().join(&name),
        )
        .unwrap();
        names.push(format!("\"{name}\""));
    }
    let scene = dir.path().join("scene.toml");
    std::fs::write(
        &scene,
        format!(
            "[scene]\nsize = [240, 160]\n\n[[actor]]\nname = \"robot\"\nposes = [{}]\n\
             cycle = \"loop\"\nat = [70, 20]\nperiod = 1\nvariation = 1\n",
            names.join(", ")
        ),
    )
    .unwrap();
    let walk = SceneLoader::default().load(&scene).unwrap();
    assert_eq!(steady_state_allocations(walk, (240, 160), 30), 0);
}

/// A fresh copy of `scenes/demo/` in a temporary folder; returns its scene file.
fn copy_demo(name: &str) -> PathBuf {
    let src = demo_scene().parent().unwrap().to_path_buf();
    let dir = std::env::temp_dir().join(format!("inbetween-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for entry in std::fs::read_dir(&src).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), dir.join(entry.file_name())).unwrap();
    }
    dir.join("scene.toml")
}

fn hundred_reloads_of_the_demo_leave_the_heap_where_the_first_left_it() {
    let file = copy_demo("leak");
    let watched = file.clone();
    let options = Options {
        crossfade_frames: 4,
        ..Options::default()
    };
    let initial = SceneLoader::default().load(&file).unwrap();
    let runtime = Runtime::new(initial.clone(), options);
    let metrics = runtime.metrics();
    let stop = runtime.stop_flag();
    let spec = watcher::WatchSpec {
        main: watched.clone(),
        side: None,
    };
    let w = watcher::spawn(
        SceneLoader::default(),
        &spec,
        initial,
        runtime.swapper(),
        metrics.clone(),
    )
    .unwrap();
    let demo = std::fs::read_to_string(&file).unwrap();
    let live = Arc::new(Mutex::new(Vec::new()));
    let live_out = live.clone();
    let driver = std::thread::spawn(move || {
        let wait_applied = |n: u64| {
            let since = Instant::now();
            while metrics.snapshot().reloads_applied < n {
                assert!(
                    since.elapsed() < Duration::from_secs(30),
                    "reload {n} never applied"
                );
                std::thread::sleep(Duration::from_millis(5));
            }
            // Let the cross-fade from the old content finish and free it.
            std::thread::sleep(Duration::from_millis(200));
        };
        for n in 1..=100 {
            // The same scene each time (only a comment differs, so it is a new version),
            // written alternately by a rename over the file and in place.
            let text = format!("{demo}\n# reload {n}\n");
            testkit::write_whole(&file, text.as_bytes(), n % 2 == 0);
            wait_applied(n);
            live_out
                .lock()
                .unwrap()
                .push(LIVE_BYTES.load(Ordering::Relaxed));
        }
        stop.store(true, Ordering::Relaxed);
    });
    let (reason, stats) = runtime.run(&mut inbetween::runtime::NullSink).unwrap();
    driver.join().unwrap();
    drop(w);
    let live = live.lock().unwrap();
    let (first, last) = (live[0], live[99]);
    println!(
        "live heap after reload 1: {first} B, 10: {} B, 50: {} B, 100: {last} B ({} applied)",
        live[9], live[49], stats.reloads_applied
    );
    assert_eq!(reason, StopReason::Stopped);
    assert_eq!(stats.reloads_applied, 100);
    assert!(
        (last - first).abs() <= 64 * 1024,
        "heap grew by {} B",
        last - first
    );
    std::fs::remove_dir_all(watched.parent().unwrap()).unwrap();
}

fn main() {
    testkit::run_cases(&[
        (
            "steady_state_playback_allocates_nothing_per_frame",
            steady_state_playback_allocates_nothing_per_frame,
        ),
        (
            "steady_state_playback_of_the_demo_scene_allocates_nothing_per_frame",
            steady_state_playback_of_the_demo_scene_allocates_nothing_per_frame,
        ),
        (
            "steady_state_playback_of_the_garden_with_forecast_layers_allocates_nothing_per_frame",
            steady_state_playback_of_the_garden_with_forecast_layers_allocates_nothing_per_frame,
        ),
        (
            "steady_state_playback_of_a_character_with_a_path_and_a_retarget_allocates_nothing",
            steady_state_playback_of_a_character_with_a_path_and_a_retarget_allocates_nothing,
        ),
        (
            "steady_state_playback_of_a_varied_walk_loop_allocates_nothing",
            steady_state_playback_of_a_varied_walk_loop_allocates_nothing,
        ),
        (
            "hundred_reloads_of_the_demo_leave_the_heap_where_the_first_left_it",
            hundred_reloads_of_the_demo_leave_the_heap_where_the_first_left_it,
        ),
    ]);
}
