//! Heap discipline of the scene editor, measured by a counting global allocator (as
//! `runtime_alloc` measures the player): at 1280x720 its per-frame work (input, motion,
//! drawing, overlays and text) allocates nothing while the demo plays, while an actor is
//! dragged, while a sway's pivot is dragged, while a character is held in a pose with its
//! correspondences drawn and a skeleton joint is dragged (a written one, or one of the rig
//! found for a figure without a skeleton), and in matte mode; only the saves
//! at the drags' ends (and the preparation a joint's save starts) do.
//!
//! The counter is one for the whole process, so, as `runtime_alloc`, this test has no
//! libtest harness (`harness = false` in Cargo.toml): the harness's own threads allocate
//! (its "has been running for over 60 seconds" notice would fall into a measurement).
//! `main` runs the cases one after another; an argument that is not a flag runs only the
//! cases whose names contain it.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

use glam::Vec2;
use inbetween::author::editor::{Editor, Input, Keys};
use testkit::{TempDir, scene_copy};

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
    scene_copy("demo", "edit-alloc").unwrap()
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

fn holding_a_pose_dragging_a_joint_and_matte_mode_allocate_nothing_per_frame() {
    let dir = demo_copy();
    let file = dir.path().join("scene.toml");
    let mut text = std::fs::read_to_string(&file).unwrap();
    text += "correspondence = \"skeleton\"\n[actor.skeleton]\n\
             joints = { neck = [[48, 40], [48, 40]], hip = [[48, 84], [48, 84]] }\n\
             bones = [[\"neck\", \"hip\"]]\n";
    std::fs::write(&file, text).unwrap();
    let mut editor = Editor::open(&file, (1280, 720)).unwrap();
    let mut buffer = vec![0u32; 1280 * 720];
    let press = |editor: &mut Editor, buffer: &mut [u32], keys: Keys| {
        let input = Input {
            keys,
            ..Input::default()
        };
        editor.frame(&input, 0.03, buffer);
    };
    // Select the robot, hold pose A and show the correspondences.
    let robot = editor.to_screen(Vec2::new(196.0 + 55.0, 96.0 + 70.0));
    editor.frame(&mouse(robot, true), 0.03, &mut buffer);
    editor.frame(&mouse(robot, false), 0.03, &mut buffer);
    for keys in [
        Keys {
            pose_view: true,
            ..Keys::default()
        },
        Keys {
            overlay: true,
            ..Keys::default()
        },
    ] {
        press(&mut editor, &mut buffer, keys);
    }
    let aside = editor.to_screen(Vec2::new(300.0, 30.0));
    let holding = allocations(&mut editor, &mut buffer, 120, 30, |_| mouse(aside, false));

    // Drag the hip (joint 0 of the sorted hip, neck) down by a screen pixel every 3 frames.
    let hip = editor.joint_position(2, 0, 0).expect("the hip is drawn");
    let dragging_joint = allocations(&mut editor, &mut buffer, 150, 30, |k| {
        mouse(hip + Vec2::new(0.0, (k / 3) as f32), true)
    });
    editor.frame(&mouse(hip + Vec2::new(0.0, 50.0), false), 0.03, &mut buffer);
    let started = std::time::Instant::now();
    while editor.is_preparing() {
        assert!(
            started.elapsed().as_secs() < 120,
            "preparing never finished"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
        editor.frame(&mouse(aside, false), 0.03, &mut buffer);
    }
    assert_eq!(editor.stats().saves, 1, "the joint was saved");

    // Matte mode on the robot: the scene over the flat backdrop, pose A held.
    press(
        &mut editor,
        &mut buffer,
        Keys {
            matte: true,
            ..Keys::default()
        },
    );
    let matte_mode = allocations(&mut editor, &mut buffer, 120, 30, |_| mouse(aside, false));
    eprintln!(
        "allocations: holding pose A with correspondences {holding}, dragging a joint \
         {dragging_joint}, matte mode {matte_mode}"
    );
    assert_eq!((holding, dragging_joint, matte_mode), (0, 0, 0));
}

// The figure the rig tests draw, of which this test uses the walker alone.
#[allow(dead_code)]
#[path = "support/walker.rs"]
mod walker;

fn holding_a_found_rig_and_dragging_its_joint_allocate_nothing_per_frame() {
    let dir = TempDir::new("edit-alloc-rig").unwrap();
    for (k, near_forward) in [true, false].into_iter().enumerate() {
        let picture = walker::draw(&walker::walker(near_forward));
        picture
            .save_png(&dir.path().join(format!("pose{k}.png")))
            .unwrap();
    }
    let file = dir.path().join("scene.toml");
    std::fs::write(
        &file,
        "[scene]\nsize = [480, 270]\nfps = 30\n\n[[actor]]\nname = \"walker\"\n\
         poses = [\"pose0.png\", \"pose1.png\"]\nat = [176, 50]\nperiod = 0.9\n",
    )
    .unwrap();
    let mut editor = Editor::open(&file, (1280, 720)).unwrap();
    let mut buffer = vec![0u32; 1280 * 720];
    let walker = editor.to_screen(Vec2::new(176.0 + 64.0, 50.0 + 70.0));
    editor.frame(&mouse(walker, true), 0.03, &mut buffer);
    editor.frame(&mouse(walker, false), 0.03, &mut buffer);
    let j = Input {
        keys: Keys {
            pose_view: true,
            ..Keys::default()
        },
        ..Input::default()
    };
    editor.frame(&j, 0.03, &mut buffer);
    let aside = editor.to_screen(Vec2::new(300.0, 30.0));
    let started = std::time::Instant::now();
    while editor.is_finding_rig() {
        assert!(started.elapsed().as_secs() < 60, "finding never finished");
        std::thread::sleep(std::time::Duration::from_millis(10));
        editor.frame(&mouse(aside, false), 0.03, &mut buffer);
    }
    let holding = allocations(&mut editor, &mut buffer, 120, 30, |_| mouse(aside, false));
    let joint = editor
        .joint_position(0, 0, 0)
        .expect("the found rig is drawn (its first joint)");
    let dragging = allocations(&mut editor, &mut buffer, 150, 30, |k| {
        mouse(joint + Vec2::new(0.0, (k / 3) as f32), true)
    });
    eprintln!("allocations: holding the found rig {holding}, dragging its joint {dragging}");
    assert_eq!((holding, dragging), (0, 0));
}

fn main() {
    testkit::run_cases(&[
        (
            "playing_and_dragging_allocate_nothing_per_frame",
            playing_and_dragging_allocate_nothing_per_frame,
        ),
        (
            "holding_a_pose_dragging_a_joint_and_matte_mode_allocate_nothing_per_frame",
            holding_a_pose_dragging_a_joint_and_matte_mode_allocate_nothing_per_frame,
        ),
        (
            "holding_a_found_rig_and_dragging_its_joint_allocate_nothing_per_frame",
            holding_a_found_rig_and_dragging_its_joint_allocate_nothing_per_frame,
        ),
    ]);
}
