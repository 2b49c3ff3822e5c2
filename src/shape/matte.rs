use crate::raster::Pixmap;

/// The alpha threshold of the matte: a pixel is inside when its alpha is at least this.
pub const MATTE_THRESHOLD: u8 = 128;

/// Which pixels belong to the character: a packed bitmask, one bit per pixel.
///
/// Built from alpha (>= [`MATTE_THRESHOLD`]) so that the silhouette measured by `eval` and
/// the one traced into contours are the same set of pixels.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Matte {
    width: u32,
    height: u32,
    words_per_row: usize,
    bits: Vec<u64>,
}

impl Matte {
    /// An empty (all outside) matte.
    pub fn new(width: u32, height: u32) -> Self {
        let words_per_row = (width as usize).div_ceil(64);
        Matte {
            width,
            height,
            words_per_row,
            bits: vec![0; words_per_row * height as usize],
        }
    }

    /// The matte of a picture: alpha >= 128 is inside.
    pub fn from_alpha(picture: &Pixmap) -> Self {
        let mut m = Matte::new(picture.width(), picture.height());
        for (i, px) in picture.data().chunks_exact(4).enumerate() {
            if px[3] >= MATTE_THRESHOLD {
                let (x, y) = (i % picture.width() as usize, i / picture.width() as usize);
                m.set(x as u32, y as u32, true);
            }
        }
        m
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Whether (x, y) is inside; anything outside the picture is outside the matte.
    pub fn get(&self, x: i64, y: i64) -> bool {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            return false;
        }
        let w = self.bits[y as usize * self.words_per_row + x as usize / 64];
        (w >> (x as usize % 64)) & 1 == 1
    }

    /// Sets one pixel; panics outside the picture (a caller bug).
    pub fn set(&mut self, x: u32, y: u32, inside: bool) {
        assert!(x < self.width && y < self.height, "pixel outside the matte");
        let word = &mut self.bits[y as usize * self.words_per_row + x as usize / 64];
        let bit = 1u64 << (x as usize % 64);
        if inside {
            *word |= bit;
        } else {
            *word &= !bit;
        }
    }

    /// How many pixels are inside.
    pub fn count(&self) -> usize {
        self.bits.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// True when no pixel is inside.
    pub fn is_empty(&self) -> bool {
        self.bits.iter().all(|&w| w == 0)
    }

    /// Pixels inside both mattes (same size required; panics otherwise, a caller bug).
    pub fn intersection_count(&self, other: &Matte) -> usize {
        assert_eq!((self.width, self.height), (other.width, other.height));
        self.bits
            .iter()
            .zip(&other.bits)
            .map(|(a, b)| (a & b).count_ones() as usize)
            .sum()
    }

    /// Pixels inside either matte (same size required; panics otherwise, a caller bug).
    pub fn union_count(&self, other: &Matte) -> usize {
        assert_eq!((self.width, self.height), (other.width, other.height));
        self.bits
            .iter()
            .zip(&other.bits)
            .map(|(a, b)| (a | b).count_ones() as usize)
            .sum()
    }

    /// The inside pixels that touch an outside pixel (4-neighbourhood; the picture's border
    /// counts as outside): the silhouette's boundary, as `eval` measures Chamfer distances.
    pub fn boundary_pixels(&self) -> Vec<(u32, u32)> {
        let mut out = Vec::new();
        for y in 0..self.height as i64 {
            for x in 0..self.width as i64 {
                if self.get(x, y)
                    && (!self.get(x - 1, y)
                        || !self.get(x + 1, y)
                        || !self.get(x, y - 1)
                        || !self.get(x, y + 1))
                {
                    out.push((x as u32, y as u32));
                }
            }
        }
        out
    }

    /// Intersection over union with another matte of the same size (1 when both are empty).
    pub fn iou(&self, other: &Matte) -> f64 {
        let union = self.union_count(other);
        if union == 0 {
            return 1.0;
        }
        self.intersection_count(other) as f64 / union as f64
    }

    /// Symmetric Chamfer distance in pixels between the two silhouettes' boundaries: the
    /// mean of the two directed mean distances from each boundary pixel to the nearest
    /// boundary pixel of the other. Infinite when exactly one matte is empty.
    pub fn chamfer_distance(&self, other: &Matte) -> f64 {
        let (a, b) = (self.boundary_pixels(), other.boundary_pixels());
        match (a.is_empty(), b.is_empty()) {
            (true, true) => return 0.0,
            (true, false) | (false, true) => return f64::INFINITY,
            _ => {}
        }
        let da = distance_field(&a, self.width, self.height);
        let db = distance_field(&b, self.width, self.height);
        let directed = |from: &[(u32, u32)], field: &[f64]| {
            from.iter()
                .map(|&(x, y)| field[y as usize * self.width as usize + x as usize])
                .sum::<f64>()
                / from.len() as f64
        };
        0.5 * (directed(&a, &db) + directed(&b, &da))
    }

    /// The 8-connected regions of the matte.
    ///
    /// 8-connectivity because drawn characters have thin diagonal strokes (a raised arm, a
    /// pointed ear) whose pixels touch only at corners; 4-connectivity would cut them into
    /// specks. The contour tracer resolves saddle cells the same way, so every region has
    /// exactly one outer contour.
    pub fn regions(&self) -> Regions {
        let (w, h) = (self.width as i64, self.height as i64);
        let mut labels = vec![0u32; (w * h) as usize];
        let mut sizes = Vec::new();
        let mut stack = Vec::new();
        for y in 0..h {
            for x in 0..w {
                if !self.get(x, y) || labels[(y * w + x) as usize] != 0 {
                    continue;
                }
                let id = sizes.len() as u32 + 1;
                let mut size = 0u32;
                labels[(y * w + x) as usize] = id;
                stack.push((x, y));
                while let Some((cx, cy)) = stack.pop() {
                    size += 1;
                    for dy in -1..=1 {
                        for dx in -1..=1 {
                            let (nx, ny) = (cx + dx, cy + dy);
                            if self.get(nx, ny) && labels[(ny * w + nx) as usize] == 0 {
                                labels[(ny * w + nx) as usize] = id;
                                stack.push((nx, ny));
                            }
                        }
                    }
                }
                sizes.push(size);
            }
        }
        Regions {
            width: self.width,
            labels,
            sizes,
        }
    }
}

/// Exact Euclidean distance from every pixel to the nearest of `seeds` (row-major), by two
/// passes of the lower envelope of parabolas (Felzenszwalb and Huttenlocher).
pub(super) fn distance_field(seeds: &[(u32, u32)], width: u32, height: u32) -> Vec<f64> {
    let (w, h) = (width as usize, height as usize);
    let far = 1e20;
    let mut grid = vec![far; w * h];
    for &(x, y) in seeds {
        grid[y as usize * w + x as usize] = 0.0;
    }
    let mut line = Vec::new();
    let mut out = Vec::new();
    for x in 0..w {
        line.clear();
        line.extend((0..h).map(|y| grid[y * w + x]));
        squared_distance_1d(&line, &mut out);
        for y in 0..h {
            grid[y * w + x] = out[y];
        }
    }
    for y in 0..h {
        line.clear();
        line.extend_from_slice(&grid[y * w..(y + 1) * w]);
        squared_distance_1d(&line, &mut out);
        for x in 0..w {
            grid[y * w + x] = out[x].sqrt();
        }
    }
    grid
}

/// One dimension of the squared distance transform: `out[q] = min_p (q - p)^2 + f[p]`.
fn squared_distance_1d(f: &[f64], out: &mut Vec<f64>) {
    let n = f.len();
    out.clear();
    out.resize(n, 0.0);
    let mut v = vec![0usize; n];
    let mut z = vec![0.0f64; n + 1];
    let mut k = 0usize;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    let meet = |q: usize, p: usize| {
        ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * q as f64 - 2.0 * p as f64)
    };
    for q in 1..n {
        let mut s = meet(q, v[k]);
        while s <= z[k] {
            k -= 1;
            s = meet(q, v[k]);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    k = 0;
    for (q, o) in out.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let d = q as f64 - v[k] as f64;
        *o = d * d + f[v[k]];
    }
}

/// The 8-connected regions of a [`Matte`]: a label per pixel and a size per region.
#[derive(Clone, Debug)]
pub struct Regions {
    width: u32,
    labels: Vec<u32>,
    sizes: Vec<u32>,
}

impl Regions {
    /// How many regions there are.
    pub fn len(&self) -> usize {
        self.sizes.len()
    }

    /// True when the matte was empty.
    pub fn is_empty(&self) -> bool {
        self.sizes.is_empty()
    }

    /// The region of pixel (x, y): `None` outside the matte, else an index below `len()`.
    pub fn region_of(&self, x: u32, y: u32) -> Option<usize> {
        let l = self.labels[y as usize * self.width as usize + x as usize];
        (l != 0).then(|| l as usize - 1)
    }

    /// Pixel count of each region, in discovery (row-major scan) order.
    pub fn sizes(&self) -> &[u32] {
        &self.sizes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn matte_from(rows: &[&str]) -> Matte {
        let mut m = Matte::new(rows[0].len() as u32, rows.len() as u32);
        for (y, r) in rows.iter().enumerate() {
            for (x, c) in r.chars().enumerate() {
                m.set(x as u32, y as u32, c == '#');
            }
        }
        m
    }

    #[test]
    fn from_alpha_thresholds_at_128() {
        let mut p = Pixmap::new(3, 1);
        p.data_mut()[3] = 127;
        p.data_mut()[7] = 128;
        p.data_mut()[11] = 255;
        let m = Matte::from_alpha(&p);
        assert!(!m.get(0, 0) && m.get(1, 0) && m.get(2, 0));
        assert_eq!(m.count(), 2);
    }

    #[test]
    fn diagonal_touch_is_one_region_and_gaps_split() {
        let m = matte_from(&["#...#", ".#..#", "..#..", "....#"]);
        let r = m.regions();
        assert_eq!(r.len(), 3);
        assert_eq!(r.sizes(), &[3, 2, 1]);
        assert_eq!(r.region_of(0, 0), r.region_of(2, 2));
        assert_ne!(r.region_of(4, 0), r.region_of(4, 3));
        assert_eq!(r.region_of(1, 0), None);
    }

    #[test]
    fn boundary_of_a_filled_square_is_its_ring() {
        let m = matte_from(&["#####"; 5]);
        assert_eq!(m.boundary_pixels().len(), 16);
        assert_eq!(m.count(), 25);
    }

    #[test]
    fn iou_and_chamfer_of_shifted_squares() {
        let a = matte_from(&["######..", "######..", "######..", "######.."]);
        let b = matte_from(&["..######", "..######", "..######", "..######"]);
        assert!((a.iou(&b) - 16.0 / 32.0).abs() < 1e-12);
        assert_eq!(a.chamfer_distance(&a), 0.0);
        // Brute force over the boundary pixels gives the same value as the distance field.
        let (pa, pb) = (a.boundary_pixels(), b.boundary_pixels());
        let directed = |from: &[(u32, u32)], to: &[(u32, u32)]| {
            from.iter()
                .map(|&(x, y)| {
                    to.iter()
                        .map(|&(u, v)| {
                            ((x as f64 - u as f64).powi(2) + (y as f64 - v as f64).powi(2)).sqrt()
                        })
                        .fold(f64::INFINITY, f64::min)
                })
                .sum::<f64>()
                / from.len() as f64
        };
        let want = 0.5 * (directed(&pa, &pb) + directed(&pb, &pa));
        assert!((a.chamfer_distance(&b) - want).abs() < 1e-9, "{want}");
        assert!(want > 0.5);
        assert_eq!(a.chamfer_distance(&Matte::new(8, 4)), f64::INFINITY);
    }

    #[test]
    fn wide_rows_pack_across_words() {
        let mut m = Matte::new(130, 2);
        m.set(0, 1, true);
        m.set(64, 1, true);
        m.set(129, 0, true);
        assert!(m.get(64, 1) && m.get(129, 0) && !m.get(65, 1));
        assert_eq!(m.count(), 3);
        m.set(64, 1, false);
        assert_eq!(m.count(), 2);
    }
}
