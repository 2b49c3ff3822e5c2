//! What of pose B a one-pass in-between's mesh does not reach.
//!
//! [`warp_pair`](super::warp_pair) draws pose A's grid moved to the phase, sampling pose B
//! where A's vertices lie in B's picture. Pose B's content that no cell of A's moved grid
//! covers (a bar only B has, beyond A's grid) would be missing at every phase short of 1
//! and pop in at 1, where B's own warp is drawn. [`UncoveredB`] is that content, found once
//! per layer over the phases the layer is drawn at, and drawn through B's own grid moved
//! to the phase, faded in with it as one-pose content is
//! ([`PairBlend`]: the morph's or the dissolve's rule where pose A is far outside), so the
//! in-between arrives at pose B without a jump.

use glam::Vec2;

use super::pair::warp_b_only;
use super::pair_map::PairMap;
use super::source::{CellKind, WarpSource};
use super::{Grid, PairBlend};
use crate::raster::RowsMut;

/// The texels of one pose-B source (a picture or its shape field) that pose A's moved grid
/// does not cover at some phase, grown by a texel so the two draws meet without a seam,
/// ready to draw through pose B's grid. Built once per layer.
#[derive(Clone, Debug)]
pub struct UncoveredB {
    /// Pose B's source with every covered texel transparent.
    source: WarpSource,
    /// `source` drawn where it is: the clamp boxes of its own cells.
    map: PairMap,
    /// Pose B's grid vertices at rest (picture pixels).
    rest: Vec<Vec2>,
}

impl UncoveredB {
    /// The part of `b` that some cell of `a_grid` leaves uncovered at one of `phases`, when
    /// A's vertex `j` lies at `positions[j]` in B's picture (picture pixels) for every
    /// `positions` of `phases` (as for [`PairMap::new`]); `None` when every visible texel
    /// of `b` is covered at every phase.
    ///
    /// Panics when a `positions` does not have one position per vertex of `a_grid` (a
    /// caller bug).
    pub fn new<'p>(
        a_grid: &Grid,
        b: &WarpSource,
        phases: impl IntoIterator<Item = &'p [Vec2]>,
    ) -> Option<UncoveredB> {
        let (w, h) = (b.stride, b.rows);
        let mut always = vec![true; w * h];
        let mut now = vec![false; w * h];
        let mut sampled = false;
        for positions in phases {
            assert_eq!(
                positions.len(),
                a_grid.vertex_count(),
                "one pose-B position per grid vertex"
            );
            now.fill(false);
            cover_cells(a_grid, positions, b.origin, (w, h), &mut now);
            for (all, covered) in always.iter_mut().zip(&now) {
                *all &= *covered;
            }
            sampled = true;
        }
        let uncovered: Vec<bool> = always.iter().map(|c| !*c || !sampled).collect();
        let source = b.masked(&grown(&uncovered, (w, h)));
        if source.cells.iter().all(|k| *k == CellKind::Empty) {
            return None;
        }
        let rest: Vec<Vec2> = b.grid().vertices().collect();
        let map = PairMap::new(&source, &source, [&rest[..]]);
        Some(UncoveredB { source, map, rest })
    }

    /// Draws the uncovered content "over" a band of a frame, pose B's grid vertices moved
    /// to `dst_vertices` (row-major, output pixels), the phase and rule in `blend` (the
    /// same as the in-between's pass). Allocates nothing.
    ///
    /// Panics when `dst_vertices` does not have one position per vertex of pose B's grid
    /// (a caller bug).
    pub fn draw(&self, dst_vertices: &[Vec2], blend: PairBlend, into: RowsMut) {
        assert_eq!(
            dst_vertices.len(),
            self.rest.len(),
            "one destination per vertex of pose B's grid"
        );
        warp_b_only(
            &self.source,
            &self.map,
            &self.rest,
            dst_vertices,
            blend,
            into,
        );
    }

    /// How many texels of the source are drawn (not transparent).
    #[cfg(test)]
    fn visible_texels(&self) -> usize {
        self.source.texels.iter().filter(|t| **t >> 24 != 0).count()
    }
}

/// Marks in `covered` (one flag per texel of a `size` texture whose texel (0, 0) has its
/// top-left corner at `origin`, picture pixels) every texel whose centre lies in a cell of
/// `grid` with its vertices at `positions`. Cells with a vertex that is not finite cover
/// nothing.
fn cover_cells(
    grid: &Grid,
    positions: &[Vec2],
    origin: Vec2,
    size: (usize, usize),
    covered: &mut [bool],
) {
    let per_row = grid.vertices_per_row();
    // Texel i's centre is at sample coordinate i.
    let to_texel = |p: Vec2| p - origin - Vec2::splat(0.5);
    for row in 0..grid.rows() as usize {
        for col in 0..grid.cols() as usize {
            let i00 = row * per_row + col;
            let quad = [i00, i00 + 1, i00 + per_row + 1, i00 + per_row].map(|i| positions[i]);
            if !quad.iter().all(|p| p.is_finite()) {
                continue;
            }
            let quad = quad.map(to_texel);
            for [i, j, k] in [[0, 1, 2], [0, 2, 3]] {
                cover_triangle([quad[i], quad[j], quad[k]], size, covered);
            }
        }
    }
}

/// Marks the texel centres (sample coordinates) inside triangle `t`, edges included, of
/// either orientation.
fn cover_triangle(t: [Vec2; 3], (w, h): (usize, usize), covered: &mut [bool]) {
    let lo = t[0].min(t[1]).min(t[2]).ceil().max(Vec2::ZERO);
    let hi = t[0].max(t[1]).max(t[2]).floor();
    let (x1, y1) = (hi.x.min(w as f32 - 1.0), hi.y.min(h as f32 - 1.0));
    if lo.x > x1 || lo.y > y1 {
        return;
    }
    let edge = |a: Vec2, b: Vec2, p: Vec2| (b - a).perp_dot(p - a);
    let area = edge(t[0], t[1], t[2]);
    if area == 0.0 {
        return;
    }
    // A little slack so a texel centre on a shared edge counts for both cells.
    let slack = -1e-4 * area.abs();
    for y in lo.y as usize..=y1 as usize {
        for x in lo.x as usize..=x1 as usize {
            let p = Vec2::new(x as f32, y as f32);
            let inside = [(0, 1, 2), (1, 2, 0), (2, 0, 1)]
                .iter()
                .all(|&(i, j, _)| edge(t[i], t[j], p) * area.signum() >= slack);
            if inside {
                covered[y * w + x] = true;
            }
        }
    }
}

/// `set` grown by one texel (its 8-neighbours) within a `size` texture.
fn grown(set: &[bool], (w, h): (usize, usize)) -> Vec<bool> {
    let mut out = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            if !set[y * w + x] {
                continue;
            }
            for ny in y.saturating_sub(1)..(y + 2).min(h) {
                for nx in x.saturating_sub(1)..(x + 2).min(w) {
                    out[ny * w + nx] = true;
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::warp::Edges;
    use crate::warp::blend::tests::{disc, full_grid};

    #[test]
    fn what_a_grid_covers_at_every_phase_is_left_out_and_the_rest_kept() {
        // Pose B: two discs; A's grid covers the left half of B's picture at one phase and
        // the left three quarters at another, so only the right disc stays uncovered.
        let (w, h) = (80, 40);
        let mut b = disc(w, h, Vec2::new(20.0, 20.0), 8.0, [200, 30, 30]);
        let right = disc(w, h, Vec2::new(62.0, 20.0), 8.0, [30, 30, 200]);
        for (px, q) in b
            .data_mut()
            .chunks_exact_mut(4)
            .zip(right.data().chunks_exact(4))
        {
            if q[3] > px[3] {
                px.copy_from_slice(q);
            }
        }
        let source = WarpSource::new(&b, full_grid(&b, 4), Edges::Transparent);
        let a_grid = Grid::new(Vec2::ZERO, Vec2::new(40.0, 40.0), 4, 4).unwrap();
        let half: Vec<Vec2> = a_grid.vertices().collect();
        let wider: Vec<Vec2> = half.iter().map(|v| *v * Vec2::new(1.5, 1.0)).collect();
        let uncovered = UncoveredB::new(&a_grid, &source, [&half[..], &wider[..]]).unwrap();
        let disc_texels = |cx: f32| {
            let p = &b;
            (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .filter(|&(x, y)| ((x as f32 + 0.5 - cx).abs() < 12.0) && p.alpha(x, y) > 0)
                .count()
        };
        assert_eq!(uncovered.visible_texels(), disc_texels(62.0));
        // Covered at every phase: nothing to draw.
        assert!(UncoveredB::new(&a_grid, &source, [&wider[..]]).is_some());
        let all: Vec<Vec2> = half.iter().map(|v| *v * Vec2::new(2.0, 1.0)).collect();
        assert!(UncoveredB::new(&a_grid, &source, [&all[..]]).is_none());
    }
}
