//! One side of a layer (pose A or pose B): its pixels, shape field, BLOESS weights and
//! contour points, ready to warp. Its own module because the layer, its vertex paths and
//! its pose-B samples all read it, and none of them should need the others to name it.

use glam::Vec2;

use crate::raster::Pixmap;
use crate::shape;
use crate::warp::{BloessWeights, Edges, Grid, WarpSource};

/// One side (pose A or pose B) of a layer, ready to warp.
#[derive(Clone, Debug)]
pub struct PoseSide {
    /// The layer's pixels in this pose with their grid over the opaque area, ready to warp.
    pub source: WarpSource,
    /// The same pixels as a shape field (signed distance to the outline, colours spread
    /// outward) on the same grid, for [`Blend::Morph`](super::Blend::Morph).
    pub field: WarpSource,
    /// BLOESS coefficients from contour points to grid vertices.
    pub weights: BloessWeights,
    /// Contour points of this pose (picture coordinates), where correspondences sit.
    pub points: Vec<Vec2>,
    /// Where this pose's picture origin sits in actor coordinates (pose A's picture frame).
    pub origin: Vec2,
}

impl PoseSide {
    /// The side of a layer whose pixels in this pose are `texture` (picture coordinates),
    /// cut by `grid`: its warp source and its shape field on that grid.
    pub fn new(
        texture: &Pixmap,
        grid: Grid,
        weights: BloessWeights,
        points: Vec<Vec2>,
        origin: Vec2,
    ) -> Self {
        let field = shape::shape_field(texture);
        let size = (field.width, field.height);
        PoseSide {
            source: WarpSource::new(texture, grid, Edges::Transparent),
            field: WarpSource::shape_field(size, &field.colour, &field.distance, grid),
            weights,
            points,
            origin,
        }
    }
}
