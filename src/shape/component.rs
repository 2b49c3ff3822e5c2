use crate::raster::Pixmap;

use super::contour::{Contour, trace_outer};
use super::error::ShapeError;
use super::matte::{MATTE_THRESHOLD, Matte};

/// One moving part of a character: the outer contours of all its pieces, largest first.
///
/// A component usually is one piece; it has several when the label colour covers parts that
/// do not touch (a hand drawn apart from its arm). Holes are not traced: only outer
/// boundaries carry anchors.
#[derive(Clone, Debug, PartialEq)]
pub struct Component {
    /// The label colour (straight RGB) that defined it; `None` for the whole picture.
    pub label: Option<[u8; 3]>,
    /// Outer contours, one per piece, largest area first (never empty).
    pub contours: Vec<Contour>,
    /// The component's pixels (label colour AND matte, or the whole matte).
    pub matte: Matte,
}

/// Splits a picture into its moving components and traces each one's outer contours.
///
/// Without a label image the whole picture (alpha >= 128) is one component. With one, every
/// distinct colour among its opaque pixels (alpha >= 128) is a component, listed in order of
/// first appearance (row-major), and its pixels are that colour AND the matte. Matte pixels
/// whose label is transparent belong to no component. The label image only selects pixels:
/// outlines are still traced on the picture's alpha, so anti-aliased edges stay sub-pixel
/// accurate; where two components touch the outline runs halfway between their pixels.
pub fn extract_components(
    picture: &Pixmap,
    labels: Option<&Pixmap>,
) -> Result<Vec<Component>, ShapeError> {
    let matte = Matte::from_alpha(picture);
    if matte.is_empty() {
        return Err(ShapeError::EmptyMatte);
    }
    let Some(labels) = labels else {
        let contours = non_empty(crate::shape::outer_contours(picture))?;
        return Ok(vec![Component {
            label: None,
            contours,
            matte,
        }]);
    };
    if (labels.width(), labels.height()) != (picture.width(), picture.height()) {
        return Err(ShapeError::LabelSizeMismatch {
            picture_width: picture.width(),
            picture_height: picture.height(),
            label_width: labels.width(),
            label_height: labels.height(),
        });
    }
    let colours = label_colours(labels);
    if colours.is_empty() {
        return Err(ShapeError::NoLabels);
    }
    let (w, h) = (picture.width() as i64, picture.height() as i64);
    let alpha = |x: i64, y: i64| picture.data()[((y * w + x) * 4 + 3) as usize];
    colours
        .into_iter()
        .map(|colour| {
            let mut mask = Matte::new(picture.width(), picture.height());
            for y in 0..h {
                for x in 0..w {
                    if matte.get(x, y) && label_at(labels, x as u32, y as u32) == Some(colour) {
                        mask.set(x as u32, y as u32, true);
                    }
                }
            }
            if mask.is_empty() {
                return Err(ShapeError::EmptyLabel { colour });
            }
            // The picture's alpha inside this component and in the anti-aliased fringe
            // outside the matte; zero on other components' pixels.
            let field = |x: i64, y: i64| {
                if x < 0 || y < 0 || x >= w || y >= h {
                    0.0
                } else if mask.get(x, y) || !matte.get(x, y) {
                    alpha(x, y) as f32
                } else {
                    0.0
                }
            };
            let contours = trace_outer(picture.width(), picture.height(), field);
            let contours = non_empty(contours).map_err(|_| ShapeError::EmptyLabel { colour })?;
            Ok(Component {
                label: Some(colour),
                contours,
                matte: mask,
            })
        })
        .collect()
}

/// The distinct straight-RGB colours of a label image's opaque pixels, in order of first
/// appearance (row-major).
pub fn label_colours(labels: &Pixmap) -> Vec<[u8; 3]> {
    let mut out: Vec<[u8; 3]> = Vec::new();
    for y in 0..labels.height() {
        for x in 0..labels.width() {
            if let Some(c) = label_at(labels, x, y)
                && !out.contains(&c)
            {
                out.push(c);
            }
        }
    }
    out
}

/// The straight RGB of an opaque label pixel, `None` when it is transparent.
fn label_at(labels: &Pixmap, x: u32, y: u32) -> Option<[u8; 3]> {
    let [r, g, b, a] = labels.pixel(x, y);
    if a < MATTE_THRESHOLD {
        return None;
    }
    if a == 255 {
        return Some([r, g, b]);
    }
    let un = |c: u8| ((c as u32 * 255 + a as u32 / 2) / a as u32).min(255) as u8;
    Some([un(r), un(g), un(b)])
}

/// Every piece was a speck: an error, since the matte is not empty but has no outline.
fn non_empty(contours: Vec<Contour>) -> Result<Vec<Contour>, ShapeError> {
    if contours.is_empty() {
        Err(ShapeError::OnlySpecks {
            min_area: super::contour::MIN_PIECE_AREA,
        })
    } else {
        Ok(contours)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_label_image_makes_one_component_with_all_pieces() {
        let mut p = Pixmap::new(40, 20);
        p.fill_rect([2, 2, 12, 12], [9, 9, 9, 255]);
        p.fill_rect([20, 5, 24, 9], [9, 9, 9, 255]);
        let cs = extract_components(&p, None).unwrap();
        assert_eq!(cs.len(), 1);
        assert_eq!(cs[0].label, None);
        assert_eq!(cs[0].contours.len(), 2);
        assert!(cs[0].contours[0].area() > cs[0].contours[1].area());
        assert_eq!(cs[0].matte.count(), 116);
    }

    #[test]
    fn label_colours_split_the_matte() {
        let mut p = Pixmap::new(30, 20);
        p.fill_rect([2, 2, 22, 12], [50, 50, 50, 255]);
        let mut l = Pixmap::new(30, 20);
        l.fill_rect([0, 0, 12, 20], [255, 0, 0, 255]);
        l.fill_rect([12, 0, 30, 20], [0, 0, 255, 255]);
        let cs = extract_components(&p, Some(&l)).unwrap();
        assert_eq!(cs.len(), 2);
        assert_eq!(cs[0].label, Some([255, 0, 0]));
        assert_eq!(cs[1].label, Some([0, 0, 255]));
        assert_eq!(cs[0].matte.count(), 100);
        assert_eq!(cs[1].matte.count(), 100);
        // The shared edge runs halfway between the two components' pixel centres: x = 12.
        let right_of_red = cs[0].contours[0]
            .points()
            .iter()
            .map(|q| q.x)
            .fold(f32::MIN, f32::max);
        assert!((right_of_red - 12.0).abs() < 1e-5, "{right_of_red}");
    }

    #[test]
    fn a_single_opaque_pixel_is_a_speck_not_a_transparent_picture() {
        let mut p = Pixmap::new(5, 5);
        p.fill_rect([2, 2, 3, 3], [9, 9, 9, 255]);
        let err = extract_components(&p, None).unwrap_err();
        assert!(matches!(err, ShapeError::OnlySpecks { .. }), "{err}");
        assert!(!err.to_string().contains("transparent"), "{err}");
        let mut one = Pixmap::new(1, 1);
        one.fill_rect([0, 0, 1, 1], [9, 9, 9, 255]);
        assert!(matches!(
            extract_components(&one, None),
            Err(ShapeError::OnlySpecks { .. })
        ));
    }

    #[test]
    fn errors_name_the_problem() {
        let empty = Pixmap::new(8, 8);
        assert_eq!(
            extract_components(&empty, None),
            Err(ShapeError::EmptyMatte)
        );
        let mut p = Pixmap::new(8, 8);
        p.fill_rect([0, 0, 4, 8], [1, 1, 1, 255]);
        let small = Pixmap::new(4, 4);
        let err = extract_components(&p, Some(&small)).unwrap_err();
        assert!(matches!(err, ShapeError::LabelSizeMismatch { .. }));
        assert!(err.to_string().contains("4 x 4") && err.to_string().contains("8 x 8"));
        assert_eq!(
            extract_components(&p, Some(&Pixmap::new(8, 8))),
            Err(ShapeError::NoLabels)
        );
        let mut l = Pixmap::new(8, 8);
        l.fill_rect([0, 0, 4, 8], [255, 0, 0, 255]);
        l.fill_rect([4, 0, 8, 8], [0, 255, 0, 255]);
        let err = extract_components(&p, Some(&l)).unwrap_err();
        assert_eq!(
            err,
            ShapeError::EmptyLabel {
                colour: [0, 255, 0]
            }
        );
        assert!(err.to_string().contains("#00ff00"));
        let ie = err.into_input_error("pose.png".as_ref(), Some("labels.png".as_ref()));
        assert!(ie.to_string().starts_with("labels.png: "), "{ie}");
    }
}
