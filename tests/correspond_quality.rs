//! In-between quality of the automatic correspondences on real walk cycles.
//!
//! For every triplet (i, i+2) -> i+1 of a drawn walk cycle, pose i's outline is matched with
//! pose i+2's, the matched points are moved halfway, and the polygon they form is compared
//! with the real frame i+1's silhouette (alpha >= 128) by IoU and symmetric Chamfer distance,
//! against copying frame i and a cross-dissolve of frames i and i+2. This measures the
//! correspondence alone, before any warp, so a regression here is the matcher's fault.

use std::path::{Path, PathBuf};

use inbetween::correspond::{AlignOptions, auto_correspond};
use inbetween::raster::{Pixmap, load_picture};
use inbetween::shape::{
    AnchorSpacing, Contour, Matte, component_anchors, extract_components, fill_polygons,
    outer_contours,
};

/// Anchor spacing used for the measurement, in pixels of arc length.
const SPACING: f32 = 2.0;

/// The walk cycles: four toon characters (8 frames) and the alien (11 frames).
fn sequences(data: &Path) -> Vec<(String, Vec<PathBuf>)> {
    let mut out = Vec::new();
    for name in ["female_adventurer", "male_adventurer", "robot", "zombie"] {
        let dir = data.join("registry/toon").join(name);
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.unwrap().path())
            .filter(|p| p.file_name().unwrap().to_string_lossy().contains("_walk"))
            .collect();
        files.sort();
        out.push((name.to_string(), files));
    }
    let alien: Vec<PathBuf> = (1..=11)
        .map(|i| data.join(format!("public/alien/p1_walk{i:02}.png")))
        .collect();
    out.push(("alien".to_string(), alien));
    out
}

/// Loads a sequence onto one canvas, each frame aligned by bottom centre.
fn load_aligned(files: &[PathBuf]) -> Vec<Pixmap> {
    let pics: Vec<Pixmap> = files.iter().map(|f| load_picture(f).unwrap()).collect();
    let w = pics.iter().map(Pixmap::width).max().unwrap();
    let h = pics.iter().map(Pixmap::height).max().unwrap();
    pics.iter()
        .map(|p| {
            let mut c = Pixmap::new(w, h);
            let (ox, oy) = ((w - p.width()) / 2, h - p.height());
            for y in 0..p.height() {
                let src =
                    &p.data()[(y * p.width() * 4) as usize..((y + 1) * p.width() * 4) as usize];
                let at = (((y + oy) * w + ox) * 4) as usize;
                c.data_mut()[at..at + src.len()].copy_from_slice(src);
            }
            c
        })
        .collect()
}

/// The silhouette of a cross-dissolve at 0.5, blended in floating point.
fn dissolve_matte(a: &Pixmap, b: &Pixmap) -> Matte {
    let mut m = Matte::new(a.width(), a.height());
    for y in 0..a.height() {
        for x in 0..a.width() {
            if 0.5 * (a.alpha(x, y) as f32 + b.alpha(x, y) as f32) >= 128.0 {
                m.set(x, y, true);
            }
        }
    }
    m
}

/// The silhouette of the correspondence's in-between at phase 0.5.
///
/// Outlines carry no holes, so interior pixels that are transparent in both key frames (a
/// ring's opening, a see-through visor) are taken out again: any warp of the pictures keeps
/// them, and leaving them in would charge the correspondence for what it never sees.
fn midway_matte(a: &Pixmap, b: &Pixmap, opts: &AlignOptions) -> Matte {
    let ca = extract_components(a, None).unwrap();
    let cb = extract_components(b, None).unwrap();
    let anchors = component_anchors(&ca[0], AnchorSpacing::Pixels(SPACING), 0).unwrap();
    let pairs = auto_correspond(&anchors, &ca[0], &cb[0], opts);
    let mut polygons: Vec<Vec<glam::Vec2>> = vec![Vec::new(); ca[0].contours.len()];
    for p in &pairs {
        polygons[anchors[p.anchor].piece].push(p.at(0.5));
    }
    let polygons: Vec<Contour> = polygons.into_iter().map(Contour::new).collect();
    let mut mid = fill_polygons(&polygons, a.width(), a.height());
    let (fill_a, fill_b) = (
        fill_polygons(&ca[0].contours, a.width(), a.height()),
        fill_polygons(&cb[0].contours, a.width(), a.height()),
    );
    for y in 0..a.height() {
        for x in 0..a.width() {
            let (xi, yi) = (x as i64, y as i64);
            let hole_a = fill_a.get(xi, yi) && !ca[0].matte.get(xi, yi);
            let hole_b = fill_b.get(xi, yi) && !cb[0].matte.get(xi, yi);
            if hole_a && hole_b {
                mid.set(x, y, false);
            }
        }
    }
    mid
}

/// A silhouette with its holes filled: everything inside its outer outlines.
fn outline_matte(m: &Matte) -> Matte {
    let mut p = Pixmap::new(m.width(), m.height());
    for y in 0..m.height() {
        for x in 0..m.width() {
            if m.get(x as i64, y as i64) {
                p.data_mut()[((y * m.width() + x) * 4 + 3) as usize] = 255;
            }
        }
    }
    fill_polygons(&outer_contours(&p), m.width(), m.height())
}

/// Mean (IoU, Chamfer) per method, in the order: correspondence midway, copy, dissolve.
/// With `outlines`, every silhouette (the truth too) has its holes filled first.
fn evaluate(frames: &[Pixmap], opts: &AlignOptions, outlines: bool) -> [(f64, f64); 3] {
    let mut sums = [(0.0, 0.0); 3];
    let triplets = frames.len() - 2;
    let prepare = |m: Matte| if outlines { outline_matte(&m) } else { m };
    for i in 0..triplets {
        let truth = prepare(Matte::from_alpha(&frames[i + 1]));
        let methods = [
            midway_matte(&frames[i], &frames[i + 2], opts),
            Matte::from_alpha(&frames[i]),
            dissolve_matte(&frames[i], &frames[i + 2]),
        ]
        .map(prepare);
        for (s, m) in sums.iter_mut().zip(&methods) {
            s.0 += m.iou(&truth);
            s.1 += m.chamfer_distance(&truth);
        }
    }
    sums.map(|(iou, ch)| (iou / triplets as f64, ch / triplets as f64))
}

#[test]
fn midway_contours_beat_copy_and_dissolve_on_real_walk_cycles() {
    let Some(data) = testkit::shared_data() else {
        return;
    };
    let opts = AlignOptions::default();
    let sequences: Vec<(String, Vec<Pixmap>)> = sequences(&data)
        .into_iter()
        .map(|(name, files)| (name, load_aligned(&files)))
        .collect();
    let mut wins = 0;
    for outlines in [false, true] {
        println!(
            "\n{}\n{:<18} {:>20} {:>20} {:>20}",
            if outlines {
                "holes filled in every silhouette (outlines only)"
            } else {
                "silhouettes alpha >= 128 (holes common to both key frames kept)"
            },
            "sequence (means)",
            "midway IoU/Chamfer",
            "copy i IoU/Chamfer",
            "dissolve IoU/Chamfer"
        );
        for (name, frames) in &sequences {
            let [mid, copy, dissolve] = evaluate(frames, &opts, outlines);
            let beats = mid.0 > copy.0.max(dissolve.0) && mid.1 < copy.1.min(dissolve.1);
            if !outlines {
                wins += beats as usize;
            }
            let cell = |m: (f64, f64)| format!("{:.4} / {:.3}", m.0, m.1);
            println!(
                "{:<18} {:>20} {:>20} {:>20} {}",
                name,
                cell(mid),
                cell(copy),
                cell(dissolve),
                if beats { "beats both" } else { "" }
            );
        }
    }
    assert!(
        wins >= 4,
        "the midway contour beats both baselines on only {wins} of 5 walk cycles"
    );
}
