use glam::Vec2;

use crate::shape::Contour;

/// The point of any of the closed contours nearest to `p` (`p` itself when there are none).
pub(crate) fn nearest_on_contours(contours: &[Contour], p: Vec2) -> Vec2 {
    let mut best = (f32::INFINITY, p);
    for c in contours {
        let pts = c.points();
        for i in 0..pts.len() {
            let q = nearest_on_segment(pts[i], pts[(i + 1) % pts.len()], p);
            let d = q.distance_squared(p);
            if d < best.0 {
                best = (d, q);
            }
        }
    }
    best.1
}

/// The point of segment `a`-`b` nearest to `p`.
pub(crate) fn nearest_on_segment(a: Vec2, b: Vec2, p: Vec2) -> Vec2 {
    let d = b - a;
    let len2 = d.length_squared();
    if len2 <= 0.0 {
        return a;
    }
    a + d * ((p - a).dot(d) / len2).clamp(0.0, 1.0)
}

/// Distances `t > 0` at which the ray `origin + t * dir` crosses the closed contours.
pub(crate) fn ray_hits(contours: &[Contour], origin: Vec2, dir: Vec2, hits: &mut Vec<f32>) {
    hits.clear();
    for c in contours {
        let pts = c.points();
        for i in 0..pts.len() {
            let (p, q) = (pts[i], pts[(i + 1) % pts.len()]);
            let e = q - p;
            let denom = dir.perp_dot(e);
            if denom.abs() < 1e-12 {
                continue;
            }
            let w = p - origin;
            let t = w.perp_dot(e) / denom;
            let u = w.perp_dot(dir) / denom;
            if t > 0.0 && (0.0..1.0).contains(&u) {
                hits.push(t);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_crosses_a_square_twice_and_nearest_point_is_on_an_edge() {
        let sq = Contour::new(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(10.0, 0.0),
            Vec2::new(10.0, 10.0),
            Vec2::new(0.0, 10.0),
        ]);
        let mut hits = Vec::new();
        ray_hits(
            std::slice::from_ref(&sq),
            Vec2::new(-5.0, 5.0),
            Vec2::X,
            &mut hits,
        );
        hits.sort_by(f32::total_cmp);
        assert_eq!(hits, vec![5.0, 15.0]);
        ray_hits(
            std::slice::from_ref(&sq),
            Vec2::new(5.0, 5.0),
            Vec2::Y,
            &mut hits,
        );
        assert_eq!(hits, vec![5.0]);
        let q = nearest_on_contours(std::slice::from_ref(&sq), Vec2::new(13.0, 4.0));
        assert_eq!(q, Vec2::new(10.0, 4.0));
    }
}
