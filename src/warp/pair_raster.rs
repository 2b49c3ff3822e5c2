//! The scan conversion of a one-pass in-between: every cell of pose A's moved grid, two
//! triangles each, every pixel sampling pose A through the triangle's map into A's picture
//! and pose B through its map into B's, the two samplers handed span by span to a
//! [`PairSpans`] (which mixes them and lays the result over a canvas).

use std::ops::Range;

use glam::Vec2;

use super::fill::{
    SUB_BITS, SpanSampler, TexelMap, TriangleSpans, clamp_box, destination_box, outside_rows,
    prefetch_cell, prefetch_texels,
};
use super::pair_map::PoseB;
use super::source::{CellKind, WarpSource};

/// Where a pair rasterizer's spans go: a pixel rule over a band of a canvas.
pub(crate) trait PairSpans {
    /// Destination width in pixels and the rows it holds (nothing is drawn outside them).
    fn bounds(&self) -> (usize, Range<usize>);
    /// Fills pixels `x0..x1` of row `y` from the two samplers, in order.
    fn span(&mut self, y: usize, x0: usize, x1: usize, a: &mut SpanSampler, b: &mut SpanSampler);
    /// Hints that pixels `x0..x1` of rows `y0..y1` (already clipped) are drawn next.
    fn prefetch(&self, y0: usize, y1: usize, x0: usize, x1: usize);
}

/// The most texels of pose B one cell's prefetch asks for: a cell that B stretches over
/// more (a wild correspondence) is left to the sampling loop.
const MOST_PREFETCHED_B: f64 = 128.0 * 128.0;

/// Asks the cache for pose B's texels under the next cell (its clamp box `clamp_b`, in
/// 1/64 texels) and for the canvas pixels the next cell covers (its corners `next`).
#[inline(always)]
fn prefetch_next<W: PairSpans>(b: &WarpSource, clamp_b: [i32; 4], next: [Vec2; 4], out: &W) {
    let sub = (1 << SUB_BITS) as f64;
    let [x0, y0, x1, y1] = clamp_b.map(|v| v as f64 / sub);
    if (x1 - x0 + 2.0) * (y1 - y0 + 2.0) <= MOST_PREFETCHED_B {
        prefetch_texels(b, [x0, y0, x1, y1]);
    }
    let (w, rows) = out.bounds();
    if let Some([y0, y1, x0, x1]) = destination_box(w, &rows, next) {
        out.prefetch(y0, y1, x0, x1);
    }
}

/// Draws every cell of `a`'s grid that is not empty in both sources, its vertices at
/// `dst`, sampling `a` and `b`.
///
/// Always inlined, so that the AVX2 build compiles the scan conversion with the vector
/// kernel inlined into it.
#[inline(always)]
pub(crate) fn rasterize_pair<W: PairSpans>(
    a: &WarpSource,
    pose_b: PoseB,
    dst: &[Vec2],
    out: &mut W,
) {
    let grid = a.grid();
    let per_row = grid.vertices_per_row();
    let to_texel = a.origin.as_dvec2() + 0.5;
    let PoseB { source: b, map, at } = pose_b;
    let to_texel_b = b.origin.as_dvec2() + 0.5;
    let (w, rows) = out.bounds();
    for row in 0..grid.rows() {
        for col in 0..grid.cols() {
            let cell = (row * grid.cols() + col) as usize;
            let (clamp_b, kind_b) = map.b_cells[cell];
            if a.cells[cell] == CellKind::Empty && kind_b == CellKind::Empty {
                continue;
            }
            let i00 = row as usize * per_row + col as usize;
            if col + 1 < grid.cols() {
                prefetch_cell(a, col + 1, row);
                let next = [i00 + 1, i00 + 2, i00 + per_row + 1, i00 + per_row + 2];
                prefetch_next(b, map.b_cells[cell + 1].0, next.map(|i| dst[i]), out);
            }
            let corners = [i00, i00 + 1, i00 + per_row + 1, i00 + per_row];
            let to = corners.map(|i| dst[i].as_dvec2());
            if outside_rows(&to, &rows) {
                continue;
            }
            let from_a = [(0, 0), (1, 0), (1, 1), (0, 1)]
                .map(|(dc, dr)| grid.vertex(col + dc, row + dr).as_dvec2() - to_texel);
            let from_b = corners.map(|i| at[i].as_dvec2() - to_texel_b);
            let clamp_a = clamp_box(a.sample_box(col, row));
            for [i, j, k] in [[0, 1, 2], [0, 2, 3]] {
                let tri = [to[i], to[j], to[k]];
                let (Some(map_a), Some(map_b)) = (
                    TexelMap::new(&tri, &[from_a[i], from_a[j], from_a[k]]),
                    TexelMap::new(&tri, &[from_b[i], from_b[j], from_b[k]]),
                ) else {
                    continue;
                };
                for (y, x0, x1) in TriangleSpans::new(tri, w, &rows) {
                    let mut sa = map_a.sampler(&a.texels, a.stride, clamp_a, x0, y);
                    let mut sb = map_b.sampler(&b.texels, b.stride, clamp_b, x0, y);
                    out.span(y, x0, x1, &mut sa, &mut sb);
                }
            }
        }
    }
}
