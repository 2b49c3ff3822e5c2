//! Text on pictures, in the DejaVu Sans font embedded in the binary (no system fonts): the
//! trajectory plot's labels and the style pad's axis labels.

use std::sync::Once;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontStyle, register_font};

use super::Pixmap;

/// DejaVu Sans (Bitstream Vera license, see assets/fonts/DejaVuSans-LICENSE.txt).
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The family name the embedded font is registered under with plotters.
pub const FAMILY: &str = "sans-serif";

/// Registers the embedded font with plotters under [`FAMILY`], once per process; every
/// plotters drawing with text calls it first.
pub fn register_embedded_font() -> Result<(), String> {
    static ONCE: Once = Once::new();
    let mut result = Ok(());
    ONCE.call_once(|| {
        result = register_font(FAMILY, FontStyle::Normal, FONT)
            .map_err(|_| "the embedded font is not a valid TTF".to_string());
    });
    result
}

/// Which point of a label its position names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Anchor {
    /// The label's top-left corner.
    TopLeft,
    /// The label's bottom-right corner.
    BottomRight,
}

/// Writes `lines` of text (one below the other, `size` pixels high) onto the opaque picture
/// `p` in `rgb` over a box of `backing` (so whatever is drawn there does not garble it), the
/// block's `anchor` corner at `at`; antialiased, alpha left opaque. For pictures drawn once
/// (a pad's background), not per frame.
pub fn draw_label(
    p: &mut Pixmap,
    lines: &[&str],
    at: (i32, i32),
    size: f64,
    [rgb, backing]: [[u8; 3]; 2],
    anchor: Anchor,
) -> Result<(), String> {
    register_embedded_font()?;
    let (w, h) = (p.width(), p.height());
    let mut buffer: Vec<u8> = p
        .data()
        .chunks_exact(4)
        .flat_map(|px| [px[0], px[1], px[2]])
        .collect();
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (w, h)).into_drawing_area();
        let pos = match anchor {
            Anchor::TopLeft => Pos::new(HPos::Left, VPos::Top),
            Anchor::BottomRight => Pos::new(HPos::Right, VPos::Bottom),
        };
        let colour = RGBColor(rgb[0], rgb[1], rgb[2]);
        let style = TextStyle::from((FAMILY, size).into_font())
            .color(&colour)
            .pos(pos);
        let step = (size * 1.25).round() as i32;
        let count = lines.len() as i32;
        let mut widest = 0;
        for line in lines {
            let (w, _) = root
                .estimate_text_size(line, &style)
                .map_err(|e| e.to_string())?;
            widest = widest.max(w as i32);
        }
        let (bw, bh) = (widest + 4, count * step + 2);
        let corner = match anchor {
            Anchor::TopLeft => (at.0 - 2, at.1 - 2),
            Anchor::BottomRight => (at.0 - bw + 2, at.1 - bh + 2),
        };
        let box_colour = RGBColor(backing[0], backing[1], backing[2]);
        root.draw(&Rectangle::new(
            [corner, (corner.0 + bw, corner.1 + bh)],
            box_colour.filled(),
        ))
        .map_err(|e| e.to_string())?;
        for (k, line) in lines.iter().enumerate() {
            let y = match anchor {
                Anchor::TopLeft => at.1 + k as i32 * step,
                Anchor::BottomRight => at.1 - (count - 1 - k as i32) * step,
            };
            root.draw_text(line, &style, (at.0, y))
                .map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    for (px, rgb) in p.data_mut().chunks_exact_mut(4).zip(buffer.chunks_exact(3)) {
        px.copy_from_slice(&[rgb[0], rgb[1], rgb[2], 255]);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_label_draws_inside_its_corner() {
        let mut p = Pixmap::new(120, 60);
        // Black, with a blue band under where the label goes: the backing box covers it.
        for (i, px) in p.data_mut().chunks_exact_mut(4).enumerate() {
            let blue = (i % 120) < 40 && i / 120 < 30;
            px.copy_from_slice(&if blue {
                [0, 0, 200, 255]
            } else {
                [0, 0, 0, 255]
            });
        }
        let colours = [[255, 255, 255], [0, 0, 0]];
        draw_label(
            &mut p,
            &["reach", "17 to 81"],
            (2, 2),
            12.0,
            colours,
            Anchor::TopLeft,
        )
        .unwrap();
        assert_eq!(
            p.pixel(1, 1),
            [0, 0, 0, 255],
            "the backing box hides what was there"
        );
        let lit = |x0: u32, x1: u32, y0: u32, y1: u32| {
            (y0..y1)
                .flat_map(|y| (x0..x1).map(move |x| (x, y)))
                .filter(|&(x, y)| p.pixel(x, y)[0] > 100)
                .count()
        };
        assert!(lit(0, 60, 0, 34) > 40, "both lines are drawn top left");
        assert_eq!(lit(70, 120, 36, 60), 0, "nothing far from the corner");
        assert!(p.data().chunks_exact(4).all(|px| px[3] == 255));
    }
}
