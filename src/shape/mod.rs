//! Shape stage: from a picture (and an optional label image) to mattes, sub-pixel outer
//! contours, moving components and anchor points.
//!
//! In: premultiplied [`Pixmap`](crate::raster::Pixmap)s handed over by the caller (this
//! stage never opens files). Out: [`Component`]s, each with its pixels ([`Matte`]) and the
//! outer [`Contour`] of every piece, and [`Anchor`]s sampled along them for the
//! correspondence stage.
//!
//! - The matte is alpha >= 128; regions are 8-connected (see [`Matte::regions`]).
//! - Contours come from marching squares on alpha at the iso-level 127.5 with linear
//!   interpolation along cell edges, so anti-aliased outlines are placed to a fraction of a
//!   pixel. Outer contours only (holes are ignored), clockwise on screen, specks dropped.
//! - Errors are [`ShapeError`]s; [`ShapeError::into_input_error`] names the file to fix.
//!
//! Typical use:
//! ```
//! # use inbetween::raster::Pixmap;
//! # use inbetween::shape::{extract_components, component_anchors, AnchorSpacing};
//! # let mut picture = Pixmap::new(32, 32);
//! # for y in 4..28 { for x in 8..24 { picture.data_mut()[(y * 32 + x) * 4 + 3] = 255; } }
//! let components = extract_components(&picture, None)?;
//! let anchors = component_anchors(&components[0], AnchorSpacing::Pixels(4.0), 0)?;
//! assert!(anchors.len() >= 8);
//! # Ok::<(), inbetween::shape::ShapeError>(())
//! ```

mod anchor;
mod component;
mod contour;
mod error;
mod field;
mod fill;
mod matte;

pub use anchor::{
    Anchor, AnchorSpacing, MAX_ANCHORS, MIN_ANCHORS, budget_spacing, component_anchors,
    sample_contour,
};
pub use component::{Component, extract_components, label_colours};
pub use contour::{ArcWalker, Contour, ISO_LEVEL, MAX_PIECES, MIN_PIECE_AREA, outer_contours};
pub use error::ShapeError;
pub use field::{ShapeField, shape_field};
pub use fill::fill_polygons;
pub use matte::{MATTE_THRESHOLD, Matte, Regions};
