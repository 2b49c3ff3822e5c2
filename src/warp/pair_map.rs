//! What a one-pass in-between needs to know of pose B beside its picture: where pose A's
//! grid vertices lie in B's picture this frame ([`PoseB`]) and, worked out once per layer,
//! what B's texels allow under each of A's cells over the phases ([`PairMap`]).

use glam::{DVec2, Vec2};

use super::Grid;
use super::fill::clamp_box;
use super::source::{CELL_SLACK, CellKind, WarpSource};

/// What one pose-B source's texels allow under each cell of pose A's grid, over every phase
/// a layer is drawn at: the clamp box in B (1/64 texels) that holds all of the cell's B
/// samples, and whether B is empty or opaque there. Sources cut by the same grid share
/// their texel layout but not their cell shortcuts, so a picture and its shape field each
/// have one. Built once per layer.
#[derive(Clone, Debug, PartialEq)]
pub struct PairMap {
    /// Pose A's grid, the mesh drawn.
    pub(super) a_grid: Grid,
    /// [`WarpSource::id`] of the pose-B source this map was built for.
    pub(super) b_id: u64,
    /// Per A cell: the clamp box in B (1/64 texels) and what B's texels there allow.
    pub(super) b_cells: Vec<([i32; 4], CellKind)>,
}

impl PairMap {
    /// The map drawing `b` through `a`'s grid when A's vertex `j` lies at `positions[j]` in
    /// B's picture (picture pixels), for every `positions` of `phases` (the phases a layer
    /// is drawn at, sampled finely enough that a frame's positions stay within a cell's
    /// slack of them).
    ///
    /// Panics when a `positions` does not have one position per vertex of `a`'s grid (a
    /// caller bug).
    pub fn new<'p>(
        a: &WarpSource,
        b: &WarpSource,
        phases: impl IntoIterator<Item = &'p [Vec2]>,
    ) -> PairMap {
        let grid = *a.grid();
        let cells = (grid.cols() * grid.rows()) as usize;
        let per_row = grid.vertices_per_row();
        let to_texel = b.origin.as_dvec2() + 0.5;
        let mut bounds = vec![(DVec2::INFINITY, DVec2::NEG_INFINITY); cells];
        for positions in phases {
            assert_eq!(
                positions.len(),
                grid.vertex_count(),
                "one pose-B position per grid vertex"
            );
            for row in 0..grid.rows() as usize {
                for col in 0..grid.cols() as usize {
                    let i00 = row * per_row + col;
                    let (lo, hi) = &mut bounds[row * grid.cols() as usize + col];
                    for j in [i00, i00 + 1, i00 + per_row, i00 + per_row + 1] {
                        let texel = positions[j].as_dvec2() - to_texel;
                        *lo = lo.min(texel);
                        *hi = hi.max(texel);
                    }
                }
            }
        }
        let max = DVec2::new(
            (b.stride - 1) as f64 - 1.0 / 64.0,
            (b.rows - 1) as f64 - 1.0 / 64.0,
        );
        let b_cells = bounds
            .into_iter()
            .map(|(lo, hi)| {
                // Clamped into the texture on both sides (a cell may map outside B's
                // picture, where B is transparent); NaN becomes 0 through `as`.
                let lo = (lo - CELL_SLACK).clamp(DVec2::ZERO, max);
                let hi = (hi + CELL_SLACK).clamp(DVec2::ZERO, max);
                let sample_box = [lo.x, lo.y, hi.x.max(lo.x), hi.y.max(lo.y)];
                let sample_box = if sample_box.iter().all(|v| v.is_finite()) {
                    sample_box
                } else {
                    [0.0, 0.0, max.x, max.y]
                };
                (clamp_box(sample_box), b.classify_box(sample_box))
            })
            .collect();
        PairMap {
            a_grid: grid,
            b_id: b.id(),
            b_cells,
        }
    }
}

/// Pose B as a one-pass in-between samples it this frame.
#[derive(Clone, Copy, Debug)]
pub struct PoseB<'a> {
    /// Pose B's picture or shape field.
    pub source: &'a WarpSource,
    /// What `source`'s texels allow under each cell of pose A's grid.
    pub map: &'a PairMap,
    /// Where each of pose A's grid vertices lies in pose B's picture this frame (picture
    /// pixels, row-major as the grid numbers them).
    pub at: &'a [Vec2],
}
