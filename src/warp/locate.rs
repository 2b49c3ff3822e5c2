//! Where points of the output lie in a warped source: the inverse of a moved grid.
//!
//! A one-pass in-between draws pose A's moved grid and samples pose B through it, so each of
//! A's moved vertices must be found in pose B's picture: the point of B's grid that B's own
//! warp at the same phase moves onto it. The warp is affine on each triangle of the grid,
//! so the point is found by walking: guess a triangle, invert its affine map, and move to the
//! triangle the answer falls in until it stays put. Started from a good guess (the answer at
//! a nearby phase) the walk ends in one or two steps.

use glam::{DVec2, Vec2};

use super::Grid;

/// Steps a walk takes at most; a grid folded over itself may never settle, and then the last
/// answer stands (it lies on the fold, where either side is as right).
const MAX_STEPS: usize = 8;

/// For each of `points` (output pixels), finds where in `grid`'s source picture the warp
/// that moves the grid's vertices to `moved` (row-major, output pixels, one per vertex)
/// puts it, writing the answer over `found`, which holds a first guess on entry (source
/// pixels). Points beyond the moved grid get the answer of the nearest border triangle's
/// affine map extended (outside the source's grid, where it is transparent). A guess that is
/// not finite, or a triangle that is flat, leaves the guess as it was. Allocates nothing.
///
/// Panics when `moved` does not have one position per vertex of `grid`, or `found` not one
/// guess per point (caller bugs).
pub fn locate_in_moved_grid(grid: &Grid, moved: &[Vec2], points: &[Vec2], found: &mut [Vec2]) {
    assert_eq!(moved.len(), grid.vertex_count(), "one position per vertex");
    assert_eq!(points.len(), found.len(), "one guess per point");
    for (point, guess) in points.iter().zip(found.iter_mut()) {
        if let Some(at) = walk(grid, moved, point.as_dvec2(), guess.as_dvec2()) {
            *guess = at.as_vec2();
        }
    }
}

/// One triangle of a grid cell: the cell's column and row, and which half (`upper`: the
/// corners (0, 0), (1, 0), (1, 1); else (0, 0), (1, 1), (0, 1)), the split the rasterizer
/// draws.
#[derive(Clone, Copy, PartialEq, Eq)]
struct Triangle {
    col: u32,
    row: u32,
    upper: bool,
}

/// The walk for one point from `guess`; `None` when it cannot start or hits a flat triangle.
fn walk(grid: &Grid, moved: &[Vec2], point: DVec2, guess: DVec2) -> Option<DVec2> {
    if !guess.is_finite() || !point.is_finite() {
        return None;
    }
    let mut at = guess;
    let mut triangle = triangle_at(grid, at);
    for _ in 0..MAX_STEPS {
        at = invert(grid, moved, triangle, point)?;
        let next = triangle_at(grid, at);
        if next == triangle {
            break;
        }
        triangle = next;
    }
    Some(at)
}

/// The triangle of `grid` whose (extended) affine map covers source point `at`: the cell
/// it lies in, clamped to the grid's border cells.
fn triangle_at(grid: &Grid, at: DVec2) -> Triangle {
    let local = (at - grid.min().as_dvec2()) / grid.cell_size().as_dvec2();
    let clamp = |v: f64, cells: u32| v.floor().clamp(0.0, (cells - 1) as f64);
    let (col, row) = (clamp(local.x, grid.cols()), clamp(local.y, grid.rows()));
    let (fx, fy) = (local.x - col, local.y - row);
    Triangle {
        col: col as u32,
        row: row as u32,
        upper: fx >= fy,
    }
}

/// The source point that `triangle`'s affine map moves onto `point`; `None` for a flat
/// (or non-finite) moved triangle.
fn invert(grid: &Grid, moved: &[Vec2], triangle: Triangle, point: DVec2) -> Option<DVec2> {
    let Triangle { col, row, upper } = triangle;
    let per_row = grid.vertices_per_row();
    let i00 = row as usize * per_row + col as usize;
    let (second, third) = if upper {
        ((1, 0, i00 + 1), (1, 1, i00 + per_row + 1))
    } else {
        ((1, 1, i00 + per_row + 1), (0, 1, i00 + per_row))
    };
    let m0 = moved[i00].as_dvec2();
    let (e1, e2) = (
        moved[second.2].as_dvec2() - m0,
        moved[third.2].as_dvec2() - m0,
    );
    let det = e1.perp_dot(e2);
    if !det.is_finite() || det.abs() < 1e-12 {
        return None;
    }
    let d = point - m0;
    let (alpha, beta) = (d.perp_dot(e2) / det, e1.perp_dot(d) / det);
    let rest = |c: u32, r: u32| grid.vertex(col + c, row + r).as_dvec2();
    let r0 = rest(0, 0);
    let r1 = rest(second.0, second.1) - r0;
    let r2 = rest(third.0, third.1) - r0;
    Some(r0 + r1 * alpha + r2 * beta)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        Grid::new(Vec2::new(10.0, 20.0), Vec2::new(110.0, 80.0), 10, 6).unwrap()
    }

    /// A smooth warp that is not affine: a swirl about a centre plus a shift.
    fn swirl(v: Vec2) -> Vec2 {
        let centre = Vec2::new(60.0, 50.0);
        let d = v - centre;
        let angle = 0.4 * (-d.length() / 60.0).exp();
        let (s, c) = angle.sin_cos();
        centre + Vec2::new(c * d.x - s * d.y, s * d.x + c * d.y) + Vec2::new(7.5, -3.0)
    }

    #[test]
    fn moved_vertices_are_found_back_at_their_rest_positions() {
        let grid = grid();
        let moved: Vec<Vec2> = grid.vertices().map(swirl).collect();
        // Guesses a few pixels off, as the answer at a nearby phase would be.
        let mut found: Vec<Vec2> = grid.vertices().map(|v| v + Vec2::new(4.0, -3.0)).collect();
        locate_in_moved_grid(&grid, &moved, &moved, &mut found);
        for (got, want) in found.iter().zip(grid.vertices()) {
            assert!((*got - want).length() < 1e-3, "{got} vs {want}");
        }
    }

    #[test]
    fn points_inside_a_triangle_come_back_by_its_affine_map() {
        let grid = grid();
        let moved: Vec<Vec2> = grid.vertices().map(swirl).collect();
        // Pick points at known barycentric positions of known triangles: their images are
        // exactly the moved triangle's same barycentric mix.
        let mut points = Vec::new();
        let mut want = Vec::new();
        for (col, row) in [(0, 0), (3, 2), (9, 5), (5, 4)] {
            let (a, b, c) = (
                grid.vertex(col, row),
                grid.vertex(col + 1, row),
                grid.vertex(col + 1, row + 1),
            );
            let mix = |p: Vec2, q: Vec2, r: Vec2| p * 0.5 + q * 0.3 + r * 0.2;
            want.push(mix(a, b, c));
            points.push(mix(swirl(a), swirl(b), swirl(c)));
        }
        let mut found = vec![grid.min() + grid.cell_size() * 5.0; points.len()];
        locate_in_moved_grid(&grid, &moved, &points, &mut found);
        for (got, want) in found.iter().zip(&want) {
            assert!((*got - *want).length() < 1e-3, "{got} vs {want}");
        }
    }

    #[test]
    fn a_point_beyond_the_grid_extends_the_border_triangle() {
        // A pure shift: the extension of any border triangle is the shift itself.
        let grid = grid();
        let shift = Vec2::new(-13.0, 4.5);
        let moved: Vec<Vec2> = grid.vertices().map(|v| v + shift).collect();
        let points = [Vec2::new(-40.0, 0.0), Vec2::new(300.0, 200.0)];
        let mut found = [Vec2::ZERO; 2];
        locate_in_moved_grid(&grid, &moved, &points, &mut found);
        for (got, point) in found.iter().zip(points) {
            assert!((*got - (point - shift)).length() < 1e-3, "{got}");
        }
    }

    #[test]
    fn flat_grids_and_wild_guesses_leave_the_guess() {
        let grid = grid();
        let flat = vec![Vec2::new(5.0, 5.0); grid.vertex_count()];
        let points = [Vec2::new(5.0, 5.0), Vec2::new(f32::NAN, 1.0)];
        let mut found = [Vec2::new(1.0, 2.0), Vec2::new(3.0, 4.0)];
        locate_in_moved_grid(&grid, &flat, &points, &mut found);
        assert_eq!(found, [Vec2::new(1.0, 2.0), Vec2::new(3.0, 4.0)]);
        let moved: Vec<Vec2> = grid.vertices().collect();
        let mut wild = [Vec2::new(f32::INFINITY, 0.0), Vec2::new(30.0, 30.0)];
        locate_in_moved_grid(&grid, &moved, &points, &mut wild);
        assert_eq!(wild[0].x, f32::INFINITY);
    }
}
