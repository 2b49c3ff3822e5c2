//! Heap discipline of the scene editor, measured by a counting global allocator (as
//! `runtime_alloc` measures the player): at 1280x720 its per-frame work (input, motion,
//! drawing, overlays and text) allocates nothing while the demo plays, while an actor is
//! dragged, and while a sway's pivot is dragged; only the saves at the drags' ends do.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use glam::Vec2;
use inbetween::author::editor::{Editor, Input};
use inbetween::testdata::TempDir;

struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

fn demo_copy() -> TempDir {
    let dir = TempDir::new("edit-alloc").unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/demo");
    for entry in std::fs::read_dir(src).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), dir.path().join(entry.file_name())).unwrap();
    }
    dir
}

/// Runs `frames` editor frames with the input `at(k)` for frame k; returns the
/// allocations counted over the last `frames - warm` of them.
fn allocations(
    editor: &mut Editor,
    buffer: &mut [u32],
    frames: u32,
    warm: u32,
    at: impl Fn(u32) -> Input,
) -> u64 {
    let mut before = 0;
    for k in 0..frames {
        if k == warm {
            before = ALLOCATIONS.load(Ordering::Relaxed);
        }
        let quit = editor.frame(&at(k), 1.0 / 30.0, buffer);
        assert!(!quit);
    }
    ALLOCATIONS.load(Ordering::Relaxed) - before
}

fn mouse(p: Vec2, left: bool) -> Input {
    Input {
        mouse: Some(p),
        left,
        ..Input::default()
    }
}

#[test]
fn playing_and_dragging_allocate_nothing_per_frame() {
    let dir = demo_copy();
    let file = dir.path().join("scene.toml");
    let mut editor = Editor::open(&file, (1280, 720)).unwrap();
    let mut buffer = vec![0u32; 1280 * 720];
    let aside = editor.to_screen(Vec2::new(300.0, 30.0));

    let playing = allocations(&mut editor, &mut buffer, 150, 30, |_| mouse(aside, false));

    // Press on the robot (pose A spans [196, 96] + 1.15 x 96x128) and drag it right by one
    // canvas pixel every 4 frames, 160 frames in all.
    let grab = Vec2::new(196.0 + 55.0, 96.0 + 70.0);
    let scale = editor.to_screen(Vec2::ONE) - editor.to_screen(Vec2::ZERO);
    let origin = editor.to_screen(Vec2::ZERO);
    let editor_point = |p: Vec2| origin + p * scale;
    let moving = allocations(&mut editor, &mut buffer, 160, 40, |k| {
        mouse(editor_point(grab + Vec2::new((k / 4) as f32, 0.0)), true)
    });
    editor.frame(
        &mouse(editor_point(grab + Vec2::new(40.0, 0.0)), false),
        0.03,
        &mut buffer,
    );
    assert_eq!(editor.scene().actors[2].at, Vec2::new(236.0, 96.0), "saved");

    // Select the bush (a press and a release without moving: no save), then drag its
    // pivot handle (at [40, 126] + [64, 128]) left and up.
    let bush = editor_point(Vec2::new(104.0, 200.0));
    editor.frame(&mouse(bush, true), 0.03, &mut buffer);
    editor.frame(&mouse(bush, false), 0.03, &mut buffer);
    let pivot = Vec2::new(104.0, 254.0);
    let pivoting = allocations(&mut editor, &mut buffer, 120, 30, |k| {
        let d = (k / 6) as f32;
        mouse(editor_point(pivot - Vec2::new(d, d)), true)
    });
    editor.frame(
        &mouse(editor_point(pivot - Vec2::new(10.0, 8.0)), false),
        0.03,
        &mut buffer,
    );
    let saved = std::fs::read_to_string(&file).unwrap();
    assert!(
        saved.contains("pivot = [54, 120], amplitude_deg = 5,"),
        "{saved}"
    );
    assert!(saved.contains("at = [236, 96]"), "{saved}");
    assert_eq!(editor.stats().saves, 2);

    let stats = editor.stats();
    eprintln!(
        "allocations: playing {playing}, dragging {moving}, dragging a pivot {pivoting}; \
         {} frames at 1280x720, mean work {:.2} ms",
        stats.frames,
        1000.0 * stats.work_s / stats.frames as f64
    );
    assert_eq!((playing, moving, pivoting), (0, 0, 0));
}
