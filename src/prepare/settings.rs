//! The knobs of preparation ([`PrepareSettings`]): grid size, anchor spacing, smoothing,
//! BLOESS localisation, blend and found parts; the defaults are what scenes get.

use crate::parts::PartSettings;
use crate::render::Blend;
use crate::warp::{BloessParams, Grid};

/// Default [`PrepareSettings::colour_tolerance`]: chosen by leave-one-sequence-out over the
/// five shared walk cycles among 64, 112, 160 and 208 (the tolerances that still switch
/// colours that differ a lot; 255 would mix everything), by mean PSNR of the in-between at
/// phase 0.5 (the outline, and so IoU, does not depend on it): every fold chose 208.
pub const DEFAULT_COLOUR_TOLERANCE: f32 = 208.0;

/// Knobs of preparation; the defaults are what scenes get.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrepareSettings {
    /// Cells per side of each layer's warp grid, at most.
    pub grid_cells: u32,
    /// The smallest side of a grid cell in picture pixels: a small picture gets fewer
    /// cells ([`Grid::MIN_CELL_PX`]).
    pub min_cell_px: f32,
    /// Arc-length spacing of anchor points along contours, in picture pixels.
    pub anchor_spacing: f32,
    /// Radius, in pixels of contour, of the median filter applied to correspondence
    /// displacements before the warp (0 turns it off).
    pub displacement_smoothing: f32,
    /// BLOESS localisation.
    pub bloess: BloessParams,
    /// How the two poses are blended.
    pub blend: Blend,
    /// [`crate::warp::Morph::colour_tolerance`]: colours of the two warps closer than this
    /// are mixed, farther ones switched.
    pub colour_tolerance: f32,
    /// Split characters without label images (and without a skeleton, whose attachments
    /// name scene components) into the moving parts [`crate::parts`] finds; `None` warps
    /// each such character as one piece.
    pub parts: Option<PartSettings>,
    /// Cut characters without label images or a skeleton into the bones of the rig
    /// [`crate::rig`] reads from their two drawings, each on its found bone (before
    /// `parts`; a figure without a rig falls back with one log line).
    pub rig: bool,
}

impl Default for PrepareSettings {
    fn default() -> Self {
        PrepareSettings {
            grid_cells: Grid::DEFAULT_CELLS,
            min_cell_px: Grid::MIN_CELL_PX,
            anchor_spacing: 2.0,
            displacement_smoothing: 24.0,
            bloess: BloessParams::default(),
            blend: Blend::Morph,
            colour_tolerance: DEFAULT_COLOUR_TOLERANCE,
            parts: None,
            rig: false,
        }
    }
}
