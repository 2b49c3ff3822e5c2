//! The warp stage: moves each layer's source picture to its pose of the frame and
//! composites the layers. It never sees a thread or a clock: every function here is a pure
//! computation over caller-owned buffers, called alike by offline rendering and by the
//! runtime's producer, and the per-frame calls allocate nothing.
//!
//! What flows in: a layer's source [`Pixmap`](crate::raster::Pixmap), its [`Grid`], and
//! the displacement of the layer's contour points for this frame. What flows out: pixels
//! in a caller-owned canvas. Per layer, once: [`Grid::over_alpha`], [`BloessWeights::build`]
//! and [`WarpSource::new`]. Per frame: [`BloessWeights::apply`] gives every vertex's
//! displacement; the caller adds it to the vertex's source position and applies its view
//! transform; [`warp`] draws the cells.
//!
//! - [`Grid`]: the cell lattice over a layer's picture (default at most 50 x 50, cells of at
//!   least [`Grid::MIN_CELL_PX`]).
//! - [`BloessWeights`]: contour-point displacements to grid-vertex displacements, one short
//!   dot product per vertex (DESIGN 4.5).
//! - [`WarpSource`]: a layer's pixels prepared for sampling, with empty and opaque cells
//!   marked so the rasterizer skips or copies them.
//! - [`warp`] / [`warp_affine`]: scan conversion of the moved cells (two triangles each,
//!   top-left fill rule, inverse-mapped bilinear sampling in fixed point), "over" a canvas
//!   ([`Blend`]).
//! - [`warp_pair`]: an in-between in one pass: pose A's moved grid samples both poses
//!   (pose B where [`locate_in_moved_grid`] finds A's vertices in it, within a
//!   [`PairMap`]) and mixes them per pixel ([`PairBlend`]: a [`Morph`]
//!   of shape fields, or a cross-dissolve) before laying the result over the canvas.
//! - [`UncoveredB`]: what of pose B that mesh leaves uncovered at some phase, drawn through
//!   B's own moved grid and faded in with the phase, so nothing of B is clipped before
//!   phase 1 or pops in at it.
//! - [`composite_over`]: a layer buffer over a canvas.

mod blend;
mod bloess;
mod fill;
mod grid;
mod locate;
mod mix;
mod morph;
mod pair;
mod pair_map;
mod pair_raster;
mod shape_code;
#[cfg(target_arch = "x86_64")]
mod simd;
#[cfg(target_arch = "x86_64")]
mod simd512;
#[cfg(target_arch = "x86_64")]
mod simd512_pair;
#[cfg(target_arch = "x86_64")]
mod simd_morph;
mod source;
mod texel;
mod uncovered;

pub use blend::{Blend, composite_over, warp, warp_affine};
pub use bloess::{BloessParams, BloessWeights};
pub use grid::Grid;
pub use locate::locate_in_moved_grid;
pub use morph::{MORPH_MIX_BAND, MORPH_SWITCH_SPAN, Morph};
pub use pair::{PairBlend, warp_pair};
pub use pair_map::{PairMap, PoseB};
pub use shape_code::SHAPE_FIELD_RANGE;
pub use source::{Edges, WarpSource};
pub use uncovered::UncoveredB;
