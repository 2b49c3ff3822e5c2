//! Reload under fire, on the shipped scenes (demo, garden, chelsea).
//!
//! - The storm: each scene plays headless for 12 s while another thread rewrites its
//!   scene.toml 20 times, 0.55 s apart (wider than the debounce), alternately valid and
//!   broken (truncated TOML, a missing picture, a corrupt PNG, a path outside the folder,
//!   numbers out of range, a NaN, a `path` CSV with NaN), both by atomic rename and by one
//!   in-place write. Playback must present a picture at every deadline and count exactly 10
//!   applied and 10 rejected reloads; it must miss no deadline when the host is quiet (the
//!   bench's host reference, run before and after the storm, at p99 under 1.5 x its
//!   undisturbed time), which is printed, with the reason, when it is not.
//!   `STORM_REUSE=off` plays the storm with a loader that prepares every reload from
//!   scratch, as every reload did before reuse: on a loaded host chelsea's reloads (each
//!   a matte of the photo, 1.4 s at nice 10) then fall behind the rewrites and the test
//!   fails on the counts (6 applied, 6 rejected by the end of play), where reuse keeps up.
//! - Reuse: a reload that changes no picture reuses every prepared stage and draws the very
//!   frames a fresh preparation draws; a reload after one changed pixel recomputes what
//!   reads it and its frames change with it. Each reload's preparation time, fresh and
//!   reused, is printed.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use inbetween::content::scene::{SceneContent, SceneLoader};
use inbetween::raster::Pixmap;
use inbetween::runtime::{Content, Loader, NullSink, Options, Runtime, StopReason, View, watcher};
use testkit::{TempDir, scene_copy, write_whole};

/// The tests here measure timing: one at a time, so they do not disturb each other.
static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The position of `needle` in `text`, which must hold it.
fn find(text: &str, needle: &str) -> usize {
    text.find(needle)
        .unwrap_or_else(|| panic!("the scene has `{needle}`"))
}

/// The first picture file the scene's actors name (`picture = "..."` or a pose).
fn first_picture(text: &str) -> String {
    let at = text
        .find("picture = \"")
        .map(|i| i + 11)
        .or_else(|| text.find("poses = [\"").map(|i| i + 10))
        .expect("an actor names a picture");
    text[at..at + find(&text[at..], "\"")].to_string()
}

/// A valid rewrite: another seed, and the last actor moved `dx` pixels (what dragging it in
/// the editor saves). No picture changes.
fn valid(text: &str, dx: i64) -> String {
    let seed_at = find(text, "seed = ") + 7;
    let seed_end = seed_at + find(&text[seed_at..], "\n");
    let seed: u64 = text[seed_at..seed_end].trim().parse().unwrap();
    let text = format!(
        "{}{}{}",
        &text[..seed_at],
        seed + 1 + dx as u64,
        &text[seed_end..]
    );
    let x_at = text.rfind("at = [").unwrap() + 6;
    let x_end = x_at + find(&text[x_at..], ",");
    let x: i64 = text[x_at..x_end].trim().parse().unwrap();
    format!("{}{}{}", &text[..x_at], x + dx, &text[x_end..])
}

/// The `k`-th broken rewrite of `text` (seven kinds in turn); files it needs beside the
/// scene (a corrupt PNG, a CSV) are written first, completely, under their final name.
fn broken(text: &str, dir: &Path, k: usize) -> String {
    let picture = first_picture(text);
    let quoted = format!("\"{picture}\"");
    let character = text.contains("period = 0.9");
    match k % 7 {
        // Truncated TOML: cut inside the last actor's `at` array.
        0 => text[..text.rfind("at = [").unwrap() + 7 + k % 2].to_string(),
        // A picture that does not exist.
        1 => text.replacen(&quoted, &format!("\"gone-{k}.png\""), 1),
        // A PNG whose data is cut short after a valid header.
        2 => {
            let name = format!("corrupt-{k}.png");
            let png = std::fs::read(dir.join(&picture)).unwrap();
            std::fs::write(dir.join(&name), &png[..png.len() / 3]).unwrap();
            text.replacen(&quoted, &format!("\"{name}\""), 1)
        }
        // A path leaving the scene's folder (to a file that exists there).
        3 => text.replacen(&quoted, "\"../outside.png\"", 1),
        // A frame rate out of range.
        4 => text.replacen("fps = 30", "fps = 1000", 1),
        // A position that is not a number.
        5 => {
            let x_at = find(text, "at = [") + 6;
            let x_end = x_at + find(&text[x_at..], ",");
            format!("{}nan{}", &text[..x_at], &text[x_end..])
        }
        // A character's path whose CSV holds NaN; a prop's scale of 0.
        _ if character => {
            let name = format!("walk-{k}.csv");
            std::fs::write(dir.join(&name), "t,x\n0,0\n1,NaN\n2,3\n").unwrap();
            text.replacen(
                "period = 0.9",
                &format!(
                    "period = 0.9\npath = {{ to = [20, 0], source = \"{name}\", column = \"x\" }}"
                ),
                1,
            )
        }
        _ => {
            let last = text.rfind("[[actor]]\n").unwrap() + 10;
            format!("{}scale = 0\n{}", &text[..last], &text[last..])
        }
    }
}

/// The bench's host reference (what the machine does to a constant workload at the frame
/// rhythm, 3 s on the producer's core): the worst p99 slowdown of its two units (1.0:
/// undisturbed), from `inbetween bench --json`.
fn host_p99() -> f64 {
    let dir = TempDir::new("storm-host").unwrap();
    let json = dir.path().join("bench.json");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .args(["bench", "--seconds", "3", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(out.status.success(), "bench: {out:?}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    ["arithmetic", "memory"]
        .iter()
        .map(|unit| {
            let u = &report["host_reference"][unit];
            u["time"]["p99_ms"].as_f64().unwrap() / u["unit_ms"].as_f64().unwrap()
        })
        .fold(0.0, f64::max)
}

/// What one storm measured.
struct Storm {
    misses: u64,
    applied: u64,
    rejected: u64,
    host_p99: f64,
    production_p99_ms: f64,
    production_cpu_p99_ms: f64,
}

/// Plays the scene `name` for 12 s under 20 rewrites; `reuse` says whether the watcher's
/// loader keeps prepared stages.
fn storm(name: &str, reuse: bool) -> Storm {
    let base = TempDir::new("storm").unwrap();
    let dir = base.path().join(name);
    std::fs::create_dir(&dir).unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    for entry in std::fs::read_dir(src).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), dir.join(entry.file_name())).unwrap();
    }
    let file = dir.join("scene.toml");
    // `../outside.png` from the scene's folder: a real picture outside it.
    let text = std::fs::read_to_string(&file).unwrap();
    std::fs::copy(
        dir.join(first_picture(&text)),
        base.path().join("outside.png"),
    )
    .unwrap();
    let mut loader = SceneLoader::default().reusing(reuse);
    let initial = loader.load(&file).unwrap();
    let fps = 30;
    let cores = core_affinity::get_core_ids().filter(|c| c.len() >= 2);
    let host_before = host_p99();
    let runtime = Runtime::new(
        initial.clone(),
        Options {
            fps,
            frames: Some(12 * fps as u64),
            pin_cores: cores.is_some(),
            ..Options::default()
        },
    );
    let spec = watcher::WatchSpec {
        main: file.clone(),
        side: None,
    };
    let w = watcher::spawn(loader, &spec, initial, runtime.swapper(), runtime.metrics()).unwrap();
    let (writer_file, writer_dir) = (file.clone(), dir.clone());
    let writer = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(500));
        for i in 0..20usize {
            let text = if i % 2 == 0 {
                valid(&text, 1 + i as i64)
            } else {
                broken(&text, &writer_dir, i / 2)
            };
            // The way of writing alternates every two rewrites, so both kinds are written
            // both ways.
            write_whole(&writer_file, text.as_bytes(), (i / 2) % 2 == 0);
            std::thread::sleep(Duration::from_millis(550));
        }
    });
    let (reason, stats) = runtime.run(&mut NullSink).unwrap();
    writer.join().unwrap();
    drop(w);
    let host_after = host_p99();
    assert_eq!(reason, StopReason::Limit);
    assert_eq!(
        stats.frames_presented, 360,
        "{name}: a picture at every deadline"
    );
    Storm {
        misses: stats.misses,
        applied: stats.reloads_applied,
        rejected: stats.reloads_rejected,
        host_p99: host_before.max(host_after),
        production_p99_ms: stats.production.p99_ms,
        production_cpu_p99_ms: stats.production_cpu.p99_ms,
    }
}

/// The host reference's p99 under which a miss is the program's fault.
const QUIET_HOST_P99: f64 = 1.5;

#[test]
fn twenty_rewrites_half_broken_on_demo_garden_and_chelsea_never_cost_a_frame() {
    let _serial = serial();
    // The watcher's log lines (one per reload) show with `--nocapture`.
    let _ = tracing_subscriber::fmt().with_test_writer().try_init();
    let reuse = std::env::var("STORM_REUSE").map_or(true, |v| v != "off");
    println!(
        "storm (reuse {}): scene, misses, applied, rejected, host p99, producer p99 wall / CPU",
        if reuse { "on" } else { "off" }
    );
    let mut loud = Vec::new();
    for name in ["demo", "garden", "chelsea"] {
        let s = storm(name, reuse);
        println!(
            "storm {name:<8} {:>3} misses {:>3} applied {:>3} rejected   host p99 {:.2}x   \
             producer p99 {:.2} ms / {:.2} ms CPU",
            s.misses,
            s.applied,
            s.rejected,
            s.host_p99,
            s.production_p99_ms,
            s.production_cpu_p99_ms
        );
        assert_eq!((s.applied, s.rejected), (10, 10), "{name}");
        if s.host_p99 < QUIET_HOST_P99 {
            assert_eq!(s.misses, 0, "{name}: missed deadlines on a quiet host");
        } else {
            loud.push(format!(
                "{name}: {} misses not asserted: the host reference took {:.2}x its \
                 undisturbed time at p99 (a quiet host is under {QUIET_HOST_P99}x)",
                s.misses, s.host_p99
            ));
        }
    }
    for line in loud {
        println!("{line}");
    }
}

/// Frames `ns` of `content` for seed 3 at its canvas size.
fn frames(content: &SceneContent, ns: &[u64]) -> Vec<Pixmap> {
    let size = content.canvas_size();
    let view = View::identity(size);
    let mut state = content.new_state(Some(3), size, 30);
    ns.iter()
        .map(|&n| {
            let mut out = Pixmap::new(size.0, size.1);
            content.render(&mut state, n, &view, &mut out);
            out
        })
        .collect()
}

/// CPU time of the whole process so far (every thread of a preparation counts).
fn process_cpu() -> Duration {
    // SAFETY: getrusage fills the zeroed struct it is given and has no other effect.
    let usage = unsafe {
        let mut usage: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_SELF, &mut usage);
        usage
    };
    let time = |t: libc::timeval| Duration::new(t.tv_sec as u64, t.tv_usec as u32 * 1000);
    time(usage.ru_utime) + time(usage.ru_stime)
}

/// Loads `file` with `loader`, timing it: (content, wall ms, CPU ms).
fn timed_load(loader: &mut SceneLoader, file: &Path) -> (std::sync::Arc<SceneContent>, f64, f64) {
    let (wall, cpu) = (Instant::now(), process_cpu());
    let content = loader.load(file).unwrap();
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    (content, ms(wall.elapsed()), ms(process_cpu() - cpu))
}

/// Reloads `file` after `change` twice: with the warm `loader` and with a fresh one that
/// starts from the model file as it was before (what every reload did before reuse).
/// Returns both contents and prints their preparation times.
fn reload_both(
    loader: &mut SceneLoader,
    file: &Path,
    what: &str,
    change: impl FnOnce(),
) -> (std::sync::Arc<SceneContent>, std::sync::Arc<SceneContent>) {
    let model = file.with_extension("model");
    // A scene without characters has no model file.
    let model_before = std::fs::read(&model).ok();
    change();
    let (reused, reused_ms, reused_cpu) = timed_load(loader, file);
    let counts = loader.reuse_counts();
    if let Some(bytes) = &model_before {
        std::fs::write(&model, bytes).unwrap();
    }
    let mut fresh_loader = SceneLoader::default().reusing(false);
    let (fresh, fresh_ms, fresh_cpu) = timed_load(&mut fresh_loader, file);
    println!(
        "reload prep {what}: fresh {fresh_ms:.1} ms ({fresh_cpu:.1} ms CPU), reused \
         {reused_ms:.1} ms ({reused_cpu:.1} ms CPU), {} stage(s) reused, {} computed",
        counts.hits, counts.misses
    );
    (reused, fresh)
}

/// A pixel of `picture` near its centre that is opaque, inverted, written back whole.
fn invert_one_pixel(picture: &Path) {
    let mut img = image::open(picture).unwrap().to_rgba8();
    let (w, h) = img.dimensions();
    let (cx, cy) = (w / 2, h / 2);
    let (x, y) = (0..w.max(h) / 2)
        .flat_map(|r| [(cx + r, cy), (cx, cy + r), (cx - r.min(cx), cy)])
        .find(|&(x, y)| x < w && y < h && img.get_pixel(x, y)[3] == 255)
        .expect("an opaque pixel near the centre");
    let p = img.get_pixel_mut(x, y);
    for c in 0..3 {
        p[c] = 255 - p[c];
    }
    let tmp = picture.with_extension("tmp.png");
    img.save(&tmp).unwrap();
    std::fs::rename(&tmp, picture).unwrap();
}

#[test]
fn a_reload_reuses_unchanged_pictures_draws_what_a_fresh_preparation_draws_and_sees_one_pixel() {
    let _serial = serial();
    let ns = [0, 7, 13, 26, 40];
    // Moving the last actor changes no prepared stage, except chelsea's clean plate: her
    // face is cut from the background photo, so the hole behind it moves too.
    for (name, moved_misses) in [("demo", 0), ("garden", 0), ("chelsea", 1)] {
        let dir = scene_copy(name, "reuse").unwrap();
        let file = dir.path().join("scene.toml");
        let text = std::fs::read_to_string(&file).unwrap();
        let mut loader = SceneLoader::default();
        let first = loader.load(&file).unwrap();
        let before = frames(&first, &ns);

        let (reused, fresh) = reload_both(&mut loader, &file, &format!("{name}, moved"), || {
            write_whole(&file, valid(&text, 2).as_bytes(), true)
        });
        assert_eq!(
            loader.reuse_counts().misses,
            moved_misses,
            "{name}: stages recomputed"
        );
        assert!(loader.reuse_counts().hits > 0, "{name}: nothing reused");
        let moved = frames(&reused, &ns);
        assert!(
            moved == frames(&fresh, &ns),
            "{name}: a reused preparation draws other frames than a fresh one"
        );
        assert!(moved != before, "{name}: the moved actor shows");

        let picture: PathBuf = dir.path().join(first_picture(&text));
        let (reused, fresh) =
            reload_both(&mut loader, &file, &format!("{name}, one pixel"), || {
                invert_one_pixel(&picture)
            });
        assert!(
            loader.reuse_counts().misses > 0,
            "{name}: a stale stage was reused"
        );
        let changed = frames(&reused, &ns);
        assert!(
            changed == frames(&fresh, &ns),
            "{name}: after one changed pixel, a reused preparation draws other frames than a \
             fresh one"
        );
        assert!(changed != moved, "{name}: the changed pixel shows");
    }
}
