use glam::Vec2;

use super::component::Component;
use super::contour::Contour;
use super::error::ShapeError;

/// The fewest anchors a component may have: fewer cannot describe a deformation (the
/// affine part of the regression alone has 6 unknowns) or be aligned reliably.
pub const MIN_ANCHORS: usize = 8;

/// The most anchors a picture gets (about: each piece rounds its share): the alignment,
/// the regression and the grid weights cost grows with the count (the alignment with its
/// square per piece). Outlines longer than this many spacings are sampled more coarsely
/// ([`budget_spacing`]); the shared sprites and shipped scenes stay far below it.
pub const MAX_ANCHORS: usize = 2048;

/// The arc-length spacing in pixels for anchors on one picture's `components`: `spacing`
/// where that gives at most [`MAX_ANCHORS`] over all their outlines, else the coarser
/// spacing that gives [`MAX_ANCHORS`].
pub fn budget_spacing(components: &[Component], spacing: f32) -> f32 {
    let total: f32 = components
        .iter()
        .flat_map(|c| &c.contours)
        .map(Contour::perimeter)
        .sum();
    spacing.max(total / MAX_ANCHORS as f32)
}

/// How densely anchors are sampled along a contour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AnchorSpacing {
    /// About one anchor every this many pixels of arc length.
    Pixels(f32),
    /// About this many anchors over the whole component (shared among its pieces in
    /// proportion to their perimeters).
    Count(usize),
}

/// A point on a contour where a correspondence is made, with its local frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Anchor {
    /// Position in picture coordinates (pixels, x right, y down).
    pub position: Vec2,
    /// Unit tangent along the contour's direction of travel.
    pub tangent: Vec2,
    /// Unit outward normal, `(tangent.y, -tangent.x)` for clockwise outer contours.
    pub normal: Vec2,
    /// Which piece (index into [`Component::contours`]) the anchor lies on.
    pub piece: usize,
    /// Arc length from the piece's first vertex, in pixels.
    pub arc: f32,
}

/// Anchors at uniform arc length along one closed contour, `n` of them.
///
/// The tangent is the chord between the points 2 px before and after, which averages out
/// the pixel-scale wobble of a traced outline without rounding off real corners much.
pub fn sample_contour(contour: &Contour, n: usize, piece: usize) -> Vec<Anchor> {
    let walker = contour.arc_walker();
    let length = walker.length();
    if n == 0 || length <= 0.0 {
        return Vec::new();
    }
    let step = length / n as f32;
    let h = step.min(2.0);
    (0..n)
        .map(|i| {
            let arc = i as f32 * step;
            let tangent =
                (walker.point_at(arc + h) - walker.point_at(arc - h)).normalize_or(Vec2::X);
            Anchor {
                position: walker.point_at(arc),
                tangent,
                normal: Vec2::new(tangent.y, -tangent.x),
                piece,
                arc,
            }
        })
        .collect()
}

/// Anchors over every piece of a component, piece by piece (largest first), each piece in
/// contour order.
///
/// `index` is the component's position among its picture's components, for the error
/// message. Fails with [`ShapeError::TooFewAnchors`] when fewer than [`MIN_ANCHORS`] result.
pub fn component_anchors(
    component: &Component,
    spacing: AnchorSpacing,
    index: usize,
) -> Result<Vec<Anchor>, ShapeError> {
    let total: f32 = component.contours.iter().map(Contour::perimeter).sum();
    let step = match spacing {
        AnchorSpacing::Pixels(px) => px,
        AnchorSpacing::Count(n) => total / n.max(1) as f32,
    };
    let mut anchors = Vec::new();
    if step.is_finite() && step > 0.0 {
        for (piece, c) in component.contours.iter().enumerate() {
            let n = (c.perimeter() / step).round() as usize;
            // A piece too short for three anchors has no shape to follow.
            if n >= 3 {
                anchors.extend(sample_contour(c, n, piece));
            }
        }
    }
    if anchors.len() < MIN_ANCHORS {
        return Err(ShapeError::TooFewAnchors {
            component: index,
            got: anchors.len(),
            needed: MIN_ANCHORS,
        });
    }
    Ok(anchors)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::Matte;

    fn circle(c: Vec2, r: f32, n: usize) -> Contour {
        Contour::new(
            (0..n)
                .map(|i| {
                    let t = i as f32 / n as f32 * std::f32::consts::TAU;
                    c + r * Vec2::new(t.cos(), t.sin())
                })
                .collect(),
        )
    }

    #[test]
    fn circle_anchors_have_outward_normals_and_even_spacing() {
        let c = circle(Vec2::new(50.0, 40.0), 20.0, 400);
        let a = sample_contour(&c, 32, 0);
        assert_eq!(a.len(), 32);
        for (i, an) in a.iter().enumerate() {
            let radial = (an.position - Vec2::new(50.0, 40.0)).normalize();
            assert!(an.normal.dot(radial) > 0.999, "anchor {i}");
            assert!(an.tangent.dot(an.normal).abs() < 1e-5);
            let next = a[(i + 1) % a.len()].position;
            let chord = 2.0 * 20.0 * (std::f32::consts::PI / 32.0).sin();
            assert!((an.position.distance(next) - chord).abs() < 0.01);
        }
    }

    #[test]
    fn spacing_and_count_spread_over_pieces() {
        let comp = Component {
            label: None,
            contours: vec![
                circle(Vec2::new(30.0, 30.0), 20.0, 300),
                circle(Vec2::new(90.0, 30.0), 10.0, 300),
            ],
            matte: Matte::new(1, 1),
        };
        let a = component_anchors(&comp, AnchorSpacing::Count(60), 0).unwrap();
        assert_eq!(a.iter().filter(|x| x.piece == 0).count(), 40);
        assert_eq!(a.iter().filter(|x| x.piece == 1).count(), 20);
        let b = component_anchors(&comp, AnchorSpacing::Pixels(5.0), 0).unwrap();
        assert_eq!(b.len(), 25 + 13);
        let err = component_anchors(&comp, AnchorSpacing::Pixels(40.0), 3).unwrap_err();
        assert_eq!(
            err,
            ShapeError::TooFewAnchors {
                component: 3,
                got: 3,
                needed: MIN_ANCHORS
            }
        );
        assert!(component_anchors(&comp, AnchorSpacing::Pixels(f32::NAN), 0).is_err());
    }
}
