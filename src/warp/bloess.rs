use glam::Vec2;
use nalgebra::{Matrix3, Vector3};

use super::Grid;

/// How [`BloessWeights`] localise the regression (DESIGN 4.5, paper section 4.4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BloessParams {
    /// Gaussian bandwidth h in pixels; `None` takes [`Self::DEFAULT_BANDWIDTH_FRACTION`] of
    /// the grid's diagonal.
    pub bandwidth: Option<f32>,
    /// A vertex's bandwidth is at least the distance to its `min_support`-th nearest contour
    /// point, so that at least this many points carry weight wherever the contour is sparse.
    pub min_support: usize,
    /// The widening stops at this multiple of the base bandwidth; vertices farther than
    /// that from every point fade to no motion.
    pub max_widening: f32,
    /// Ridge lambda on the two slope coefficients (in bandwidth-scaled coordinates, so it is
    /// relative to the summed squared weights): it keeps a vertex near a straight run of
    /// contour from tilting wildly.
    pub ridge: f64,
    /// The intercept's share eps of the ridge, `D = diag(eps, 1, 1)`: small but non-zero,
    /// so a vertex whose weights all vanish gets zero displacement instead of NaN.
    pub intercept_eps: f64,
    /// Points whose squared weight is below this are left out of a vertex's sum: they would
    /// change its displacement by less than this fraction of theirs.
    pub min_weight: f64,
}

impl BloessParams {
    /// Default bandwidth as a fraction of the grid's diagonal.
    pub const DEFAULT_BANDWIDTH_FRACTION: f32 = 0.1;
}

impl Default for BloessParams {
    fn default() -> Self {
        BloessParams {
            bandwidth: None,
            min_support: 8,
            max_widening: 5.0,
            ridge: 1e-3,
            intercept_eps: 1e-3,
            min_weight: 1e-4,
        }
    }
}

/// Precomputed BLOESS coefficients: each grid vertex's displacement as a fixed linear
/// combination of the contour points' displacements.
///
/// For vertex x0 the regression of displacement R on centred local coordinates
/// `X = [1, (x_i - x0) / h]` with squared Gaussian weights `W^2 = exp(-|x_i - x0|^2 / h^2)`
/// and ridge `lambda D` gives `disp(x0) = e1^T (X^T W^2 X + lambda D)^-1 X^T W^2 R`.
/// Everything but R depends on the source frame only, so the row vector in front of R is
/// computed once here and [`apply`](Self::apply) costs one short dot product per vertex.
/// Regressing displacement (not position) in centred coordinates makes the ridge shrink
/// toward "no extra motion", never toward the origin.
///
/// Stored like a CSR sparse matrix: vertex `v` uses the points
/// `point[start[v]..start[v + 1]]` with coefficients `coeff[start[v]..start[v + 1]]`.
#[derive(Clone, Debug, PartialEq)]
pub struct BloessWeights {
    start: Vec<u32>,
    point: Vec<u32>,
    coeff: Vec<f32>,
    point_count: usize,
}

impl BloessWeights {
    /// Builds the coefficients for every vertex of `grid` from the contour points' source
    /// positions. Runs once per layer (O(vertices x points)); no points means no motion.
    pub fn build(grid: &Grid, points: &[Vec2], params: &BloessParams) -> BloessWeights {
        let h0 = params.bandwidth.unwrap_or_else(|| {
            (grid.max() - grid.min()).length() * BloessParams::DEFAULT_BANDWIDTH_FRACTION
        }) as f64;
        let h_max = h0 * params.max_widening.max(1.0) as f64;
        let mut start = Vec::with_capacity(grid.vertex_count() + 1);
        let mut point = Vec::new();
        let mut coeff = Vec::new();
        let mut dist2 = vec![0.0f64; points.len()];
        let mut sorted = dist2.clone();
        let mut kept: Vec<(u32, Vector3<f64>, f64)> = Vec::new();
        start.push(0);
        for x0 in grid.vertices() {
            for (d, p) in dist2.iter_mut().zip(points) {
                *d = (*p - x0).as_dvec2().length_squared();
            }
            let h = bandwidth_at(&dist2, &mut sorted, params.min_support, h0).min(h_max);
            let inv_h2 = 1.0 / (h * h);
            kept.clear();
            for (i, (p, d2)) in points.iter().zip(&dist2).enumerate() {
                let w2 = (-d2 * inv_h2).exp();
                if w2 >= params.min_weight && w2.is_finite() {
                    let d = (*p - x0).as_dvec2() / h;
                    kept.push((i as u32, Vector3::new(1.0, d.x, d.y), w2));
                }
            }
            let mut normal = Matrix3::from_diagonal(&Vector3::new(params.intercept_eps, 1.0, 1.0))
                * params.ridge;
            for (_, t, w2) in &kept {
                normal += t * t.transpose() * *w2;
            }
            // The normal matrix is symmetric positive definite (ridge > 0), so its inverse's
            // first row is the solution of `normal z = e1`.
            if let Some(chol) = normal.cholesky() {
                let z = chol.solve(&Vector3::x());
                for (i, t, w2) in &kept {
                    let c = z.dot(t) * w2;
                    if c != 0.0 && c.is_finite() {
                        point.push(*i);
                        coeff.push(c as f32);
                    }
                }
            }
            start.push(point.len() as u32);
        }
        BloessWeights {
            start,
            point,
            coeff,
            point_count: points.len(),
        }
    }

    /// Number of grid vertices the weights produce.
    pub fn vertex_count(&self) -> usize {
        self.start.len() - 1
    }

    /// Number of contour points the weights expect.
    pub fn point_count(&self) -> usize {
        self.point_count
    }

    /// Number of stored (non-negligible) coefficients: the per-frame cost of [`Self::apply`].
    pub fn nonzeros(&self) -> usize {
        self.coeff.len()
    }

    /// Each vertex's displacement from the contour points' displacements (same order as the
    /// points given to [`Self::build`]). Allocates nothing: it runs every frame.
    ///
    /// Panics when a slice length does not match (a caller bug, not bad input).
    pub fn apply(&self, point_disp: &[Vec2], vertex_disp_out: &mut [Vec2]) {
        assert_eq!(
            point_disp.len(),
            self.point_count,
            "one displacement per point"
        );
        assert_eq!(
            vertex_disp_out.len(),
            self.vertex_count(),
            "one output per vertex"
        );
        for (out, span) in vertex_disp_out.iter_mut().zip(self.start.windows(2)) {
            let (a, b) = (span[0] as usize, span[1] as usize);
            let mut sum = Vec2::ZERO;
            for (&i, &c) in self.point[a..b].iter().zip(&self.coeff[a..b]) {
                sum += point_disp[i as usize] * c;
            }
            *out = sum;
        }
    }
}

/// The base bandwidth `h0`, widened to the distance of the `k`-th nearest point (a function
/// of the vertex position that is continuous, so neighbouring vertices move alike).
fn bandwidth_at(dist2: &[f64], scratch: &mut [f64], k: usize, h0: f64) -> f64 {
    let k = k.min(dist2.len());
    if k == 0 {
        return h0;
    }
    scratch.copy_from_slice(dist2);
    let (_, kth, _) = scratch.select_nth_unstable_by(k - 1, f64::total_cmp);
    h0.max(kth.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on an ellipse inside a 300 x 200 grid, like a sampled character contour.
    fn ellipse_points(n: usize) -> Vec<Vec2> {
        (0..n)
            .map(|i| {
                let t = i as f32 / n as f32 * std::f32::consts::TAU;
                Vec2::new(150.0 + 120.0 * t.cos(), 100.0 + 80.0 * t.sin())
            })
            .collect()
    }

    fn grid() -> Grid {
        Grid::new(Vec2::ZERO, Vec2::new(300.0, 200.0), 30, 20).unwrap()
    }

    fn distance_to_points(x: Vec2, points: &[Vec2]) -> f32 {
        points
            .iter()
            .map(|p| p.distance(x))
            .fold(f32::INFINITY, f32::min)
    }

    #[test]
    fn a_constant_displacement_is_reproduced_at_every_vertex() {
        let (g, pts) = (grid(), ellipse_points(200));
        let w = BloessWeights::build(&g, &pts, &BloessParams::default());
        assert_eq!(w.vertex_count(), g.vertex_count());
        let disp = vec![Vec2::new(3.0, -2.0); pts.len()];
        let mut out = vec![Vec2::NAN; g.vertex_count()];
        w.apply(&disp, &mut out);
        for (v, d) in g.vertices().zip(&out) {
            let err = (*d - Vec2::new(3.0, -2.0)).length();
            // Near the contour the intercept's tiny ridge is all that is left; at the grid's
            // corners, which extrapolate, it weighs a little more.
            let tol = if distance_to_points(v, &pts) < 40.0 {
                1e-4
            } else {
                2e-3
            };
            assert!(err < tol, "vertex {v}: {d}");
        }
    }

    #[test]
    fn an_affine_displacement_is_reproduced_up_to_the_ridge() {
        let (g, pts) = (grid(), ellipse_points(200));
        let w = BloessWeights::build(&g, &pts, &BloessParams::default());
        // A small rotation and stretch about (150, 100), plus a translation.
        let field = |p: Vec2| {
            let q = p - Vec2::new(150.0, 100.0);
            Vec2::new(0.05 * q.x - 0.08 * q.y + 4.0, 0.08 * q.x + 0.03 * q.y - 1.0)
        };
        let disp: Vec<Vec2> = pts.iter().map(|p| field(*p)).collect();
        let mut out = vec![Vec2::ZERO; g.vertex_count()];
        w.apply(&disp, &mut out);
        let mut worst = 0.0f32;
        for (v, d) in g.vertices().zip(&out) {
            if distance_to_points(v, &pts) < 40.0 {
                worst = worst.max((*d - field(v)).length());
            }
        }
        assert!(worst < 0.15, "worst error near the contour {worst} px");
        // Without the ridge the local linear fit is exact for an affine field.
        let exact = BloessParams {
            ridge: 1e-9,
            ..BloessParams::default()
        };
        let w = BloessWeights::build(&g, &pts, &exact);
        w.apply(&disp, &mut out);
        for (v, d) in g.vertices().zip(&out) {
            assert!((*d - field(v)).length() < 1e-2, "vertex {v}: {d}");
        }
    }

    #[test]
    fn far_vertices_shrink_to_no_motion_never_nan() {
        // A small cluster of points in one corner of a big grid, bandwidth capped low.
        let pts: Vec<Vec2> = (0..12)
            .map(|i| Vec2::new(10.0 + i as f32, 10.0 + (i % 3) as f32))
            .collect();
        let g = Grid::new(Vec2::ZERO, Vec2::new(1000.0, 1000.0), 20, 20).unwrap();
        let params = BloessParams {
            bandwidth: Some(20.0),
            max_widening: 2.0,
            ..BloessParams::default()
        };
        let w = BloessWeights::build(&g, &pts, &params);
        let disp = vec![Vec2::new(50.0, 50.0); pts.len()];
        let mut out = vec![Vec2::NAN; g.vertex_count()];
        w.apply(&disp, &mut out);
        for (v, d) in g.vertices().zip(&out) {
            assert!(d.is_finite(), "vertex {v}: {d}");
            let far = distance_to_points(v, &pts);
            if far > 200.0 {
                assert!(d.length() < 1e-6, "vertex {v} at {far} px moved {d}");
            }
            if far < 10.0 {
                assert!(
                    (*d - Vec2::new(50.0, 50.0)).length() < 0.1,
                    "vertex {v}: {d}"
                );
            }
        }
        assert!(
            w.nonzeros() < 12 * g.vertex_count() / 4,
            "far rows are stored empty"
        );
    }

    #[test]
    fn sparse_contours_widen_the_bandwidth() {
        // Only 4 points: every vertex falls back to their span, so all of them still move.
        let pts = [
            Vec2::new(50.0, 50.0),
            Vec2::new(250.0, 50.0),
            Vec2::new(250.0, 150.0),
            Vec2::new(50.0, 150.0),
        ];
        let w = BloessWeights::build(&grid(), &pts, &BloessParams::default());
        let mut out = vec![Vec2::ZERO; grid().vertex_count()];
        w.apply(&[Vec2::X; 4], &mut out);
        for d in &out {
            assert!((*d - Vec2::X).length() < 1e-3, "{d}");
        }
    }

    #[test]
    fn no_points_means_no_motion() {
        let w = BloessWeights::build(&grid(), &[], &BloessParams::default());
        let mut out = vec![Vec2::NAN; grid().vertex_count()];
        w.apply(&[], &mut out);
        assert!(out.iter().all(|d| *d == Vec2::ZERO));
    }
}
