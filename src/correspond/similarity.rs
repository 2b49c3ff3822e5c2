use glam::Vec2;

/// Centroid and RMS radius of a point set: its translation and scale for Procrustes.
pub(crate) fn centre_and_radius(points: &[Vec2]) -> (Vec2, f32) {
    let n = points.len().max(1) as f32;
    let c = points.iter().copied().sum::<Vec2>() / n;
    let r = (points.iter().map(|p| p.distance_squared(c)).sum::<f32>() / n).sqrt();
    (c, r)
}

/// Best cyclic offset and rotation between two equally sampled closed point sets whose
/// translation and scale are already removed (`a[i]` pairs with B at sample `i + k`).
///
/// Returns `(k, angle)` minimising the squared distance between `a` and the rotated `b`;
/// with `allow_rotation` false the angle is 0 and only the offset is searched. Every whole
/// offset is tried, so the answer is the global optimum, not a local one; the offset is then
/// refined to a fraction of a sample (a parabola through the neighbouring fits) and the
/// angle measured there, since pairing points half a sample apart along the outline would
/// bias the angle by half the outline's turn per sample.
pub(crate) fn best_cyclic_rotation(a: &[Vec2], b: &[Vec2], allow_rotation: bool) -> (f32, f32) {
    let n = a.len();
    debug_assert_eq!(n, b.len());
    if n == 0 {
        return (0.0, 0.0);
    }
    let fit = |k: f32| {
        let (mut dot, mut cross) = (0.0f32, 0.0f32);
        for (i, p) in a.iter().enumerate() {
            let s = (i as f32 + k).rem_euclid(n as f32);
            let j = s.floor() as usize % n;
            let q = b[j].lerp(b[(j + 1) % n], s - s.floor());
            dot += p.dot(q);
            cross += q.perp_dot(*p);
        }
        if allow_rotation {
            (dot.hypot(cross), cross.atan2(dot))
        } else {
            (dot, 0.0)
        }
    };
    let gains: Vec<f32> = (0..n).map(|k| fit(k as f32).0).collect();
    let k = (0..n)
        .max_by(|&x, &y| gains[x].total_cmp(&gains[y]))
        .unwrap_or(0);
    let (l, c, r) = (gains[(k + n - 1) % n], gains[k], gains[(k + 1) % n]);
    let bend = l - 2.0 * c + r;
    let shift = if bend < 0.0 {
        (0.5 * (l - r) / bend).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    let k = k as f32 + shift;
    (k.rem_euclid(n as f32), fit(k).1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_offset_and_rotation_of_a_rotated_copy() {
        let a: Vec<Vec2> = (0..40)
            .map(|i| {
                let t = i as f32 / 40.0 * std::f32::consts::TAU;
                (1.0 + 0.3 * (3.0 * t).cos()) * Vec2::new(t.cos(), t.sin())
            })
            .collect();
        let rot = Vec2::from_angle(-0.7);
        let b: Vec<Vec2> = (0..40).map(|i| rot.rotate(a[(i + 40 - 7) % 40])).collect();
        let (k, angle) = best_cyclic_rotation(&a, &b, true);
        assert!((k - 7.0).abs() < 0.05, "{k}");
        assert!((angle - 0.7).abs() < 1e-4, "{angle}");
        assert!(Vec2::from_angle(angle).rotate(b[7]).distance(a[0]) < 1e-4);
    }
}
