//! Where each warp-grid vertex of one side of a layer is at phase s, precomputed.
//!
//! A layer's contour points follow [`PointPaths`], piecewise linear in s, and BLOESS moves
//! the grid vertices by a fixed linear map of the points' displacements. A vertex's
//! position is therefore piecewise linear in s too, with the same knots: evaluating the
//! sparse BLOESS product once per knot when the layer is prepared leaves each frame a lerp
//! between two vertex arrays instead of a dot product per vertex. The result is the same
//! as moving the points and applying the weights every frame, up to f32 rounding.

use glam::Vec2;

use super::paths::{PointPaths, segment};
use super::pose_side::PoseSide;

/// Every grid vertex of one pose side, in actor coordinates, at each knot of the layer's
/// [`PointPaths`].
#[derive(Clone, Debug, PartialEq)]
pub struct VertexPaths {
    count: usize,
    /// The knot phases of the point paths these were built from.
    phases: Vec<f32>,
    /// `knots[k * count + j]`: vertex j at `phases[k]`.
    knots: Vec<Vec2>,
}

impl VertexPaths {
    /// Moves `side`'s grid so that its contour points land on `paths` at every knot.
    ///
    /// Panics when `paths` has another number of points than `side` (a preparation bug,
    /// not bad input).
    pub fn new(paths: &PointPaths, side: &PoseSide) -> Self {
        let grid = side.source.grid();
        let count = grid.vertex_count();
        let phases = paths.phases().to_vec();
        let mut knots = Vec::with_capacity(count * phases.len());
        let mut point_disp = Vec::with_capacity(side.points.len());
        let mut vertex_disp = vec![Vec2::ZERO; count];
        for k in 0..phases.len() {
            point_disp.clear();
            point_disp.extend(
                side.points
                    .iter()
                    .zip(paths.knot(k))
                    .map(|(point, target)| *target - side.origin - *point),
            );
            side.weights.apply(&point_disp, &mut vertex_disp);
            knots.extend(
                grid.vertices()
                    .zip(&vertex_disp)
                    .map(|(v, d)| side.origin + v + *d),
            );
        }
        VertexPaths {
            count,
            phases,
            knots,
        }
    }

    /// Every vertex at phase `s` (the same segments and extension outside `[0, 1]` as
    /// [`PointPaths::at`]) passed through `to_out` (actor coordinates to output pixels),
    /// written over `out`; no allocation once `out` has the capacity.
    pub fn at(&self, s: f32, to_out: impl Fn(Vec2) -> Vec2, out: &mut Vec<Vec2>) {
        let (k, t) = segment(&self.phases, s);
        let from = &self.knots[k * self.count..(k + 1) * self.count];
        let to = &self.knots[(k + 1) * self.count..(k + 2) * self.count];
        out.clear();
        out.extend(from.iter().zip(to).map(|(a, b)| to_out(*a + (*b - *a) * t)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::Pixmap;
    use crate::warp::{BloessParams, BloessWeights, Grid};

    /// Points on an ellipse inside a 120 x 90 picture, like a traced contour.
    fn contour(n: usize, centre: Vec2, radii: Vec2) -> Vec<Vec2> {
        (0..n)
            .map(|i| {
                let t = i as f32 / n as f32 * std::f32::consts::TAU;
                centre + radii * Vec2::new(t.cos(), t.sin())
            })
            .collect()
    }

    /// A side with real BLOESS weights over a 20 x 15 grid, its picture at `origin`.
    fn side(points: Vec<Vec2>, origin: Vec2) -> PoseSide {
        let picture = Pixmap::new(120, 90);
        let grid = Grid::new(Vec2::ZERO, Vec2::new(120.0, 90.0), 20, 15).unwrap();
        let weights = BloessWeights::build(&grid, &points, &BloessParams::default());
        PoseSide::new(&picture, grid, weights, points, origin)
    }

    /// What the renderer computed every frame before the vertices were precomputed: the
    /// points at `s`, their displacements through the weights, added to the grid.
    fn moved_every_frame(paths: &PointPaths, side: &PoseSide, s: f32) -> Vec<Vec2> {
        let mut targets = Vec::new();
        paths.at(s, &mut targets);
        let disp: Vec<Vec2> = side
            .points
            .iter()
            .zip(&targets)
            .map(|(p, t)| *t - side.origin - *p)
            .collect();
        let mut vertex_disp = vec![Vec2::ZERO; side.source.grid().vertex_count()];
        side.weights.apply(&disp, &mut vertex_disp);
        side.source
            .grid()
            .vertices()
            .zip(&vertex_disp)
            .map(|(v, d)| side.origin + v + *d)
            .collect()
    }

    fn assert_same_as_every_frame(paths: &PointPaths, side: &PoseSide, phases: &[f32]) {
        let vertex_paths = VertexPaths::new(paths, side);
        let mut out = Vec::new();
        for &s in phases {
            vertex_paths.at(s, |p| p, &mut out);
            let expected = moved_every_frame(paths, side, s);
            assert_eq!(out.len(), expected.len());
            let worst = out
                .iter()
                .zip(&expected)
                .map(|(a, b)| a.distance(*b))
                .fold(0.0f32, f32::max);
            assert!(worst < 1e-3, "s = {s}: {worst} px off");
        }
    }

    /// Phases before, between, exactly at and after the knots of `knot_phases`.
    fn probe_phases(knot_phases: &[f32]) -> Vec<f32> {
        let mut phases = vec![-0.75, -0.1, 1.1, 1.8];
        phases.extend_from_slice(knot_phases);
        phases.extend((1..40).map(|i| i as f32 / 40.0));
        phases
    }

    #[test]
    fn direct_paths_move_the_vertices_as_the_weights_did() {
        let a = contour(60, Vec2::new(60.0, 45.0), Vec2::new(40.0, 30.0));
        // Pose B is squashed and stands 10 px to the right of A in actor coordinates.
        let b_picture = contour(60, Vec2::new(58.0, 50.0), Vec2::new(44.0, 24.0));
        let origin_b = Vec2::new(10.0, 0.0);
        let b: Vec<Vec2> = b_picture.iter().map(|p| origin_b + *p).collect();
        let paths = PointPaths::direct(&a, &b);
        let phases = probe_phases(&[0.0, 1.0]);
        assert_same_as_every_frame(&paths, &side(a, Vec2::ZERO), &phases);
        assert_same_as_every_frame(&paths, &side(b_picture, origin_b), &phases);
    }

    #[test]
    fn fitted_paths_move_the_vertices_as_the_weights_did() {
        let a = contour(48, Vec2::new(60.0, 45.0), Vec2::new(35.0, 30.0));
        let knot_phases: Vec<f32> = (0..12).map(|k| k as f32 / 11.0).collect();
        // A wobbling, turning contour: far from a straight line between its ends.
        let knots: Vec<Vec<Vec2>> = knot_phases
            .iter()
            .map(|&s| {
                let turn = Vec2::from_angle(0.4 * s);
                let wobble = Vec2::new((7.0 * s).sin() * 6.0, s * s * 12.0);
                a.iter()
                    .map(|p| {
                        Vec2::new(60.0, 45.0) + turn.rotate(*p - Vec2::new(60.0, 45.0)) + wobble
                    })
                    .collect()
            })
            .collect();
        let paths = PointPaths::through(&knot_phases, &knots).unwrap();
        let origin_b = Vec2::new(-6.0, 4.0);
        let b: Vec<Vec2> = knots[11].iter().map(|p| *p - origin_b).collect();
        let phases = probe_phases(&knot_phases);
        assert_same_as_every_frame(&paths, &side(a, Vec2::ZERO), &phases);
        assert_same_as_every_frame(&paths, &side(b, origin_b), &phases);
    }

    #[test]
    fn vertices_pass_through_the_output_transform() {
        let a = contour(30, Vec2::new(60.0, 45.0), Vec2::new(30.0, 20.0));
        let b: Vec<Vec2> = a.iter().map(|p| *p + Vec2::new(8.0, -3.0)).collect();
        let paths = PointPaths::direct(&a, &b);
        let vertex_paths = VertexPaths::new(&paths, &side(a, Vec2::ZERO));
        let (mut plain, mut placed) = (Vec::new(), Vec::new());
        vertex_paths.at(0.3, |p| p, &mut plain);
        vertex_paths.at(0.3, |p| Vec2::new(100.0, 50.0) + p * 2.0, &mut placed);
        for (p, q) in plain.iter().zip(&placed) {
            assert_eq!(*q, Vec2::new(100.0, 50.0) + *p * 2.0);
        }
    }
}
