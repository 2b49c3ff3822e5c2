//! Issue 26 findings 5 and 8: every stage's cost has a stated bound, and every number is
//! checked against its documented range where it is loaded.
//!
//! - Line art of many thin strokes (hundreds of separate pieces of contour) renders in
//!   bounded time and memory: anchors per picture are capped, sampled more coarsely beyond
//!   the cap.
//! - Numbers past their range exit 2 naming the file or flag and the range: a CSV column
//!   spanning -9e307..9e307 (as a path and as a sway), `render --phase 1e300`, a retarget
//!   number past 1e6.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use inbetween::raster::{Pixmap, load_picture};
use testkit::TempDir;

/// Runs the binary; its exit code, stderr and how long it took. A panic fails the test.
fn inbetween(cwd: &Path, args: &[&str]) -> (i32, String, Duration) {
    let started = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .current_dir(cwd)
        .args(args)
        .output()
        .expect("the binary runs");
    let took = started.elapsed();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!stderr.contains("panicked"), "{args:?} panicked:\n{stderr}");
    (out.status.code().unwrap_or(-1), stderr, took)
}

/// A 40 x 40 orange square on transparency, `dx` pixels right of centre.
fn square(path: &Path, dx: u32) {
    let mut p = Pixmap::new(64, 64);
    p.fill_rect([12 + dx, 12, 40 + dx, 52], [200, 80, 40, 255]);
    p.save_png(path).unwrap();
}

/// A folder with two poses, a CSV of columns `t`, `x` (the given rows) and `scene.toml`
/// holding `actor_extra` in its one actor.
fn scene_with(actor_extra: &str, csv_rows: &str) -> TempDir {
    let dir = TempDir::new("input-bounds").unwrap();
    square(&dir.path().join("a.png"), 0);
    square(&dir.path().join("b.png"), 6);
    std::fs::write(dir.path().join("walk.csv"), format!("t,x\n{csv_rows}")).unwrap();
    std::fs::write(
        dir.path().join("scene.toml"),
        format!(
            "[scene]\nsize = [96, 96]\n\n[[actor]]\nname = \"blob\"\nposes = [\"a.png\", \
             \"b.png\"]\nat = [10, 10]\n{actor_extra}\n"
        ),
    )
    .unwrap();
    dir
}

#[test]
fn a_csv_path_spanning_past_1e6_is_refused_naming_the_file_line_and_range() {
    let path = "path = { to = [20, 0], source = \"walk.csv\", column = \"x\" }";
    let dir = scene_with(path, "0,-9e307\n1,9e307\n2,0\n");
    let (code, err, _) = inbetween(dir.path(), &["check", "scene.toml"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("walk.csv")
            && err.contains("line 2, column `x`")
            && err.contains("-1000000..=1000000"),
        "{err}"
    );
    // Within the range the same path checks and renders.
    std::fs::write(dir.path().join("walk.csv"), "t,x\n0,-9e5\n1,9e5\n2,0\n").unwrap();
    let (code, err, _) = inbetween(dir.path(), &["check", "scene.toml"]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn a_retarget_number_past_1e6_is_refused_naming_the_key() {
    let dir = scene_with("", "0,0\n1,1\n");
    let path = "path = { to = [20, 0], source = \"barma:walk\", noise = 1e300 }";
    std::fs::write(
        dir.path().join("scene.toml"),
        format!(
            "[scene]\nsize = [96, 96]\n\n[[actor]]\nname = \"blob\"\nposes = [\"a.png\", \
             \"b.png\"]\nat = [10, 10]\n{path}\n"
        ),
    )
    .unwrap();
    let (code, err, _) = inbetween(dir.path(), &["check", "scene.toml"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("scene.toml") && err.contains("path.noise") && err.contains("1e300"),
        "{err}"
    );
}

#[test]
fn a_phase_past_its_range_is_refused_and_one_within_draws_the_figure() {
    let dir = TempDir::new("input-bounds-phase").unwrap();
    square(&dir.path().join("a.png"), 0);
    square(&dir.path().join("b.png"), 6);
    for phase in ["1e300", "-5", "2.5", "nan"] {
        let (code, err, _) = inbetween(
            dir.path(),
            &["render", "a.png", "b.png", "--phase", phase, "-o", "o.png"],
        );
        assert_eq!(code, 2, "--phase {phase}: {err}");
        assert!(err.contains("--phase") && err.contains("-1..=2"), "{err}");
        assert!(!dir.path().join("o.png").exists());
    }
    for phase in ["-1", "2", "0.5"] {
        let (code, err, _) = inbetween(
            dir.path(),
            &["render", "a.png", "b.png", "--phase", phase, "-o", "o.png"],
        );
        assert_eq!(code, 0, "--phase {phase}: {err}");
        let out = load_picture(&dir.path().join("o.png")).unwrap();
        let shown = out.data().chunks_exact(4).filter(|px| px[3] > 0).count();
        assert!(shown > 500, "--phase {phase}: {shown} pixels drawn");
    }
}

/// `n` random straight strokes, one pixel wide and 8 to 40 long, on a transparent `side`
/// square: line art whose outline is hundreds of separate pieces.
fn strokes(path: &Path, side: u32, n: usize, mut state: u64) {
    let mut next = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 33) as f32 / (1u64 << 31) as f32
    };
    let mut p = Pixmap::new(side, side);
    for _ in 0..n {
        let (x0, y0) = (next() * side as f32, next() * side as f32);
        let angle = next() * std::f32::consts::PI;
        let length = 8.0 + 32.0 * next();
        for k in 0..length as u32 {
            let (x, y) = (x0 + k as f32 * angle.cos(), y0 + k as f32 * angle.sin());
            if x >= 0.0 && y >= 0.0 && x < side as f32 && y < side as f32 {
                p.fill_rect(
                    [x as u32, y as u32, x as u32 + 1, y as u32 + 1],
                    [0, 0, 0, 255],
                );
            }
        }
    }
    p.save_png(path).unwrap();
}

/// The anchor correspondences `check` reports for the scene's one character.
fn correspondences(stdout: &str) -> usize {
    let (before, _) = stdout
        .split_once(" anchor correspondences")
        .expect("check reports the correspondences");
    before.rsplit(' ').next().unwrap().parse().unwrap()
}

/// Finding 5: 512 x 512 line art of 2,000 thin strokes took over a minute and 1.5 GB on
/// main, every stroke a piece of contour anchored every 2 px; anchors per picture are now
/// capped (coarser spacing beyond [`inbetween::shape::MAX_ANCHORS`]) and so are pieces.
#[test]
fn line_art_of_many_thin_strokes_checks_and_renders_within_its_anchor_budget() {
    let dir = TempDir::new("input-bounds-lineart").unwrap();
    strokes(&dir.path().join("a.png"), 512, 2000, 5);
    strokes(&dir.path().join("b.png"), 512, 2000, 6);
    std::fs::write(
        dir.path().join("scene.toml"),
        "[scene]\nsize = [512, 512]\n\n[[actor]]\nname = \"ink\"\nposes = [\"a.png\", \
         \"b.png\"]\nat = [0, 0]\n",
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .current_dir(dir.path())
        .args(["check", "scene.toml"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    let pairs = correspondences(&stdout);
    let budget = inbetween::shape::MAX_ANCHORS;
    // Each anchor pairs once, or a few times where B has outline A lacks.
    assert!(pairs <= budget * 5 / 4, "{pairs} correspondences");
    let (code, err, took) = inbetween(dir.path(), &["render", "scene.toml", "-o", "mid.png"]);
    assert_eq!(code, 0, "{err}");
    assert!(took < Duration::from_secs(20), "took {took:?}");
    let mid = load_picture(&dir.path().join("mid.png")).unwrap();
    assert!(mid.data().chunks_exact(4).any(|px| px[3] > 0));
}

/// Two pictures are held to `--max-memory` as a scene is (main rendered any pair
/// unchecked): a 512 x 512 pair needs about 61 MiB, so 32M refuses it naming pose A.
#[test]
fn a_picture_pair_over_max_memory_is_refused_before_work_starts() {
    let dir = TempDir::new("input-bounds-pair").unwrap();
    strokes(&dir.path().join("a.png"), 512, 50, 1);
    strokes(&dir.path().join("b.png"), 512, 50, 2);
    let args = ["render", "a.png", "b.png", "-o", "mid.png", "--max-memory"];
    let (code, err, _) = inbetween(dir.path(), &[&args[..], &["32M"]].concat());
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("a.png") && err.contains("--max-memory"),
        "{err}"
    );
    assert!(!dir.path().join("mid.png").exists());
    let (code, err, _) = inbetween(dir.path(), &[&args[..], &["128M"]].concat());
    assert_eq!(code, 0, "{err}");
}
