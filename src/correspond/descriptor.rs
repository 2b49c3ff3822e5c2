use glam::Vec2;

/// Arc-length windows, as fractions of the perimeter, at which turning angles are measured:
/// a fine one for corners (a foot's toe) and coarser ones for limbs and bulges.
pub(crate) const TURNING_SCALES: [f32; 3] = [0.02, 0.05, 0.1];

/// The turning angles of one contour point, one per scale.
pub(crate) type Turning = [f32; TURNING_SCALES.len()];

/// Signed turning angles of a uniformly sampled closed contour at each of
/// [`TURNING_SCALES`] of `base` samples: the angle from the chord arriving at point i (from
/// `w` samples back) to the chord leaving it (to `w` samples ahead). With `base` the
/// contour's own count it is invariant to translation, rotation and scale, so it compares
/// the shapes of two poses once their similarity is removed; two contours sampled at one
/// spacing measured with one `base` compare windows of the same arc length.
pub(crate) fn turning_angles(points: &[Vec2], base: usize) -> Vec<Turning> {
    let n = points.len();
    let widest = (n.saturating_sub(1) / 2).max(1);
    (0..n)
        .map(|i| {
            TURNING_SCALES.map(|f| {
                let w = ((f * base as f32).round() as usize).clamp(1, widest);
                let before = points[(i + n - w % n) % n];
                let after = points[(i + w) % n];
                let (d_in, d_out) = (points[i] - before, after - points[i]);
                d_in.perp_dot(d_out).atan2(d_in.dot(d_out))
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_turns_evenly_and_square_corners_stand_out() {
        let n = 100;
        let circle: Vec<Vec2> = (0..n)
            .map(|i| Vec2::from_angle(i as f32 / n as f32 * std::f32::consts::TAU) * 10.0)
            .collect();
        let t = turning_angles(&circle, n);
        for d in &t {
            // A window of w samples turns 2*pi*w/n in total across both chords.
            assert!((d[0] - std::f32::consts::TAU * 2.0 / n as f32).abs() < 1e-3);
        }
        let square: Vec<Vec2> = (0..n)
            .map(|i| {
                let s = i as f32 / n as f32 * 4.0;
                match s as usize {
                    0 => Vec2::new(s, 0.0),
                    1 => Vec2::new(1.0, s - 1.0),
                    2 => Vec2::new(3.0 - s, 1.0),
                    _ => Vec2::new(0.0, 4.0 - s),
                }
            })
            .collect();
        let t = turning_angles(&square, n);
        assert!((t[25][0] - std::f32::consts::FRAC_PI_2).abs() < 1e-4);
        assert!(t[12][0].abs() < 1e-4);
    }
}
