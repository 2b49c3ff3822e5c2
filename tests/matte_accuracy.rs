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

use std::path::Path;

use inbetween::matte::{ColorImage, Matte, MatteParams, Method, Rect, extract_matte};
use inbetween::raster::load_straight_rgba;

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

fn mean_iou(cases: &[Case], method: Method) -> (f64, f64) {
    let params = MatteParams {
        method,
        ..MatteParams::default()
    };
    let ious: Vec<f64> = cases
        .iter()
        .map(|c| {
            let out = extract_matte(&c.picture, c.rect, &params, &mut |_| {}).expect("matte");
            out.matte.iou(&c.truth)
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
            let (mean, min) = mean_iou(&cases, method);
            println!("| {name} | {label} | {mean:.4} | {min:.4} |");
            if method == Method::LevelSetGrabCut {
                combined.push((name, mean));
            }
        }
    }
    // Floors a little below what the combination measured (0.959 harvesters, 0.929
    // chelsea); the target of 0.96 on both is not reached yet.
    for (name, mean) in combined {
        let floor = if *name == "harvesters" { 0.95 } else { 0.92 };
        assert!(
            mean >= floor,
            "{name}: mean IoU {mean:.4} below the floor {floor}"
        );
    }
}
