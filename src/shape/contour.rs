use std::collections::HashMap;

use glam::Vec2;

use crate::raster::Pixmap;

/// The iso-level of the traced outline: halfway between the last outside alpha (127) and
/// the first inside alpha (128), so the outline encloses exactly the matte's pixels.
pub const ISO_LEVEL: f32 = 127.5;

/// Pieces whose outline encloses less than this many square pixels are specks (stray
/// anti-aliasing, dust in a scan) and are dropped.
pub const MIN_PIECE_AREA: f32 = 6.0;

/// The most pieces a picture's (or a component's) outline keeps, the largest: line art of
/// thousands of separate strokes and dots would otherwise cost the piece pairing of the
/// correspondence the square of their count. The pieces dropped still move with the warp
/// grid (contours only place anchors, they are never drawn).
pub const MAX_PIECES: usize = 256;

/// A closed outline in picture coordinates (pixel (x, y) covers `[x, x+1) x [y, y+1)`, its
/// centre is `(x + 0.5, y + 0.5)`; x right, y down).
///
/// Outer contours run clockwise on screen: the shoelace area in these coordinates is
/// positive, the inside lies to the right of the direction of travel, and the outward
/// normal of a tangent `t` is `(t.y, -t.x)`. The last point connects back to the first.
#[derive(Clone, Debug, PartialEq)]
pub struct Contour {
    points: Vec<Vec2>,
}

impl Contour {
    /// Wraps a closed polyline (the caller chooses the orientation; shapes traced here are
    /// clockwise on screen).
    pub fn new(points: Vec<Vec2>) -> Self {
        Contour { points }
    }

    /// The vertices, in order.
    pub fn points(&self) -> &[Vec2] {
        &self.points
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when there is no vertex.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Shoelace area: positive for clockwise-on-screen outlines (x right, y down).
    pub fn signed_area(&self) -> f32 {
        let n = self.points.len();
        let mut twice = 0.0f64;
        for i in 0..n {
            let (a, b) = (self.points[i], self.points[(i + 1) % n]);
            twice += a.x as f64 * b.y as f64 - b.x as f64 * a.y as f64;
        }
        (twice / 2.0) as f32
    }

    /// Enclosed area in square pixels.
    pub fn area(&self) -> f32 {
        self.signed_area().abs()
    }

    /// Total length of the closed polyline in pixels.
    pub fn perimeter(&self) -> f32 {
        let n = self.points.len();
        (0..n)
            .map(|i| self.points[i].distance(self.points[(i + 1) % n]))
            .sum()
    }

    /// The centroid of the enclosed area (the vertex mean for a degenerate outline).
    pub fn centroid(&self) -> Vec2 {
        let n = self.points.len();
        let (mut cx, mut cy, mut twice) = (0.0f64, 0.0f64, 0.0f64);
        for i in 0..n {
            let (a, b) = (
                self.points[i].as_dvec2(),
                self.points[(i + 1) % n].as_dvec2(),
            );
            let cross = a.x * b.y - b.x * a.y;
            twice += cross;
            cx += (a.x + b.x) * cross;
            cy += (a.y + b.y) * cross;
        }
        if twice.abs() < 1e-9 {
            let sum: Vec2 = self.points.iter().copied().sum();
            return sum / n.max(1) as f32;
        }
        Vec2::new((cx / (3.0 * twice)) as f32, (cy / (3.0 * twice)) as f32)
    }

    /// `n` points at uniform arc length, the first at the first vertex.
    pub fn resample(&self, n: usize) -> Vec<Vec2> {
        let walker = ArcWalker::new(&self.points);
        let step = walker.length() / n.max(1) as f32;
        (0..n).map(|i| walker.point_at(i as f32 * step)).collect()
    }

    /// A walker for the point at any arc length along this contour.
    pub fn arc_walker(&self) -> ArcWalker<'_> {
        ArcWalker::new(&self.points)
    }
}

/// Points at arbitrary arc length along a closed polyline (arc lengths wrap around).
#[derive(Clone, Debug)]
pub struct ArcWalker<'a> {
    points: &'a [Vec2],
    cumulative: Vec<f32>,
}

impl<'a> ArcWalker<'a> {
    /// Precomputes the cumulative arc length of a closed polyline.
    pub fn new(points: &'a [Vec2]) -> Self {
        let n = points.len();
        let mut cumulative = Vec::with_capacity(n + 1);
        let mut s = 0.0;
        cumulative.push(0.0);
        for i in 0..n {
            s += points[i].distance(points[(i + 1) % n]);
            cumulative.push(s);
        }
        ArcWalker { points, cumulative }
    }

    /// Length of the closed polyline.
    pub fn length(&self) -> f32 {
        *self.cumulative.last().unwrap_or(&0.0)
    }

    /// The point at arc length `s` (taken modulo the length).
    pub fn point_at(&self, s: f32) -> Vec2 {
        let n = self.points.len();
        let total = self.length();
        if n == 0 {
            return Vec2::ZERO;
        }
        if total <= 0.0 {
            return self.points[0];
        }
        let s = s.rem_euclid(total);
        let i = match self
            .cumulative
            .binary_search_by(|c| c.partial_cmp(&s).unwrap_or(std::cmp::Ordering::Less))
        {
            Ok(i) => i.min(n - 1),
            Err(i) => i.saturating_sub(1).min(n - 1),
        };
        let seg = self.cumulative[i + 1] - self.cumulative[i];
        let t = if seg > 0.0 {
            (s - self.cumulative[i]) / seg
        } else {
            0.0
        };
        self.points[i].lerp(self.points[(i + 1) % n], t)
    }
}

/// The outer contours of everything opaque in a picture (alpha >= 128), largest first.
pub fn outer_contours(picture: &Pixmap) -> Vec<Contour> {
    let (w, h) = (picture.width() as i64, picture.height() as i64);
    let data = picture.data();
    trace_outer(picture.width(), picture.height(), |x, y| {
        if x < 0 || y < 0 || x >= w || y >= h {
            0.0
        } else {
            data[((y * w + x) * 4 + 3) as usize] as f32
        }
    })
}

/// Marching squares over a scalar field sampled at pixel centres, at [`ISO_LEVEL`].
///
/// `field(x, y)` is the alpha-like value of pixel (x, y); the tracer asks for a one-pixel
/// border of zeros around the picture so every outline closes. Crossing points are linearly
/// interpolated along cell edges. Saddle cells join their two inside corners (8-connected
/// inside, like [`super::Matte::regions`]). Holes (anticlockwise loops) and specks below
/// [`MIN_PIECE_AREA`] are dropped; the rest come back largest first, at most [`MAX_PIECES`].
pub(crate) fn trace_outer(
    width: u32,
    height: u32,
    field: impl Fn(i64, i64) -> f32,
) -> Vec<Contour> {
    let (w, h) = (width as i64, height as i64);
    let stride = w + 2;
    // Edge ids over the padded grid: horizontal edge (x,y)-(x+1,y) and vertical (x,y)-(x,y+1).
    let h_edge = |x: i64, y: i64| (((y + 1) * stride + (x + 1)) * 2) as u64;
    let v_edge = |x: i64, y: i64| (((y + 1) * stride + (x + 1)) * 2 + 1) as u64;
    let inside = |v: f32| v > ISO_LEVEL;

    let mut next: HashMap<u64, u64> = HashMap::new();
    let mut starts: Vec<u64> = Vec::new();
    let mut crossing: HashMap<u64, Vec2> = HashMap::new();

    // Row above the current cell row and the one below, so each pixel is sampled twice at most.
    let mut top: Vec<f32> = (-1..=w).map(|x| field(x, -1)).collect();
    let mut bottom = vec![0.0f32; top.len()];
    for y in -1..h {
        for (i, x) in (-1..=w).enumerate() {
            bottom[i] = field(x, y + 1);
        }
        for x in -1..w {
            let i = (x + 1) as usize;
            // Corners clockwise: top-left, top-right, bottom-right, bottom-left.
            let vals = [top[i], top[i + 1], bottom[i + 1], bottom[i]];
            let ins = vals.map(inside);
            if ins.iter().all(|&b| b) || ins.iter().all(|&b| !b) {
                continue;
            }
            let corners = [
                Vec2::new(x as f32, y as f32),
                Vec2::new(x as f32 + 1.0, y as f32),
                Vec2::new(x as f32 + 1.0, y as f32 + 1.0),
                Vec2::new(x as f32, y as f32 + 1.0),
            ];
            // Cell edges clockwise, each from corner k to corner k+1.
            let ids = [
                h_edge(x, y),
                v_edge(x + 1, y),
                h_edge(x, y + 1),
                v_edge(x, y),
            ];
            for k in 0..4 {
                let k1 = (k + 1) % 4;
                if ins[k] && !ins[k1] {
                    // Leaving the inside going clockwise round the cell: the outline enters
                    // here and leaves at the next edge (clockwise) that comes back inside.
                    let mut m = k1;
                    let comes_back_in = |m: usize| !ins[m] && ins[(m + 1) % 4];
                    while !comes_back_in(m) {
                        m = (m + 1) % 4;
                    }
                    next.insert(ids[k], ids[m]);
                    starts.push(ids[k]);
                }
                if ins[k] != ins[k1] {
                    crossing.entry(ids[k]).or_insert_with(|| {
                        let t = (ISO_LEVEL - vals[k]) / (vals[k1] - vals[k]);
                        corners[k].lerp(corners[k1], t) + Vec2::splat(0.5)
                    });
                }
            }
        }
        std::mem::swap(&mut top, &mut bottom);
    }

    let mut contours = Vec::new();
    let mut visited: HashMap<u64, ()> = HashMap::with_capacity(next.len());
    for &start in &starts {
        if visited.contains_key(&start) {
            continue;
        }
        let mut points = Vec::new();
        let mut e = start;
        loop {
            visited.insert(e, ());
            points.push(crossing[&e]);
            e = next[&e];
            if e == start {
                break;
            }
        }
        let c = Contour::new(points);
        if c.signed_area() >= MIN_PIECE_AREA {
            contours.push(c);
        }
    }
    contours.sort_by(|a, b| b.area().total_cmp(&a.area()));
    contours.truncate(MAX_PIECES);
    contours
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disc(w: u32, h: u32, centre: Vec2, r: f32) -> Pixmap {
        // Anti-aliased disc: coverage from the signed distance at each pixel centre.
        let mut p = Pixmap::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let d = Vec2::new(x as f32 + 0.5, y as f32 + 0.5).distance(centre) - r;
                let a = (0.5 - d).clamp(0.0, 1.0);
                let i = ((y * w + x) * 4) as usize;
                p.data_mut()[i + 3] = (a * 255.0).round() as u8;
            }
        }
        p
    }

    #[test]
    fn disc_outline_is_subpixel_accurate_and_clockwise() {
        let centre = Vec2::new(20.3, 18.7);
        let p = disc(40, 40, centre, 12.0);
        let cs = outer_contours(&p);
        assert_eq!(cs.len(), 1);
        let c = &cs[0];
        assert!(
            c.signed_area() > 0.0,
            "outer contours are clockwise on screen"
        );
        let worst = c
            .points()
            .iter()
            .map(|q| (q.distance(centre) - 12.0).abs())
            .fold(0.0f32, f32::max);
        assert!(worst < 0.1, "max radial error {worst}");
        assert!((c.area() - std::f32::consts::PI * 144.0).abs() < 3.0);
        assert!(c.centroid().distance(centre) < 0.05);
    }

    #[test]
    fn hard_edged_square_outline_sits_between_pixel_centres() {
        let mut p = Pixmap::new(10, 10);
        for y in 2..6 {
            for x in 3..8 {
                p.data_mut()[((y * 10 + x) * 4 + 3) as usize] = 255;
            }
        }
        let cs = outer_contours(&p);
        assert_eq!(cs.len(), 1);
        // 127.5 between 255 and 0 is exactly halfway: the outline lies on the pixel edges,
        // except at corners, which marching squares cuts diagonally (4 half-pixel triangles).
        assert!(
            (cs[0].area() - (20.0 - 4.0 * 0.125)).abs() < 1e-4,
            "{}",
            cs[0].area()
        );
        for q in cs[0].points() {
            assert!(q.x >= 3.0 && q.x <= 8.0 && q.y >= 2.0 && q.y <= 6.0);
        }
    }

    #[test]
    fn holes_are_ignored_specks_dropped_pieces_sorted() {
        let mut p = Pixmap::new(30, 20);
        let mut set = |x: u32, y: u32| p.data_mut()[((y * 30 + x) * 4 + 3) as usize] = 255;
        for y in 1..11 {
            for x in 1..11 {
                if !(4..7).contains(&x) || !(4..7).contains(&y) {
                    set(x, y); // a ring: 10x10 with a 3x3 hole
                }
            }
        }
        for y in 14..18 {
            for x in 20..24 {
                set(x, y); // a smaller 4x4 piece
            }
        }
        set(27, 2); // a single-pixel speck
        let cs = outer_contours(&p);
        assert_eq!(cs.len(), 2);
        assert!(cs[0].area() > 90.0 && cs[1].area() < 20.0);
        assert!(cs.iter().all(|c| c.signed_area() > 0.0));
    }

    #[test]
    fn diagonal_neighbours_trace_as_one_outline() {
        let mut p = Pixmap::new(12, 12);
        for (x0, y0) in [(2, 2), (5, 5)] {
            for y in y0..y0 + 3 {
                for x in x0..x0 + 3 {
                    p.data_mut()[((y * 12 + x) * 4 + 3) as usize] = 255;
                }
            }
        }
        let cs = outer_contours(&p);
        assert_eq!(
            cs.len(),
            1,
            "corner-touching squares are one 8-connected piece"
        );
    }

    #[test]
    fn resample_is_uniform_in_arc_length() {
        let sq = Contour::new(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(10.0, 0.0),
            Vec2::new(10.0, 10.0),
            Vec2::new(0.0, 10.0),
        ]);
        let pts = sq.resample(8);
        assert_eq!(pts[1], Vec2::new(5.0, 0.0));
        assert_eq!(pts[2], Vec2::new(10.0, 0.0));
        assert_eq!(pts[5], Vec2::new(5.0, 10.0));
        assert_eq!(sq.arc_walker().point_at(-5.0), Vec2::new(0.0, 5.0));
        assert!((sq.perimeter() - 40.0).abs() < 1e-6);
    }
}
