//! The two diagrams of a motion trajectory (paper A, Figure 8), drawn to a PNG.
//!
//! (a) spatio-temporal: the pendulum bob's horizontal position `L sin(theta)` against time;
//! (b) spatial: the bob's path in the plane, `(L sin(theta), -L cos(theta))`, the projection
//! of the spatio-temporal curve onto the picture. Exact, BARMA and linear ARMA are drawn in
//! three colours. Text uses the DejaVu Sans font embedded in the binary (no system fonts).

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

/// DejaVu Sans (Bitstream Vera license, see assets/fonts/DejaVuSans-LICENSE.txt).
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Family name the embedded font is registered under.
const FAMILY: &str = "sans-serif";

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

fn register() -> Result<(), PlotError> {
    static ONCE: Once = Once::new();
    let mut result = Ok(());
    ONCE.call_once(|| {
        result = register_font(FAMILY, FontStyle::Normal, FONT)
            .map_err(|_| PlotError::Draw("embedded font is not a valid TTF".into()));
    });
    result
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
    register()?;
    let mut rgb = vec![0u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let (left, right) = root.split_horizontally(width * 3 / 5);
        let frames = curves.iter().map(|c| c.degrees.len()).max().unwrap_or(0);
        let seconds = frames as f64 / fps;
        let x_of = |deg: f64| length_m * deg.to_radians().sin();
        let y_of = |deg: f64| -length_m * deg.to_radians().cos();

        let mut temporal = ChartBuilder::on(&left)
            .caption("(a) spatio-temporal", (FAMILY, 22))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0..seconds.max(1e-3), -length_m..length_m)
            .map_err(draw_err)?;
        temporal
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc("x = L sin(theta) (m)")
            .label_style((FAMILY, 14))
            .draw()
            .map_err(draw_err)?;
        for (i, c) in curves.iter().enumerate() {
            let colour = RGBColor(c.rgb.0, c.rgb.1, c.rgb.2);
            // The first curve (the reference) is drawn wider, so a forecast on top of it
            // leaves it visible.
            let width = if i == 0 { 5 } else { 2 };
            let points = c
                .degrees
                .iter()
                .enumerate()
                .map(|(n, &d)| (n as f64 / fps, x_of(d)));
            temporal
                .draw_series(LineSeries::new(points, colour.stroke_width(width)))
                .map_err(draw_err)?
                .label(c.name)
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour));
        }
        temporal
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FAMILY, 14))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(draw_err)?;

        let mut spatial = ChartBuilder::on(&right)
            .caption("(b) spatial", (FAMILY, 22))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d(-length_m..length_m, -length_m * 1.05..length_m * 0.25)
            .map_err(draw_err)?;
        spatial
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style((FAMILY, 14))
            .draw()
            .map_err(draw_err)?;
        for (i, c) in curves.iter().enumerate() {
            let colour = RGBColor(c.rgb.0, c.rgb.1, c.rgb.2);
            // Each curve is drawn slightly lower than the last so paths on the same arc stay
            // distinguishable.
            let offset = -0.03 * length_m * i as f64;
            let points = c.degrees.iter().map(|&d| (x_of(d), y_of(d) + offset));
            spatial
                .draw_series(LineSeries::new(points, colour.stroke_width(2)))
                .map_err(draw_err)?;
        }
        spatial
            .draw_series(std::iter::once(Circle::new((0.0, 0.0), 4, BLACK.filled())))
            .map_err(draw_err)?;
        root.present().map_err(draw_err)?;
    }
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
