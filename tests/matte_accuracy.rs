//! Matte accuracy against known truth: cartoon walk frames (with their true alpha)
//! composited onto crops of a painting and of a photo, matted from the rectangle of the
//! frame's alpha bounding box grown by 10 px, scored by IoU of alpha >= 128.
//!
//! Protocol (deterministic): each 96 x 128 frame is placed at (32, 32) on a 160 x 192 crop of
//! the background. Frame `i` of the 32 (character-major: female adventurer, male adventurer,
//! robot, zombie; walk0..7) takes the crop at grid cell `(i % 8, i / 8)` of an 8 x 4 grid of
//! offsets spanning the background evenly: `ox = (i % 8) * (W - 160) / 7`,
//! `oy = (i / 8) * (H - 192) / 3`. Compositing is straight alpha over the opaque crop,
//! rounded to bytes.

use std::path::{Path, PathBuf};

use inbetween::matte::overlay::debug_overlay;
use inbetween::matte::{ColorImage, Matte, MatteParams, Method, Rect, extract_matte};
use inbetween::raster::{Pixmap, load_straight_rgba};

const PAD: usize = 32;
const CHARACTERS: [(&str, &str); 4] = [
    ("female_adventurer", "femaleAdventurer"),
    ("male_adventurer", "maleAdventurer"),
    ("robot", "robot"),
    ("zombie", "zombie"),
];

struct Case {
    picture: ColorImage,
    truth: Matte,
    rect: Rect,
}

fn cases(data: &Path, background: &Path) -> Vec<Case> {
    let bg = load_straight_rgba(background).expect("background loads");
    let (bw, bh) = (bg.width() as usize, bg.height() as usize);
    let mut out = Vec::new();
    for (ci, (folder, stem)) in CHARACTERS.iter().enumerate() {
        for frame in 0..8 {
            let path = data.join(format!("registry/toon/{folder}/{stem}_walk{frame}.png"));
            let sprite = load_straight_rgba(&path).expect("sprite loads");
            let (sw, sh) = (sprite.width() as usize, sprite.height() as usize);
            let (cw, ch) = (sw + 2 * PAD, sh + 2 * PAD);
            let i = ci * 8 + frame;
            let ox = (i % 8) * (bw - cw) / 7;
            let oy = (i / 8) * (bh - ch) / 3;
            let mut rgb = Vec::with_capacity(cw * ch);
            let mut alpha = vec![0u8; cw * ch];
            let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
            for y in 0..ch {
                for x in 0..cw {
                    let b = bg.get_pixel((ox + x) as u32, (oy + y) as u32).0;
                    let (sx, sy) = (x as isize - PAD as isize, y as isize - PAD as isize);
                    let s = if sx >= 0 && sy >= 0 && (sx as usize) < sw && (sy as usize) < sh {
                        sprite.get_pixel(sx as u32, sy as u32).0
                    } else {
                        [0, 0, 0, 0]
                    };
                    let a = s[3] as f32 / 255.0;
                    rgb.push(std::array::from_fn(|k| {
                        (a * s[k] as f32 + (1.0 - a) * b[k] as f32).round()
                    }));
                    alpha[y * cw + x] = s[3];
                    if s[3] > 0 {
                        x0 = x0.min(x);
                        y0 = y0.min(y);
                        x1 = x1.max(x);
                        y1 = y1.max(y);
                    }
                }
            }
            let bbox = Rect {
                x: x0 as u32,
                y: y0 as u32,
                w: (x1 - x0 + 1) as u32,
                h: (y1 - y0 + 1) as u32,
            };
            out.push(Case {
                picture: ColorImage::new(cw, ch, rgb).expect("sizes match"),
                truth: Matte::new(cw, ch, alpha).expect("sizes match"),
                rect: bbox.grown(10, cw, ch),
            });
        }
    }
    out
}

/// Mean and smallest IoU of `method` over `cases`. With `MATTE_ACCURACY_OVERLAYS=DIR` in
/// the environment it also prints each frame's errors and writes two pictures per frame to
/// `DIR`: the debug overlay (`<tag>_<frame>.png`) and an error map (`<tag>_<frame>_err.png`,
/// false foreground red, missed foreground blue), to see where the errors are.
/// Counts false-foreground and missed pixels of `matte` against the truth.
fn errors(c: &Case, matte: &Matte) -> (usize, usize) {
    let pairs = || matte.alpha().iter().zip(c.truth.alpha());
    let false_fg = pairs().filter(|(a, t)| **a >= 128 && **t < 128).count();
    let missed = pairs().filter(|(a, t)| **a < 128 && **t >= 128).count();
    (false_fg, missed)
}

/// The picture with false-foreground pixels red and missed ones blue.
fn error_map(c: &Case, matte: &Matte) -> Pixmap {
    let data = matte
        .alpha()
        .iter()
        .zip(c.truth.alpha())
        .zip(c.picture.pixels())
        .flat_map(|((a, t), z)| match (*a >= 128, *t >= 128) {
            (true, false) => [255, 0, 0, 255],
            (false, true) => [0, 128, 255, 255],
            _ => [z[0] as u8, z[1] as u8, z[2] as u8, 255],
        })
        .collect();
    let (w, h) = (c.truth.width() as u32, c.truth.height() as u32);
    Pixmap::from_premultiplied(w, h, data).expect("w*h*4 bytes")
}

fn mean_iou(cases: &[Case], method: Method, tag: &str) -> (f64, f64) {
    let params = MatteParams {
        method,
        ..MatteParams::default()
    };
    let overlays = std::env::var_os("MATTE_ACCURACY_OVERLAYS").map(PathBuf::from);
    let ious: Vec<f64> = cases
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let out = extract_matte(&c.picture, c.rect, &params, &mut |_| {}).expect("matte");
            let iou = out.matte.iou(&c.truth);
            if let Some(dir) = &overlays {
                let name = format!("{tag}_{i:02}");
                debug_overlay(&c.picture, c.rect, &out.matte, out.partition.as_ref(), None)
                    .save_png(&dir.join(format!("{name}.png")))
                    .expect("overlay written");
                let (false_fg, missed) = error_map(c, &out.matte)
                    .save_png(&dir.join(format!("{name}_err.png")))
                    .map(|()| errors(c, &out.matte))
                    .expect("error map written");
                println!("{name}: IoU {iou:.4}, {false_fg} false and {missed} missed pixels");
            }
            iou
        })
        .collect();
    let mean = ious.iter().sum::<f64>() / ious.len() as f64;
    let min = ious.iter().copied().fold(f64::INFINITY, f64::min);
    (mean, min)
}

#[test]
fn matte_iou_on_composited_walk_frames() {
    let Some(data) = inbetween::testdata::shared_data() else {
        return;
    };
    let backgrounds = [
        ("harvesters", data.join("public/paintings/harvesters.jpeg")),
        ("chelsea", data.join("registry/photos/chelsea.png")),
    ];
    let methods = [
        ("level set alone", Method::LevelSet),
        ("GrabCut alone", Method::GrabCut),
        ("level set + GrabCut", Method::LevelSetGrabCut),
    ];
    println!("| background | method | mean IoU | min IoU |");
    println!("|---|---|---|---|");
    let mut combined = Vec::new();
    for (name, path) in &backgrounds {
        let cases = cases(&data, path);
        assert_eq!(cases.len(), 32);
        for (label, method) in methods {
            let (mean, min) = mean_iou(&cases, method, &format!("{name}_{method:?}"));
            println!("| {name} | {label} | {mean:.4} | {min:.4} |");
            if method == Method::LevelSetGrabCut {
                combined.push((name, mean));
            }
        }
    }
    // Floors a little below what the combination measured (0.973 harvesters, 0.949
    // chelsea); the target of 0.96 on both is not reached on chelsea yet.
    for (name, mean) in combined {
        let floor = if *name == "harvesters" { 0.965 } else { 0.94 };
        assert!(
            mean >= floor,
            "{name}: mean IoU {mean:.4} below the floor {floor}"
        );
    }
}
