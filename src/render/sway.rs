//! Sway: a picture bends about a pivot (a stem base, a trunk foot) by an angle that grows
//! with distance from the pivot, so the top swings and the root stays put.

use glam::Vec2;

/// Writes the swayed position of every grid vertex for a sway angle `theta` (radians,
/// positive turns the top clockwise on screen): each vertex turns about `pivot` by
/// `theta * min(d / reach, 1)^bend`, where d is its distance from the pivot. `reach` is
/// usually the distance to the farthest vertex (precomputed once per prop). No allocation.
pub fn sway_vertices(
    rest: &[Vec2],
    pivot: Vec2,
    reach: f32,
    bend: f32,
    theta: f32,
    out: &mut [Vec2],
) {
    let inv_reach = if reach > 0.0 { 1.0 / reach } else { 0.0 };
    for (o, &v) in out.iter_mut().zip(rest) {
        let r = v - pivot;
        let d = (r.length() * inv_reach).min(1.0);
        let angle = if bend == 0.0 {
            theta
        } else {
            theta * d.powf(bend)
        };
        let (s, c) = angle.sin_cos();
        *o = pivot + Vec2::new(c * r.x - s * r.y, s * r.x + c * r.y);
    }
}

/// The distance from `pivot` to the farthest of `rest`.
pub fn reach(rest: &[Vec2], pivot: Vec2) -> f32 {
    rest.iter().map(|v| v.distance(pivot)).fold(0.0, f32::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::BEND_EXPONENT;

    #[test]
    fn pivot_stays_and_top_turns_by_theta() {
        let pivot = Vec2::new(10.0, 100.0);
        let rest = [pivot, Vec2::new(10.0, 0.0), Vec2::new(10.0, 50.0)];
        let mut out = [Vec2::ZERO; 3];
        let theta = 0.2f32;
        let r = reach(&rest, pivot);
        sway_vertices(&rest, pivot, r, BEND_EXPONENT, theta, &mut out);
        assert_eq!(out[0], pivot);
        let top = out[1] - pivot;
        let turned = Vec2::new(0.0, -100.0).angle_to(top);
        assert!((turned - theta).abs() < 1e-5, "{turned}");
        // Half way up bends less than theta (d^1.5 = 0.354).
        let mid = Vec2::new(0.0, -50.0).angle_to(out[2] - pivot);
        assert!((mid - theta * 0.5f32.powf(BEND_EXPONENT)).abs() < 1e-5);
        // Distances from the pivot are kept (a bend, not a stretch).
        assert!((top.length() - 100.0).abs() < 1e-3);
        // Rigid (bend 0): half way up turns by the full angle too.
        sway_vertices(&rest, pivot, r, 0.0, theta, &mut out);
        let mid = Vec2::new(0.0, -50.0).angle_to(out[2] - pivot);
        assert!((mid - theta).abs() < 1e-5, "{mid}");
    }
}
