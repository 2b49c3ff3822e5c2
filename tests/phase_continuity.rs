//! The in-between is continuous at every phase, ends included: on every pair (i, i+2) of the
//! shared walk cycles a phase step of 0.001 next to pose A or pose B changes at most
//! [`MAX_JUMP_PX`] pixels by more than [`JUMP_LEVEL`] in any channel of the premultiplied
//! render, and phases 0 and 1 are the two poses' own warps. What only pose B has (a bar
//! beside a square) fades in linearly: its covered area within 2 % of the straight line at
//! every phase, checked over the whole frame. `INBETWEEN_STRIPS=DIR` also
//! writes, per pair, a strip of phases 0, 0.001, 0.25, 0.5, 0.75, 0.999 and 1 to look at.

use std::path::Path;

use inbetween::eval::load_sequence;
use inbetween::prepare::{FitOptions, PrepareSettings, fit_in_place};
use inbetween::raster::Pixmap;
use inbetween::render::{PreparedScene, Renderer, View};
use testkit::shared_data;

/// A channel change above this is a visible jump.
const JUMP_LEVEL: u8 = 32;
/// At most this many pixels may jump over a phase step of [`END_STEP`] at either end.
const MAX_JUMP_PX: usize = 20;
/// The phase step next to each pose.
const END_STEP: f64 = 0.001;

/// Pixels of `a` and `b` that differ by more than [`JUMP_LEVEL`] in some channel.
fn jumps(a: &Pixmap, b: &Pixmap) -> usize {
    a.data()
        .chunks_exact(4)
        .zip(b.data().chunks_exact(4))
        .filter(|(p, q)| {
            p.iter()
                .zip(q.iter())
                .any(|(x, y)| x.abs_diff(*y) > JUMP_LEVEL)
        })
        .count()
}

/// The pair's scene, fitted as `inbetween eval` fits it.
fn prepared(dir: &Path, a: &Pixmap, b: &Pixmap) -> PreparedScene {
    let settings = PrepareSettings::default();
    let mut scene =
        PreparedScene::from_two_pictures((dir, a.clone()), (dir, b.clone()), &settings).unwrap();
    let options = FitOptions {
        threads: 1,
        ..FitOptions::default()
    };
    fit_in_place(&mut scene, &options, dir, &|_, _| {}).unwrap();
    scene
}

fn render(scene: &PreparedScene, s: f64) -> Pixmap {
    let mut out = Pixmap::new(scene.size.0, scene.size.1);
    Renderer::new().render(scene, &[s], &View::identity(scene.size), [0; 4], &mut out);
    out
}

/// Frames laid side by side.
fn strip(frames: &[Pixmap]) -> Pixmap {
    let (w, h) = (frames[0].width(), frames[0].height());
    let mut out = Pixmap::new(w * frames.len() as u32, h);
    let stride = out.width() as usize * 4;
    for (k, f) in frames.iter().enumerate() {
        for y in 0..h as usize {
            let row = &f.data()[y * w as usize * 4..(y + 1) * w as usize * 4];
            let at = y * stride + k * w as usize * 4;
            out.data_mut()[at..at + row.len()].copy_from_slice(row);
        }
    }
    out
}

/// The worst jump at either end over every pair (i, i+2) of the frames in `dir` matching
/// `pattern`, printed per pair.
fn worst_end_jump(dir: &Path, pattern: &str) -> usize {
    let seq = load_sequence(dir, pattern).unwrap();
    let strips = std::env::var_os("INBETWEEN_STRIPS").map(std::path::PathBuf::from);
    let mut worst = 0;
    for i in 0..seq.frames.len() - 2 {
        let (a, b) = (&seq.frames[i], &seq.frames[i + 2]);
        let scene = prepared(dir, &a.1, &b.1);
        let phases = [0.0, END_STEP, 0.25, 0.5, 0.75, 1.0 - END_STEP, 1.0];
        let frames: Vec<Pixmap> = phases.iter().map(|&s| render(&scene, s)).collect();
        let (start, end) = (jumps(&frames[0], &frames[1]), jumps(&frames[5], &frames[6]));
        let middle = jumps(&frames[3], &frames[4]);
        eprintln!(
            "{} -> {}: {start} px jump over [0, {END_STEP}], {end} over [{}, 1] \
             (a quarter step at 0.5: {middle})",
            a.0,
            b.0,
            1.0 - END_STEP
        );
        worst = worst.max(start).max(end);
        if let Some(out) = &strips {
            std::fs::create_dir_all(out).unwrap();
            let name = format!("{}-{}", a.0.trim_end_matches(".png"), b.0);
            strip(&frames).save_png(&out.join(name)).unwrap();
        }
    }
    worst
}

fn check(dir: &str, pattern: &str) {
    let Some(data) = shared_data() else { return };
    let worst = worst_end_jump(&data.join(dir), pattern);
    assert!(
        worst <= MAX_JUMP_PX,
        "{dir}: {worst} px jump by more than {JUMP_LEVEL} over a phase step of {END_STEP} at \
         an end (at most {MAX_JUMP_PX})"
    );
}

#[test]
fn robot_walk_ends_are_continuous() {
    check("registry/toon/robot", "robot_walk?.png");
}

#[test]
fn zombie_walk_ends_are_continuous() {
    check("registry/toon/zombie", "zombie_walk?.png");
}

#[test]
fn female_adventurer_walk_ends_are_continuous() {
    check(
        "registry/toon/female_adventurer",
        "femaleAdventurer_walk?.png",
    );
}

#[test]
fn male_adventurer_walk_ends_are_continuous() {
    check("registry/toon/male_adventurer", "maleAdventurer_walk?.png");
}

#[test]
fn alien_walk_ends_are_continuous() {
    check("public/alien", "p1_walk??.png");
}

/// A flat-colour picture of `w` x `h` with the pixel rectangles `rects` ([x0, y0, x1, y1])
/// filled, premultiplied, opaque.
fn rectangles(w: u32, h: u32, rects: &[[u32; 4]]) -> Pixmap {
    let mut p = Pixmap::new(w, h);
    for &[x0, y0, x1, y1] in rects {
        for y in y0..y1 {
            for x in x0..x1 {
                let i = ((y * w + x) * 4) as usize;
                p.data_mut()[i..i + 4].copy_from_slice(&[40, 120, 200, 255]);
            }
        }
    }
    p
}

/// How far (percent) the covered area of what only pose B has may stray from the straight
/// line between the two poses' areas at any phase.
const MOST_AREA_OFF_LINE: f64 = 2.0;

#[test]
fn what_only_pose_b_has_fades_in_linearly_over_the_whole_frame() {
    // Pose A: a 40-px square; pose B: the same square and a 60 x 8 bar beside it, touching
    // its right side. At every phase k / 40: the covered area (sum of alpha) is within
    // MOST_AREA_OFF_LINE % of the straight line between the poses' areas (A's square is not
    // stretched along the bar); the square is opaque; nothing is drawn more than 3 px from
    // both shapes; and the bar's inside beyond the square's reach is one even alpha of
    // 255 s (no rim, no hole, no clipped part). Steps of END_STEP at either end jump at most
    // MAX_JUMP_PX pixels (one pass over A's grid alone drew 1,890 of B's 2,080 opaque
    // pixels at 0.999).
    let (w, h) = (160u32, 100u32);
    let square = [30, 30, 70, 70];
    let bar = [70, 46, 130, 54];
    let a = rectangles(w, h, &[square]);
    let b = rectangles(w, h, &[square, bar]);
    let scene = prepared(Path::new("bar"), &a, &b);
    let area = |p: &Pixmap| {
        p.data()
            .chunks_exact(4)
            .map(|px| px[3] as f64 / 255.0)
            .sum::<f64>()
    };
    let near = |x: u32, y: u32, [x0, y0, x1, y1]: [u32; 4]| {
        x + 3 >= x0 && x < x1 + 3 && y + 3 >= y0 && y < y1 + 3
    };
    let [at_a, after_a, before_b, at_b] =
        [0.0, END_STEP, 1.0 - END_STEP, 1.0].map(|s| render(&scene, s));
    let (area_a, area_b) = (area(&at_a), area(&at_b));
    assert!((area_a - 1600.0).abs() < 1.0 && (area_b - 2080.0).abs() < 1.0);
    let mut worst: f64 = 0.0;
    for k in 0..=40 {
        let s = k as f64 / 40.0;
        let frame = render(&scene, s);
        let line = area_a + (area_b - area_a) * s;
        let got = area(&frame);
        let off = 100.0 * (got - line) / line;
        eprintln!("phase {s:.3}: covered area {got:.0}, the straight line {line:.0} ({off:+.2} %)");
        worst = worst.max(off.abs());
        assert!(
            off.abs() <= MOST_AREA_OFF_LINE,
            "phase {s}: covered area {got:.0} is {off:+.2} % off the line {line:.0}"
        );
        let even = (255.0 * s).round() as i32;
        for y in 0..h {
            for x in 0..w {
                let alpha = frame.alpha(x, y);
                if (32..68).contains(&x) && (32..68).contains(&y) {
                    assert_eq!(alpha, 255, "phase {s}: the square at ({x}, {y})");
                } else if !near(x, y, square) && !near(x, y, bar) {
                    assert_eq!(alpha, 0, "phase {s}: ({x}, {y}) is far from both shapes");
                } else if (78..128).contains(&x) && (47..53).contains(&y) {
                    assert!(
                        (alpha as i32 - even).abs() <= 3,
                        "phase {s}: the bar at ({x}, {y}) is {alpha}, not {even}"
                    );
                }
            }
        }
    }
    let (start, end) = (jumps(&at_a, &after_a), jumps(&before_b, &at_b));
    eprintln!(
        "worst {worst:.2} % off the line; areas {area_a:.0} / {:.0} at 0 / {END_STEP}, {:.0} / \
         {area_b:.0} at {} / 1; {start} and {end} px jump",
        area(&after_a),
        area(&before_b),
        1.0 - END_STEP
    );
    assert!(
        start <= MAX_JUMP_PX && end <= MAX_JUMP_PX,
        "{start} / {end} px jump"
    );
}
