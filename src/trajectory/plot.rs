//! The two diagrams of a motion trajectory (paper A, Figure 8), drawn to a PNG.
//!
//! (a) spatio-temporal: the pendulum bob's horizontal position `L sin(theta)` against time;
//! (b) spatial: the bob's path in the plane, `(L sin(theta), -L cos(theta))`, the projection
//! of the spatio-temporal curve onto the picture. Exact, BARMA and linear ARMA are drawn in
//! three colours, the reference (the first curve) a little wider and underneath, the second
//! (BARMA) on top, so a forecast that tracks the reference hides neither. Everything is drawn
//! at [`SUPERSAMPLE`] times the size and averaged down, so the lines are thin and
//! antialiased. Text uses the DejaVu Sans font embedded in the binary (no system fonts).

use std::path::Path;

use plotters::prelude::*;

use crate::raster::text::{FAMILY, register_embedded_font};

/// Each output pixel is the mean of this many squared drawn pixels (antialiasing).
const SUPERSAMPLE: u32 = 3;

/// How far (in pendulum lengths) each curve of the spatial diagram is drawn below the one
/// before it, so paths on the same arc stay distinguishable (its legend says so).
const SPATIAL_SHIFT: f64 = 0.03;

/// One curve to draw: its name, colour and angle per frame (degrees).
#[derive(Debug, Clone, Copy)]
pub struct Curve<'a> {
    /// Legend text.
    pub name: &'a str,
    /// Line colour (RGB).
    pub rgb: (u8, u8, u8),
    /// Angle per frame, degrees.
    pub degrees: &'a [f64],
}

/// Why the plot could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Drawing failed (plotters' message).
    #[error("drawing the plot: {0}")]
    Draw(String),
    /// Encoding or writing the PNG failed.
    #[error("writing {path}: {source}")]
    Write {
        /// The file.
        path: String,
        /// Why.
        source: image::ImageError,
    },
}

fn draw_err(e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// A tick label: one decimal, and never "-0.0".
fn tick(v: &f64) -> String {
    let v = if v.abs() < 5e-10 { 0.0 } else { *v };
    format!("{v:.1}")
}

/// Averages `k x k` blocks of an RGB picture of `width * k` x `height * k` pixels.
fn downsample(big: &[u8], (width, height): (u32, u32), k: u32) -> Vec<u8> {
    let (w, h, k) = (width as usize, height as usize, k as usize);
    let mut out = vec![0u8; w * h * 3];
    for y in 0..h {
        for x in 0..w {
            for c in 0..3 {
                let sum: u32 = (0..k)
                    .flat_map(|dy| (0..k).map(move |dx| (dy, dx)))
                    .map(|(dy, dx)| big[((y * k + dy) * w * k + x * k + dx) * 3 + c] as u32)
                    .sum();
                out[(y * w + x) * 3 + c] = ((sum + (k * k) as u32 / 2) / (k * k) as u32) as u8;
            }
        }
    }
    out
}

/// The legend both diagrams draw in their upper right corner: labels of `size` output
/// pixels on a translucent white box, in a drawing `k` times the output size.
fn draw_legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    size: u32,
    k: u32,
) -> Result<(), PlotError> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FAMILY, size * k))
        .legend_area_size(28 * k)
        .margin(8 * k)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(draw_err)
}

/// Draws both diagrams for curves sampled at `fps` of a pendulum of `length_m`, as a
/// `width` x `height` PNG at `path`.
pub fn write_trajectory_plot(
    path: &Path,
    curves: &[Curve<'_>],
    fps: f64,
    length_m: f64,
    (width, height): (u32, u32),
) -> Result<(), PlotError> {
    register_embedded_font().map_err(PlotError::Draw)?;
    let k = SUPERSAMPLE;
    // Sizes below are in output pixels; `px` scales them to the supersampled drawing.
    let px = |v: u32| v * k;
    let font = |size: u32| (FAMILY, px(size));
    let mut big = vec![0u8; (width * k) as usize * (height * k) as usize * 3];
    {
        let root =
            BitMapBackend::with_buffer(&mut big, (width * k, height * k)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let (left, right) = root.split_horizontally(px(width * 3 / 5));
        let frames = curves.iter().map(|c| c.degrees.len()).max().unwrap_or(0);
        let seconds = frames as f64 / fps;
        let x_of = |deg: f64| length_m * deg.to_radians().sin();
        let y_of = |deg: f64| -length_m * deg.to_radians().cos();
        // The reference underneath, then the others last to first: the second curve on top.
        let order: Vec<usize> = (0..curves.len().min(1))
            .chain((1..curves.len()).rev())
            .collect();
        let stroke = |i: usize| if i == 0 { 5 } else { 3 };

        let mut temporal = ChartBuilder::on(&left)
            .caption("(a) spatio-temporal", font(22))
            .margin(px(12))
            .x_label_area_size(px(36))
            .y_label_area_size(px(56))
            .build_cartesian_2d(0.0..seconds.max(1e-3), -length_m..length_m)
            .map_err(draw_err)?;
        temporal
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc("x = L sin(theta) (m)")
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .label_style(font(14))
            .draw()
            .map_err(draw_err)?;
        for &i in &order {
            let c = &curves[i];
            let colour = RGBColor(c.rgb.0, c.rgb.1, c.rgb.2);
            let points = c
                .degrees
                .iter()
                .enumerate()
                .map(|(n, &d)| (n as f64 / fps, x_of(d)));
            let width = stroke(i);
            temporal
                .draw_series(LineSeries::new(points, colour.stroke_width(width)))
                .map_err(draw_err)?
                .label(c.name)
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + px(20) as i32, y)], colour.stroke_width(width))
                });
        }
        draw_legend(&mut temporal, 14, k)?;

        let mut spatial = ChartBuilder::on(&right)
            .caption("(b) spatial", font(22))
            .margin(px(12))
            .x_label_area_size(px(36))
            .y_label_area_size(px(56))
            .build_cartesian_2d(-length_m..length_m, -length_m * 1.05..length_m * 0.25)
            .map_err(draw_err)?;
        spatial
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .label_style(font(14))
            .draw()
            .map_err(draw_err)?;
        for &i in &order {
            let c = &curves[i];
            let colour = RGBColor(c.rgb.0, c.rgb.1, c.rgb.2);
            let shift = SPATIAL_SHIFT * length_m * i as f64;
            let points = c.degrees.iter().map(|&d| (x_of(d), y_of(d) - shift));
            let label = if i == 0 {
                format!("{} (on the arc)", c.name)
            } else {
                format!("{}, drawn {shift:.2} m lower", c.name)
            };
            let width = stroke(i);
            spatial
                .draw_series(LineSeries::new(points, colour.stroke_width(width)))
                .map_err(draw_err)?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + px(20) as i32, y)], colour.stroke_width(width))
                });
        }
        spatial
            .draw_series(std::iter::once(Circle::new(
                (0.0, 0.0),
                px(4),
                BLACK.filled(),
            )))
            .map_err(draw_err)?;
        draw_legend(&mut spatial, 13, k)?;
        root.present().map_err(draw_err)?;
    }
    let rgb = downsample(&big, (width, height), k);
    image::save_buffer(path, &rgb, width, height, image::ColorType::Rgb8).map_err(|source| {
        PlotError::Write {
            path: path.display().to_string(),
            source,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_a_png_with_text_and_curves() {
        let dir = std::env::temp_dir().join(format!("inbetween-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("plot.png");
        let a: Vec<f64> = (0..300).map(|n| 60.0 * (n as f64 * 0.1).cos()).collect();
        let b: Vec<f64> = a.iter().map(|x| x * 0.9).collect();
        let curves = [
            Curve {
                name: "exact",
                rgb: (0, 0, 0),
                degrees: &a,
            },
            Curve {
                name: "barma",
                rgb: (200, 30, 30),
                degrees: &b,
            },
        ];
        write_trajectory_plot(&path, &curves, 30.0, 1.0, (900, 360)).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (900, 360));
        let red = img.pixels().filter(|p| p[0] > 150 && p[1] < 80).count();
        assert!(red > 500, "red pixels {red}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
