//! Closed centripetal Catmull-Rom splines: the smooth outline through a key-motion's moved
//! contour points (paper A, 4.2: "Catmull-Rom splines connect the new positions").
//!
//! Centripetal parametrisation (knot spacing `|P_{i+1} - P_i|^0.5`) never forms cusps or
//! self-intersections inside a segment, which uniform Catmull-Rom does where points bunch.

use glam::Vec2;

/// A closed curve through its control points, in order; the last joins the first.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ClosedSpline {
    control: Vec<[f32; 2]>,
}

/// Knot spacing below which two control points count as one (avoids 0/0).
const MIN_KNOT_STEP: f32 = 1e-4;

impl ClosedSpline {
    /// The spline through `points` (at least 3 for a closed curve; fewer give a degenerate
    /// curve that still evaluates to those points).
    pub fn new(points: &[Vec2]) -> Self {
        ClosedSpline {
            control: points.iter().map(|p| [p.x, p.y]).collect(),
        }
    }

    /// Number of control points (= number of segments).
    pub fn len(&self) -> usize {
        self.control.len()
    }

    /// Whether the spline has no control points.
    pub fn is_empty(&self) -> bool {
        self.control.is_empty()
    }

    /// Control point `i` (indices wrap around).
    pub fn control(&self, i: usize) -> Vec2 {
        let [x, y] = self.control[i % self.control.len()];
        Vec2::new(x, y)
    }

    /// The point at parameter `t` in `[0, 1]` along segment `i` (from control point `i` to
    /// `i + 1`).
    pub fn point(&self, i: usize, t: f32) -> Vec2 {
        let n = self.control.len();
        if n == 0 {
            return Vec2::ZERO;
        }
        let t = t.clamp(0.0, 1.0);
        if t == 0.0 {
            return self.control(i);
        }
        if t == 1.0 {
            return self.control(i + 1);
        }
        let p0 = self.control(i + n - 1);
        let p1 = self.control(i);
        let p2 = self.control(i + 1);
        let p3 = self.control(i + 2);
        let step = |a: Vec2, b: Vec2| a.distance(b).sqrt().max(MIN_KNOT_STEP);
        let t0 = 0.0;
        let t1 = t0 + step(p0, p1);
        let t2 = t1 + step(p1, p2);
        let t3 = t2 + step(p2, p3);
        let u = t1 + (t2 - t1) * t;
        let lerp = |a: Vec2, b: Vec2, ta: f32, tb: f32| a + (b - a) * ((u - ta) / (tb - ta));
        // Barry-Goldman pyramid.
        let a1 = lerp(p0, p1, t0, t1);
        let a2 = lerp(p1, p2, t1, t2);
        let a3 = lerp(p2, p3, t2, t3);
        let b1 = lerp(a1, a2, t0, t2);
        let b2 = lerp(a2, a3, t1, t3);
        lerp(b1, b2, t1, t2)
    }

    /// `per_segment` points per segment, starting at each control point, around the whole
    /// curve (`len() * per_segment` points; `per_segment = 1` gives the control points).
    pub fn sample(&self, per_segment: usize) -> Vec<Vec2> {
        let per_segment = per_segment.max(1);
        (0..self.control.len())
            .flat_map(|i| {
                (0..per_segment).map(move |j| self.point(i, j as f32 / per_segment as f32))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(n: usize, r: f32) -> Vec<Vec2> {
        (0..n)
            .map(|i| {
                let t = i as f32 / n as f32 * std::f32::consts::TAU;
                Vec2::new(r * t.cos(), r * t.sin())
            })
            .collect()
    }

    #[test]
    fn passes_through_its_control_points() {
        let points = circle(12, 10.0);
        let spline = ClosedSpline::new(&points);
        for (i, p) in points.iter().enumerate() {
            assert!(spline.point(i, 0.0).distance(*p) < 1e-5);
            assert!(spline.point(i + 11, 1.0).distance(*p) < 1e-5);
        }
        assert_eq!(spline.sample(1), points);
    }

    #[test]
    fn rounds_a_polygon_into_its_circle() {
        let spline = ClosedSpline::new(&circle(16, 50.0));
        let dense = spline.sample(8);
        assert_eq!(dense.len(), 128);
        for p in dense {
            // A chordal polygon of 16 sides sags 0.96 px at 50 px radius; the spline far less.
            assert!((p.length() - 50.0).abs() < 0.05, "radius {}", p.length());
        }
    }

    #[test]
    fn repeated_points_do_not_produce_nan() {
        let points = [
            Vec2::new(0.0, 0.0),
            Vec2::new(0.0, 0.0),
            Vec2::new(10.0, 0.0),
            Vec2::new(10.0, 10.0),
        ];
        let spline = ClosedSpline::new(&points);
        assert!(spline.sample(10).iter().all(|p| p.is_finite()));
    }
}
