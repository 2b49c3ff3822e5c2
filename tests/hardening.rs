//! Regression tests of issue 14: each numbered finding of the fuzzing and fault-injection
//! run, rebuilt from a minimal input. Every command must end within its time limit, with
//! exit code 2 and a message naming the file (never a panic, a hang or a kill by signal).
//!
//! `HARDENING_BIN=/path/to/inbetween` runs the command-line tests against another build
//! (an older one, to see which of these it fails).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use inbetween::content::scene::SceneLoader;
use inbetween::runtime::{Loader, NullSink, Options, Runtime, watcher};
use testkit::{TempDir, make_fifo, palette_png, write_whole};

fn binary() -> PathBuf {
    std::env::var_os("HARDENING_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_inbetween")))
}

/// How a command ended.
struct Run {
    code: Option<i32>,
    stderr: String,
    took: Duration,
}

/// Runs the binary in `cwd` with `args`, killing it after `limit`; asserts it did not
/// panic and was not killed.
fn run_in(cwd: &Path, args: &[&str], limit: Duration) -> Run {
    let started = Instant::now();
    let mut child = Command::new(binary())
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("inbetween {args:?} did not end within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
    assert!(
        !stderr.contains("panicked"),
        "inbetween {args:?} panicked:\n{stderr}"
    );
    Run {
        code: status.code(),
        stderr,
        took: started.elapsed(),
    }
}

/// Asserts exit code 2 with every `needle` in the message.
fn bad_input(run: &Run, needles: &[&str]) {
    assert_eq!(run.code, Some(2), "{}", run.stderr);
    for n in needles {
        assert!(
            run.stderr.contains(n),
            "`{n}` missing from:\n{}",
            run.stderr
        );
    }
}

const LIMIT: Duration = Duration::from_secs(60);

fn write_blob(path: &Path, w: u32, h: u32) {
    let mut data = Vec::with_capacity((w * h * 4) as usize);
    for y in 0..h {
        for x in 0..w {
            let inside = x > w / 4 && x < 3 * w / 4 && y > h / 4 && y < 3 * h / 4;
            data.extend_from_slice(&[200, 80, 40, if inside { 255 } else { 0 }]);
        }
    }
    image::save_buffer(path, &data, w, h, image::ColorType::Rgba8).unwrap();
}

const SCENE: &str = r#"[scene]
size = [96, 64]

[[actor]]
name = "blob"
poses = ["a.png", "b.png"]
at = [10, 10]

[[actor]]
name = "bush"
picture = "p.png"
at = [50, 10]
sway = { pivot = [20, 38] }
"#;

/// A scene folder: two character poses and a prop, and `scene.toml` holding `text`.
fn scene_dir(text: &str) -> TempDir {
    let d = TempDir::new("hardening").unwrap();
    write_blob(&d.path().join("a.png"), 40, 40);
    write_blob(&d.path().join("b.png"), 40, 40);
    write_blob(&d.path().join("p.png"), 40, 40);
    std::fs::write(d.path().join("scene.toml"), text).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Item 1: A palette PNG whose PLTE length is not a multiple of 3 is an input error.
#[test]
fn item_01_a_ragged_palette_is_exit_2_from_check_render_and_play() {
    let d = scene_dir(SCENE);
    std::fs::write(d.path().join("a.png"), palette_png(&[255, 0, 0, 7])).unwrap();
    let scene = d.path().join("scene.toml");
    let out = d.path().join("out.png");
    for args in [
        vec!["check", s(&scene)],
        vec!["render", s(&scene), "--motion", "direct", "-o", s(&out)],
        vec![
            "play",
            s(&scene),
            "--sink",
            "null",
            "--frames",
            "3",
            "--no-watch",
        ],
    ] {
        bad_input(&run_in(d.path(), &args, LIMIT), &["a.png", "PLTE"]);
    }
}

/// Plays `scene` in this process with a watcher for `seconds`, running `edits` on another
/// thread; returns (applied, rejected).
fn play_while(scene: &Path, seconds: u64, edits: impl FnOnce() + Send + 'static) -> (u64, u64) {
    // The loader that loaded the scene knows its pictures, so the watcher watches them.
    let mut loader = SceneLoader::default();
    let initial = loader.load(scene).unwrap();
    let runtime = Runtime::new(
        initial.clone(),
        Options {
            frames: Some(seconds * 30),
            ..Options::default()
        },
    );
    let spec = watcher::WatchSpec {
        main: scene.to_path_buf(),
        side: None,
    };
    let w = watcher::spawn(loader, &spec, initial, runtime.swapper(), runtime.metrics()).unwrap();
    let editor = std::thread::spawn(edits);
    let (_, stats) = runtime.run(&mut NullSink).unwrap();
    editor.join().unwrap();
    drop(w);
    (stats.reloads_applied, stats.reloads_rejected)
}

/// Item 2: The same picture dropped into a playing scene's folder is one rejected reload, and
/// later edits, good ones included, are still applied.
#[test]
fn item_02_a_ragged_palette_dropped_into_a_playing_scene_leaves_hot_reload_alive() {
    let _ = tracing_subscriber::fmt().with_test_writer().try_init();
    let d = scene_dir(SCENE);
    let dir = d.path().to_path_buf();
    let scene = dir.join("scene.toml");
    let good = std::fs::read(dir.join("b.png")).unwrap();
    let editor_scene = scene.clone();
    let (applied, rejected) = play_while(&scene, 9, move || {
        std::thread::sleep(Duration::from_millis(1200));
        write_whole(&dir.join("b.png"), &palette_png(&[255, 0, 0, 7]), true);
        std::thread::sleep(Duration::from_millis(1500));
        write_whole(&dir.join("b.png"), &good, true);
        std::thread::sleep(Duration::from_millis(2500));
        let text = SCENE.replace("at = [10, 10]", "at = [12, 10]");
        write_whole(&editor_scene, text.as_bytes(), true);
    });
    assert_eq!(rejected, 1, "the broken picture is one rejection");
    assert_eq!(
        applied, 2,
        "the restored picture and the scene edit are applied"
    );
}

/// Item 3: A show whose entries sum to 2^64 frames is refused when loaded.
#[test]
fn item_03_a_show_of_2_pow_64_frames_is_refused_not_a_producer_panic() {
    let d = TempDir::new("hardening-show").unwrap();
    std::fs::write(d.path().join("a.toml"), "[test_pattern]\n").unwrap();
    let show = d.path().join("show.toml");
    std::fs::write(
        &show,
        "[[show]]\nfile = \"a.toml\"\nseconds = 1e300\n[[show]]\nfile = \"a.toml\"\nseconds = 0.0333\n",
    )
    .unwrap();
    let r = run_in(
        d.path(),
        &["play", s(&show), "--sink", "null", "--frames", "5"],
        LIMIT,
    );
    bad_input(&r, &["show.toml", "show[0].seconds"]);
}

/// A BVH with the joints the style values need; `root_y` is the root's Yposition value
/// and `frame_time` the file's frame time.
fn bvh(root_y: &str, every: Option<&str>, frame_time: &str) -> String {
    let joint = |name: &str, inner: &str| {
        format!(
            "JOINT {name}\n{{\nOFFSET 0 10 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n{inner}}}\n"
        )
    };
    let end = "End Site\n{\nOFFSET 0 5 0\n}\n";
    let hierarchy = format!(
        "HIERARCHY\nROOT Hips\n{{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n{}{}{}{}{}}}\n",
        joint("Chest", &joint("Head", end)),
        joint("LeftHand", end),
        joint("RightHand", end),
        joint("LeftFoot", end),
        joint("RightFoot", end)
    );
    let values = 6 + 6 * 3;
    let mut motion = format!("MOTION\nFrames: 40\nFrame Time: {frame_time}\n");
    for n in 0..40 {
        let row: Vec<String> = (0..values)
            .map(|i| match (every, i) {
                (Some(v), _) => v.to_string(),
                (None, 1) => root_y.to_string(),
                (None, _) => format!("{}", ((n * 7 + i * 3) % 11) as f64 - 5.0),
            })
            .collect();
        motion.push_str(&row.join(" "));
        motion.push('\n');
    }
    hierarchy + &motion
}

/// Item 4: Values that overflow the features are refused before the fit, which never hangs.
#[test]
fn item_04_overflowing_bvh_values_end_style_fit_with_an_error() {
    let d = TempDir::new("hardening-bvh").unwrap();
    let model = d.path().join("m.json");
    for (name, text, style) in [
        ("root.bvh", bvh("1e308", None, "0.01"), "height,reach"),
        ("all.bvh", bvh("0", Some("1e300"), "0.01"), "height,reach"),
        ("time.bvh", bvh("90", None, "5e-324"), "speed"),
    ] {
        let path = d.path().join(name);
        std::fs::write(&path, text).unwrap();
        let r = run_in(
            d.path(),
            &["style", "fit", s(&path), "--style", style, "-o", s(&model)],
            LIMIT,
        );
        bad_input(&r, &[name]);
    }
}

/// Item 5: A named pipe where a file is expected is refused at once.
#[test]
fn item_05_named_pipes_are_refused_without_blocking() {
    let quick = Duration::from_secs(20);
    // The scene given to `check`.
    let d = TempDir::new("hardening-fifo").unwrap();
    let fifo = d.path().join("scene.toml");
    make_fifo(&fifo);
    bad_input(
        &run_in(d.path(), &["check", s(&fifo)], quick),
        &["scene.toml", "pipe"],
    );
    // retarget.toml beside a playing scene.
    let d = scene_dir(SCENE);
    let scene = d.path().join("scene.toml");
    make_fifo(&d.path().join("retarget.toml"));
    bad_input(
        &run_in(
            d.path(),
            &["play", s(&scene), "--sink", "null", "--frames", "3"],
            LIMIT,
        ),
        &["retarget.toml", "pipe"],
    );
    // scene.model for `render`.
    let d = scene_dir(SCENE);
    let scene = d.path().join("scene.toml");
    make_fifo(&d.path().join("scene.model"));
    let out = d.path().join("out.png");
    bad_input(
        &run_in(d.path(), &["render", s(&scene), "-o", s(&out)], LIMIT),
        &["scene.model", "pipe"],
    );
    // A show entry.
    let d = TempDir::new("hardening-fifo-show").unwrap();
    make_fifo(&d.path().join("a.toml"));
    let show = d.path().join("show.toml");
    std::fs::write(&show, "[[show]]\nfile = \"a.toml\"\nseconds = 2\n").unwrap();
    bad_input(
        &run_in(
            d.path(),
            &["play", s(&show), "--sink", "null", "--frames", "3"],
            quick,
        ),
        &["a.toml", "pipe"],
    );
    // A BVH file.
    let b = d.path().join("take.bvh");
    make_fifo(&b);
    let m = d.path().join("m.json");
    bad_input(
        &run_in(d.path(), &["style", "fit", s(&b), "-o", s(&m)], quick),
        &["take.bvh", "pipe"],
    );
}

/// Item 6: A BVH of 10,000 nested joints is refused by the joint limit at once.
#[test]
fn item_06_ten_thousand_nested_joints_are_refused_quickly() {
    let d = TempDir::new("hardening-deep").unwrap();
    let mut text = String::from(
        "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n",
    );
    for i in 0..10_000 {
        text.push_str(&format!(
            "JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
        ));
    }
    text.push_str(&"}\n".repeat(10_001));
    text.push_str("MOTION\nFrames: 1\nFrame Time: 0.01\n");
    text.push_str(&"0 ".repeat(6 + 3 * 10_000));
    text.push('\n');
    let path = d.path().join("deep.bvh");
    std::fs::write(&path, text).unwrap();
    let m = d.path().join("m.json");
    let r = run_in(d.path(), &["style", "fit", s(&path), "-o", s(&m)], LIMIT);
    bad_input(&r, &["deep.bvh", "256 joints"]);
    assert!(r.took < Duration::from_secs(10), "took {:?}", r.took);
}

/// Item 7: 1,000 characters, or a canvas beyond `--max-memory`, are refused before any work.
#[test]
fn item_07_resource_limits_refuse_huge_scenes_before_work_starts() {
    let mut text = String::from("[scene]\nsize = [640, 360]\n");
    for i in 0..1000 {
        text.push_str(&format!(
            "[[actor]]\nname = \"c{i}\"\nposes = [\"a.png\", \"b.png\"]\nat = [0, 0]\n"
        ));
    }
    let d = scene_dir(&text);
    let scene = d.path().join("scene.toml");
    let r = run_in(d.path(), &["check", s(&scene)], LIMIT);
    bad_input(&r, &["scene.toml", "1000 actors", "at most 256"]);
    assert!(r.took < Duration::from_secs(5), "took {:?}", r.took);
    let d = scene_dir(&SCENE.replace("size = [96, 64]", "size = [16000, 16000]"));
    let scene = d.path().join("scene.toml");
    let r = run_in(d.path(), &["check", s(&scene)], LIMIT);
    bad_input(&r, &["scene.toml", "--max-memory"]);
    let r = run_in(d.path(), &["check", s(&scene), "--max-memory", "8G"], LIMIT);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
}

/// Item 8: `check` refuses what `play` would, and scene and retarget share one validation.
#[test]
fn item_08_check_and_retargets_validate_like_play() {
    for (from, to, needles) in [
        (
            "at = [10, 10]\n",
            "at = [10, 10]\n[actor.skeleton]\njoints = { top = [[20, 10], [20, 10]], foot = [[20, 1e30], [20, 30]] }\nbones = [[\"top\", \"foot\"]]\n",
            vec!["actor[0].skeleton.joints.foot", "too far out"],
        ),
        (
            "pivot = [20, 38]",
            "pivot = [4.29e9, 38]",
            vec!["actor[1].sway.pivot"],
        ),
        (
            "pivot = [20, 38]",
            "pivot = [20, 3.4e38]",
            vec!["actor[1].sway.pivot"],
        ),
        (
            "pivot = [20, 38] }",
            "pivot = [20, 38], damping = 0 }",
            vec!["actor[1].sway.damping", "must be above 0"],
        ),
    ] {
        let d = scene_dir(&SCENE.replace(from, to));
        let scene = d.path().join("scene.toml");
        bad_input(&run_in(d.path(), &["check", s(&scene)], LIMIT), &needles);
    }
    let d = scene_dir(SCENE);
    std::fs::write(
        d.path().join("retarget.toml"),
        "[bush]\ncomponent = \"bush\"\nsource = \"pendulum\"\ndamping = 0\n",
    )
    .unwrap();
    let scene = d.path().join("scene.toml");
    bad_input(
        &run_in(d.path(), &["check", s(&scene)], LIMIT),
        &["retarget.toml", "bush.damping", "must be above 0"],
    );
}

/// Item 9: A scene folder deleted and restored while playing is watched again.
#[test]
fn item_09_a_deleted_and_restored_scene_folder_is_watched_again() {
    let _ = tracing_subscriber::fmt().with_test_writer().try_init();
    let d = scene_dir(SCENE);
    let dir = d.path().to_path_buf();
    let scene = dir.join("scene.toml");
    let files: Vec<(PathBuf, Vec<u8>)> = ["a.png", "b.png", "p.png", "scene.toml"]
        .iter()
        .map(|n| (dir.join(n), std::fs::read(dir.join(n)).unwrap()))
        .collect();
    let editor_scene = scene.clone();
    let (applied, _) = play_while(&scene, 10, move || {
        std::thread::sleep(Duration::from_millis(1000));
        std::fs::remove_dir_all(&dir).unwrap();
        std::thread::sleep(Duration::from_millis(1500));
        std::fs::create_dir(&dir).unwrap();
        for (path, bytes) in &files {
            std::fs::write(path, bytes).unwrap();
        }
        std::thread::sleep(Duration::from_millis(3000));
        let text = SCENE.replace("at = [10, 10]", "at = [14, 10]");
        write_whole(&editor_scene, text.as_bytes(), true);
    });
    assert!(
        applied >= 2,
        "the restored folder and the later edit are applied ({applied})"
    );
}

/// Item 10: SIGTERM during preparation, and a sink failing mid-run, still write the stats.
#[test]
fn item_10_an_early_sigterm_and_a_failing_sink_still_write_stats() {
    let d = scene_dir(SCENE);
    let scene = d.path().join("scene.toml");
    let stats = d.path().join("stats.json");
    // The first play fits the character's model: seconds of preparation.
    let mut child = Command::new(binary())
        .args(["play", s(&scene), "--sink", "null", "--frames", "300"])
        .args(["--stats", s(&stats)])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    // SAFETY: sending a signal to our own child process.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0), "{status:?}");
    assert!(stats.is_file(), "the stats are written");
    std::fs::remove_file(&stats).unwrap();
    // A PNG sink whose folder becomes a file mid-run.
    let frames = d.path().join("frames");
    let child = Command::new(binary())
        .args(["play", s(&scene), "--sink", &format!("png:{}", s(&frames))])
        .args(["--frames", "900", "--stats", s(&stats), "--no-watch"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while !frames.join("frame-00000010.png").exists() && started.elapsed() < LIMIT {
        std::thread::sleep(Duration::from_millis(50));
    }
    std::fs::remove_dir_all(&frames).unwrap();
    std::fs::write(&frames, b"not a folder").unwrap();
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stats.is_file(), "the stats are written");
}

/// Item 12: The model's input hash does not depend on how the scene path was typed.
#[test]
fn item_12_a_model_fitted_by_relative_path_is_reused_by_absolute_path() {
    let d = scene_dir(SCENE);
    let r = run_in(d.path(), &["fit", "scene.toml"], Duration::from_secs(300));
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let model = d.path().join("scene.model");
    let before = std::fs::metadata(&model).unwrap().modified().unwrap();
    let scene = d.path().join("scene.toml");
    let out = d.path().join("out.png");
    for typed in [s(&scene), "./scene.toml", "scene.toml"] {
        let r = run_in(d.path(), &["render", typed, "-o", s(&out)], LIMIT);
        assert_eq!(r.code, Some(0), "{}", r.stderr);
        assert!(
            r.stderr.contains("using the fitted model"),
            "{typed}: {}",
            r.stderr
        );
    }
    assert_eq!(
        std::fs::metadata(&model).unwrap().modified().unwrap(),
        before
    );
}

/// Item 13: A CSV linked from outside the scene folder is refused however the scene is named.
#[test]
fn item_13_a_csv_link_out_of_the_folder_is_refused_without_a_directory_part() {
    let outer = TempDir::new("hardening-csv").unwrap();
    std::fs::write(outer.path().join("outside.csv"), "deg\n1\n2\n").unwrap();
    let d = scene_dir(SCENE);
    std::os::unix::fs::symlink(outer.path().join("outside.csv"), d.path().join("sway.csv"))
        .unwrap();
    std::fs::write(
        d.path().join("retarget.toml"),
        "[bush]\ncomponent = \"bush\"\nsource = \"sway.csv\"\ncolumn = \"deg\"\n",
    )
    .unwrap();
    for scene in ["scene.toml", "./scene.toml"] {
        let r = run_in(d.path(), &["check", scene], LIMIT);
        bad_input(&r, &["bush.source", "outside the scene's folder"]);
    }
}

/// Item 14: A pose drawing a single opaque pixel is refused for being a speck, not as
/// transparent. (A picture with no transparent pixel at all is refused before that, as one
/// that needs a matte: `tests/import_checks.rs`.)
#[test]
fn item_14_a_single_opaque_pixel_is_a_speck() {
    let d = scene_dir(SCENE);
    let mut pixels = [0u8; 3 * 3 * 4];
    pixels[4 * 4..4 * 4 + 4].copy_from_slice(&[9, 9, 9, 255]);
    image::save_buffer(
        d.path().join("a.png"),
        &pixels,
        3,
        3,
        image::ColorType::Rgba8,
    )
    .unwrap();
    let scene = d.path().join("scene.toml");
    let r = run_in(d.path(), &["check", s(&scene)], LIMIT);
    bad_input(&r, &["a.png", "speck"]);
    assert!(!r.stderr.contains("fully transparent"), "{}", r.stderr);
}
