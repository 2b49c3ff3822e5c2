//! Heap discipline of the runtime, measured by a counting global allocator: steady-state
//! playback (of the test pattern and of the demo scene) allocates nothing per frame, and
//! 100 hot reloads leak nothing.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::PathBuf;
use std::sync::atomic::{AtomicI64, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use inbetween::runtime::pool::Frame;
use inbetween::runtime::scene_content::SceneLoader;
use inbetween::runtime::test_pattern::TestPatternLoader;
use inbetween::runtime::{
    Content, Loader, Options, Runtime, Sink, StopReason, TestPattern, watcher,
};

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

/// The tests share one process-wide counter: run them one at a time.
static SERIAL: Mutex<()> = Mutex::new(());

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
fn steady_state_allocations<C: Content>(content: Arc<C>, out_size: (u32, u32)) -> u64 {
    let options = Options {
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

#[test]
fn steady_state_playback_allocates_nothing_per_frame() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    assert_eq!(
        steady_state_allocations(TestPattern::default().shared(), (640, 480)),
        0
    );
}

fn demo_scene() -> PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/demo/scene.toml")
}

#[test]
fn steady_state_playback_of_the_demo_scene_allocates_nothing_per_frame() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let demo = SceneLoader::default().load(&demo_scene()).unwrap();
    let size = demo.canvas_size();
    assert_eq!(steady_state_allocations(demo, size), 0);
}

#[test]
fn hundred_reloads_leave_the_heap_where_the_first_left_it() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = std::env::temp_dir().join(format!("inbetween-leak-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("pattern.toml");
    std::fs::write(&file, "[test_pattern]\ncanvas = [320, 240]\n").unwrap();
    let options = Options {
        out_size: Some((320, 240)),
        crossfade_frames: 4,
        ..Options::default()
    };
    let initial = {
        use inbetween::runtime::Loader;
        TestPatternLoader.load(&file).unwrap()
    };
    let runtime = Runtime::new(initial.clone(), options);
    let metrics = runtime.metrics();
    let stop = runtime.stop_flag();
    let spec = watcher::WatchSpec {
        main: file.clone(),
        side: None,
    };
    let w = watcher::spawn(
        TestPatternLoader,
        &spec,
        initial,
        runtime.swapper(),
        metrics.clone(),
    )
    .unwrap();
    let requests = w.requests();
    let live = Arc::new(Mutex::new((0i64, 0i64)));
    let live_out = live.clone();
    let driver = std::thread::spawn(move || {
        let wait_applied = |n: u64| {
            let since = Instant::now();
            while metrics.snapshot().reloads_applied < n {
                assert!(
                    since.elapsed() < Duration::from_secs(20),
                    "reload {n} never applied"
                );
                std::thread::sleep(Duration::from_millis(5));
            }
            // Let the cross-fade from the old content finish and free it.
            std::thread::sleep(Duration::from_millis(250));
        };
        requests.send(()).unwrap();
        wait_applied(1);
        let after_first = LIVE_BYTES.load(Ordering::Relaxed);
        for n in 2..=100 {
            requests.send(()).unwrap();
            wait_applied(n);
        }
        let after_last = LIVE_BYTES.load(Ordering::Relaxed);
        *live_out.lock().unwrap() = (after_first, after_last);
        stop.store(true, Ordering::Relaxed);
    });
    let (reason, stats) = runtime.run(&mut inbetween::runtime::NullSink).unwrap();
    driver.join().unwrap();
    drop(w);
    let (first, last) = *live.lock().unwrap();
    println!(
        "live heap after reload 1: {first} B, after reload 100: {last} B ({} applied)",
        stats.reloads_applied
    );
    assert_eq!(reason, StopReason::Stopped);
    assert_eq!(stats.reloads_applied, 100);
    assert!(
        (last - first).abs() <= 64 * 1024,
        "heap grew by {} B",
        last - first
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
