use super::contour::Contour;
use super::matte::Matte;

/// Rasterises closed polygons into a matte: a pixel is inside when its centre has a
/// non-zero winding number over all the polygons together.
///
/// The reverse of contour tracing, for measuring a synthesised outline (an in-between
/// contour) against a real silhouette. Non-zero rather than even-odd so that a polygon
/// that folds over itself (a limb swinging across the body) stays filled where it overlaps.
pub fn fill_polygons(polygons: &[Contour], width: u32, height: u32) -> Matte {
    let mut matte = Matte::new(width, height);
    let mut crossings: Vec<(f32, i32)> = Vec::new();
    for y in 0..height {
        let cy = y as f32 + 0.5;
        crossings.clear();
        for poly in polygons {
            let pts = poly.points();
            for i in 0..pts.len() {
                let (p, q) = (pts[i], pts[(i + 1) % pts.len()]);
                // Half-open rule: an edge counts when the scanline is in [min y, max y).
                if (p.y <= cy) != (q.y <= cy) {
                    let x = p.x + (cy - p.y) / (q.y - p.y) * (q.x - p.x);
                    crossings.push((x, if q.y > p.y { 1 } else { -1 }));
                }
            }
        }
        crossings.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut winding = 0;
        for k in 0..crossings.len() {
            winding += crossings[k].1;
            if winding != 0 && k + 1 < crossings.len() {
                let x0 = (crossings[k].0 - 0.5).ceil().max(0.0);
                let x1 = (crossings[k + 1].0 - 0.5).ceil().min(width as f32);
                let mut x = x0;
                while x < x1 {
                    matte.set(x as u32, y, true);
                    x += 1.0;
                }
            }
        }
    }
    matte
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::Pixmap;
    use crate::shape::outer_contours;
    use glam::Vec2;

    #[test]
    fn traced_outline_fills_back_to_the_same_pixels() {
        let (w, h) = (40u32, 30u32);
        let mut p = Pixmap::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let d = Vec2::new(x as f32 + 0.5, y as f32 + 0.5).distance(Vec2::new(18.2, 14.9));
                let inside = d < 11.0 || (x > 25 && x < 37 && y > 8 && y < 12);
                p.data_mut()[((y * w + x) * 4 + 3) as usize] = if inside { 255 } else { 0 };
            }
        }
        let filled = fill_polygons(&outer_contours(&p), w, h);
        let matte = Matte::from_alpha(&p);
        assert_eq!(filled, matte);
    }

    #[test]
    fn overlapping_fold_stays_filled() {
        // Two overlapping squares traced as one self-overlapping loop (winding 2 inside).
        let sq = |x0: f32| {
            Contour::new(vec![
                Vec2::new(x0, 0.0),
                Vec2::new(x0 + 4.0, 0.0),
                Vec2::new(x0 + 4.0, 4.0),
                Vec2::new(x0, 4.0),
            ])
        };
        let m = fill_polygons(&[sq(0.0), sq(2.0)], 8, 4);
        assert_eq!(m.count(), 24);
    }
}
