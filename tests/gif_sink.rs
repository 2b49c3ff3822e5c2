//! `play --sink gif:` keeps the colours and the clock: on the embedded demo its images hold
//! at least 90 % of the distinct colours that `render --gif`'s quantiser keeps on the same
//! frames, differ from the PNG sink's frames by at most 2 of 255 on average, and a 30 fps
//! run lasts exactly its deadlines (delays of 3 and 4 hundredths).

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use inbetween::raster::{Pixmap, write_gif};
use testkit::TempDir;

fn play(sink: &str) {
    let out = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .args(["play", "--frames", "30", "--no-watch", "--sink", sink])
        .env("DISPLAY", "")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Every image of a GIF as RGB, with its delay in hundredths.
fn decode_gif(path: &Path) -> Vec<(Vec<u8>, u16)> {
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options
        .read_info(std::fs::File::open(path).unwrap())
        .unwrap();
    let mut images = Vec::new();
    while let Some(f) = decoder.read_next_frame().unwrap() {
        let rgb: Vec<u8> = f
            .buffer
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        images.push((rgb, f.delay));
    }
    images
}

fn distinct(rgb: &[u8]) -> usize {
    rgb.chunks_exact(3)
        .map(|p| [p[0], p[1], p[2]])
        .collect::<HashSet<_>>()
        .len()
}

fn mean_difference(a: &[u8], b: &[u8]) -> f64 {
    assert_eq!(a.len(), b.len());
    let total: u64 = a.iter().zip(b).map(|(x, y)| x.abs_diff(*y) as u64).sum();
    total as f64 / a.len() as f64
}

#[test]
fn gif_sink_keeps_render_gifs_colours_and_a_30_fps_clock() {
    let dir = TempDir::new("gif-sink").unwrap();
    let pngs = dir.path().join("png");
    let gif_path = dir.path().join("play.gif");
    play(&format!("png:{}", pngs.display()));
    play(&format!("gif:{}", gif_path.display()));
    let mut png_files: Vec<PathBuf> = std::fs::read_dir(&pngs)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    png_files.sort();
    let png_frames: Vec<Vec<u8>> = png_files
        .iter()
        .map(|p| image::open(p).unwrap().to_rgb8().into_raw())
        .collect();
    let images = decode_gif(&gif_path);

    // Timing: 30 deadlines last one second whatever the misses; without any, every image
    // shows for 3 or 4 hundredths.
    let total: u32 = images.iter().map(|(_, d)| u32::from(*d)).sum();
    assert_eq!(
        total,
        100,
        "{:?}",
        images.iter().map(|i| i.1).collect::<Vec<_>>()
    );
    if images.len() == 30 {
        assert!(images.iter().all(|(_, d)| *d == 3 || *d == 4));
    }
    println!(
        "{} images, {:.1} ms per deadline on average",
        images.len(),
        total as f64 * 10.0 / 30.0
    );

    // Colours: each image against the PNG frame it shows (the closest one: a loaded
    // machine may repeat or skip frames differently in the two runs).
    let (mut kept, mut render_kept, mut difference) = (0usize, 0usize, 0.0);
    let render_gif = dir.path().join("render.gif");
    for (rgb, _) in &images {
        let (best, d) = png_frames
            .iter()
            .enumerate()
            .map(|(i, f)| (i, mean_difference(rgb, f)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        difference += d;
        let picture = image::open(&png_files[best]).unwrap().to_rgba8();
        let (w, h) = picture.dimensions();
        let pixmap = Pixmap::from_premultiplied(w, h, picture.into_raw()).unwrap();
        write_gif(&render_gif, &[&pixmap], 30).unwrap();
        render_kept += distinct(&decode_gif(&render_gif)[0].0);
        kept += distinct(rgb);
    }
    let difference = difference / images.len() as f64;
    let share = kept as f64 / render_kept as f64;
    println!(
        "gif sink: {kept} distinct colours over {} images, render --gif's quantiser {render_kept} \
         ({:.1} %); mean difference from the PNG sink {difference:.2} of 255",
        images.len(),
        100.0 * share
    );
    assert!(
        share >= 0.9,
        "{:.1} % of render --gif's colours",
        100.0 * share
    );
    assert!(difference <= 2.0, "mean difference {difference:.2} of 255");
}
