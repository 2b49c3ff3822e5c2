//! Where warped pixels go: premultiplied "over" into a canvas (or a band of one).

use std::ops::Range;

use glam::{Affine2, Vec2};

use super::fill::{SpanSampler, SpanWriter, prefetch_bytes, rasterize};
use super::source::{CellKind, WarpSource};
use super::texel::{over, over_pixel, pack, spread};
use crate::raster::{Pixmap, RowsMut};

/// How a warp combines its pixels with the destination.
#[derive(Debug)]
pub enum Blend<'a> {
    /// Premultiplied "over" onto a canvas (a layer drawn in painter's order).
    Over(&'a mut Pixmap),
    /// [`Blend::Over`] onto a band of a frame: only the band's rows are drawn.
    OverRows(RowsMut<'a>),
}

/// Warps `source` with its grid vertices moved to `dst_vertices` (row-major, one per
/// vertex of `source.grid()`, in destination pixels, any view transform already applied)
/// and blends the result into the destination. Allocates nothing.
///
/// Panics when `dst_vertices` does not have one position per grid vertex (a caller bug).
pub fn warp(source: &WarpSource, dst_vertices: &[Vec2], into: Blend) {
    assert_eq!(
        dst_vertices.len(),
        source.grid().vertex_count(),
        "one destination position per grid vertex"
    );
    draw(source, |i| dst_vertices[i], into);
}

/// Draws `source` moved rigidly by `transform` (source pixels to destination pixels): the
/// fast path for a background scaled, rotated or shifted into the output, usually built
/// with [`WarpSource::whole`] so the whole picture is one affine map.
pub fn warp_affine(source: &WarpSource, transform: Affine2, into: Blend) {
    let grid = *source.grid();
    let per_row = grid.vertices_per_row();
    draw(
        source,
        |i| {
            let (col, row) = ((i % per_row) as u32, (i / per_row) as u32);
            transform.transform_point2(grid.vertex(col, row))
        },
        into,
    );
}

/// Composites a premultiplied layer buffer over a canvas of the same size.
///
/// Panics when the sizes differ (a caller bug).
pub fn composite_over(layer: &Pixmap, canvas: &mut Pixmap) {
    assert_eq!(
        (layer.width(), layer.height()),
        (canvas.width(), canvas.height()),
        "layer and canvas differ in size"
    );
    let src_px = layer.data().chunks_exact(4);
    for (s, d) in src_px.zip(canvas.data_mut().chunks_exact_mut(4)) {
        match s[3] {
            0 => {}
            255 => d.copy_from_slice(s),
            _ => {
                let src = spread(u32::from_le_bytes([s[0], s[1], s[2], s[3]]));
                let dst = spread(u32::from_le_bytes([d[0], d[1], d[2], d[3]]));
                d.copy_from_slice(&pack(over(src, dst)).to_le_bytes());
            }
        }
    }
}

/// Which span kernels draw: the widest this CPU runs, or the portable ones.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kernel {
    /// Portable integer code, one pixel at a time.
    Scalar,
    /// Eight pixels per step (x86-64 with AVX2).
    Avx2,
    /// Sixteen pixels per step (x86-64 with AVX-512 F and BW).
    Avx512,
}

impl Kernel {
    /// The fastest kernel this CPU runs (feature detection is cached by `std`).
    pub(crate) fn best() -> Kernel {
        #[cfg(target_arch = "x86_64")]
        {
            if super::simd512::preferred() {
                return Kernel::Avx512;
            }
            if super::simd::available() {
                return Kernel::Avx2;
            }
        }
        Kernel::Scalar
    }
}

fn draw(source: &WarpSource, vertex: impl Fn(usize) -> Vec2, into: Blend) {
    draw_with(source, vertex, into, Kernel::best());
}

/// [`draw`] with a chosen kernel (tests compare them); `kernel` must run on this CPU.
fn draw_with(source: &WarpSource, vertex: impl Fn(usize) -> Vec2, into: Blend, kernel: Kernel) {
    match into {
        Blend::Over(canvas) => {
            draw_with(source, vertex, Blend::OverRows(canvas.rows_mut()), kernel)
        }
        Blend::OverRows(mut canvas) => {
            let (width, rows) = (canvas.width() as usize, canvas.rows());
            let mut writer = OverWriter {
                data: canvas.data_mut(),
                width,
                rows: rows.start as usize..rows.end as usize,
                kernel,
            };
            run(source, vertex, &mut writer, kernel);
        }
    }
}

/// Scan-converts with the rasterizer compiled for `kernel`'s instruction set, so the
/// writers' kernels inline into it.
fn run<W: SpanWriter>(
    source: &WarpSource,
    vertex: impl Fn(usize) -> Vec2,
    out: &mut W,
    kernel: Kernel,
) {
    // SAFETY: a vector kernel is only chosen when `Kernel::best` found it on this CPU.
    #[cfg(target_arch = "x86_64")]
    match kernel {
        Kernel::Avx512 => return unsafe { super::simd512::rasterize_avx512(source, vertex, out) },
        Kernel::Avx2 => return unsafe { super::simd::rasterize_avx2(source, vertex, out) },
        Kernel::Scalar => {}
    }
    rasterize(source, vertex, out);
}

struct OverWriter<'a> {
    /// The rows `rows` of the canvas.
    data: &'a mut [u8],
    width: usize,
    rows: Range<usize>,
    /// Which span kernels run (always one this CPU has).
    kernel: Kernel,
}

impl SpanWriter for OverWriter<'_> {
    fn bounds(&self) -> (usize, Range<usize>) {
        (self.width, self.rows.clone())
    }

    #[inline(always)]
    fn span(&mut self, y: usize, x0: usize, x1: usize, s: &mut SpanSampler, kind: CellKind) {
        let at = (y - self.rows.start) * self.width;
        let row = &mut self.data[(at + x0) * 4..(at + x1) * 4];
        let opaque = kind == CellKind::Opaque;
        // SAFETY: a vector kernel is only chosen when this CPU runs it, and then spans are
        // drawn from within the rasterizer compiled for it (see `run`).
        #[cfg(target_arch = "x86_64")]
        match self.kernel {
            Kernel::Avx512 => return unsafe { super::simd512::over_span(row, s, opaque) },
            Kernel::Avx2 => return unsafe { super::simd::over_span(row, s, opaque) },
            Kernel::Scalar => {}
        }
        if s.span_inside(x1 - x0) {
            over_scalar::<false>(row, s, opaque);
        } else {
            over_scalar::<true>(row, s, opaque);
        }
    }

    #[inline(always)]
    fn prefetch(&self, y0: usize, y1: usize, x0: usize, x1: usize) {
        for y in y0..y1 {
            let at = (y - self.rows.start) * self.width;
            prefetch_bytes(&self.data[(at + x0) * 4..(at + x1) * 4]);
        }
    }
}

/// The portable "over" span: `CLAMP` as in [`SpanSampler::next`].
#[inline(always)]
fn over_scalar<const CLAMP: bool>(row: &mut [u8], s: &mut SpanSampler, opaque: bool) {
    if opaque {
        for px in row.chunks_exact_mut(4) {
            px.copy_from_slice(&s.next::<CLAMP>().to_le_bytes());
        }
        return;
    }
    for px in row.chunks_exact_mut(4) {
        over_pixel(spread(s.next::<CLAMP>()), px);
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::warp::{Edges, Grid};

    /// A deterministic premultiplied pattern with transparent, partial and opaque pixels.
    pub(crate) fn pattern(w: u32, h: u32, opaque: bool) -> Pixmap {
        let mut data = Vec::with_capacity((w * h * 4) as usize);
        for y in 0..h {
            for x in 0..w {
                let a = if opaque {
                    255
                } else {
                    match (x * 7 + y * 13) % 5 {
                        0 => 0,
                        1 | 2 => 255,
                        _ => ((x * 31 + y * 17) % 256) as u8,
                    }
                };
                let c = |k: u32| ((x * k + y * (k + 3)) % 256) as u8;
                data.extend_from_slice(&[c(3), c(5), c(11), a]);
            }
        }
        Pixmap::from_straight(w, h, data).unwrap()
    }

    pub(crate) fn full_grid(p: &Pixmap, cells: u32) -> Grid {
        let size = Vec2::new(p.width() as f32, p.height() as f32);
        Grid::new(Vec2::ZERO, size, cells, cells).unwrap()
    }

    pub(crate) fn moved(grid: &Grid, f: impl Fn(Vec2) -> Vec2) -> Vec<Vec2> {
        grid.vertices().map(f).collect()
    }

    #[test]
    fn the_identity_warp_reproduces_the_source_exactly() {
        let src = pattern(97, 61, false);
        let grid = Grid::over_alpha(&src, 50, 50, Grid::DEFAULT_MARGIN).unwrap();
        let source = WarpSource::new(&src, grid, Edges::Transparent);
        let mut canvas = Pixmap::new(97, 61);
        warp(&source, &moved(&grid, |v| v), Blend::Over(&mut canvas));
        assert_eq!(canvas, src);
    }

    #[test]
    fn an_integer_shift_moves_pixels_exactly() {
        let src = pattern(64, 48, false);
        let grid = Grid::over_alpha(&src, 7, 5, Grid::DEFAULT_MARGIN).unwrap();
        let source = WarpSource::new(&src, grid, Edges::Transparent);
        let mut canvas = Pixmap::new(80, 40);
        let shift = Vec2::new(9.0, -4.0);
        warp(
            &source,
            &moved(&grid, |v| v + shift),
            Blend::Over(&mut canvas),
        );
        for y in 0..40 {
            for x in 0..80 {
                let (sx, sy) = (x as i32 - 9, y as i32 + 4);
                let want = if (0..64).contains(&sx) && (0..48).contains(&sy) {
                    src.pixel(sx as u32, sy as u32)
                } else {
                    [0; 4]
                };
                assert_eq!(canvas.pixel(x, y), want, "pixel ({x}, {y})");
            }
        }
    }

    /// A smooth fold-free swirl about the picture's centre: rotation falls off with radius.
    pub(crate) fn swirl(centre: Vec2, radius: f32, turn: f32) -> impl Fn(Vec2) -> Vec2 {
        move |p| {
            let d = p - centre;
            let angle = turn * (-d.length_squared() / (radius * radius)).exp();
            centre + Vec2::from_angle(angle).rotate(d)
        }
    }

    fn inside_polygon(p: Vec2, poly: &[Vec2]) -> bool {
        let mut inside = false;
        for (i, a) in poly.iter().enumerate() {
            let b = poly[(i + 1) % poly.len()];
            if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y) {
                inside = !inside;
            }
        }
        inside
    }

    fn distance_to_polygon(p: Vec2, poly: &[Vec2]) -> f32 {
        (0..poly.len())
            .map(|i| {
                let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
                let t = ((p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
                p.distance(a + (b - a) * t)
            })
            .fold(f32::INFINITY, f32::min)
    }

    /// Counts how many times each pixel is drawn.
    struct HitCounter {
        width: usize,
        height: usize,
        hits: Vec<u32>,
    }

    impl SpanWriter for HitCounter {
        fn bounds(&self) -> (usize, Range<usize>) {
            (self.width, 0..self.height)
        }

        fn span(&mut self, y: usize, x0: usize, x1: usize, s: &mut SpanSampler, _: CellKind) {
            for hit in &mut self.hits[y * self.width + x0..y * self.width + x1] {
                s.next::<true>();
                *hit += 1;
            }
        }

        fn prefetch(&self, _: usize, _: usize, _: usize, _: usize) {}
    }

    #[test]
    fn a_smooth_warp_hits_every_pixel_inside_its_hull_exactly_once() {
        let src = pattern(120, 90, true);
        let grid = full_grid(&src, 12);
        // Extended edges keep every sample opaque, so the alpha lane counts hits exactly.
        let source = WarpSource::new(&src, grid, Edges::Extend);
        let field = swirl(Vec2::new(70.0, 50.0), 40.0, 0.9);
        let dst = moved(&grid, |v| field(v) + Vec2::new(5.0, 7.0));
        let mut hits = HitCounter {
            width: 140,
            height: 110,
            hits: vec![0; 140 * 110],
        };
        rasterize(&source, |i| dst[i], &mut hits);
        let n = grid.vertices_per_row();
        let rows = grid.rows() as usize;
        let mut hull: Vec<Vec2> = (0..n).map(|c| dst[c]).collect();
        hull.extend((1..=rows).map(|r| dst[r * n + n - 1]));
        hull.extend((0..n - 1).rev().map(|c| dst[rows * n + c]));
        hull.extend((1..rows).rev().map(|r| dst[r * n]));
        let mut checked = 0;
        for y in 0..110 {
            for x in 0..140 {
                let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                if distance_to_polygon(p, &hull) < 1e-3 {
                    continue;
                }
                let want = inside_polygon(p, &hull) as u32;
                assert_eq!(hits.hits[y * 140 + x], want, "pixel ({x}, {y})");
                checked += 1;
            }
        }
        assert!(checked > 140 * 110 - 200);

        let mut canvas = Pixmap::new(140, 110);
        warp(&source, &dst, Blend::Over(&mut canvas));
        for y in 0..110u32 {
            for x in 0..140u32 {
                let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                if inside_polygon(p, &hull) && distance_to_polygon(p, &hull) > 1e-3 {
                    assert_eq!(canvas.alpha(x, y), 255, "hole at ({x}, {y})");
                }
            }
        }
    }

    #[test]
    fn a_quarter_turn_of_a_whole_picture_is_a_pixel_exact_rotation() {
        let src = pattern(30, 20, false);
        let source = WarpSource::whole(&src, Edges::Transparent);
        // (x, y) -> (20 - y, x): the picture turned 90 degrees clockwise into a 20 x 30 frame.
        let turn = Affine2::from_cols(
            Vec2::new(0.0, 1.0),
            Vec2::new(-1.0, 0.0),
            Vec2::new(20.0, 0.0),
        );
        let mut canvas = Pixmap::new(20, 30);
        warp_affine(&source, turn, Blend::Over(&mut canvas));
        for y in 0..20 {
            for x in 0..30 {
                assert_eq!(
                    canvas.pixel(19 - y, x),
                    src.pixel(x, y),
                    "source ({x}, {y})"
                );
            }
        }
    }

    #[test]
    fn a_scaled_background_with_extended_edges_stays_opaque_to_the_border() {
        let src = pattern(40, 30, true);
        let source = WarpSource::whole(&src, Edges::Extend);
        let mut canvas = Pixmap::new(103, 77);
        let scale = Affine2::from_scale(Vec2::new(103.0 / 40.0, 77.0 / 30.0));
        warp_affine(&source, scale, Blend::Over(&mut canvas));
        assert!(canvas.data().chunks_exact(4).all(|p| p[3] == 255));
        // The corners sample only the (extended) corner texels.
        assert_eq!(canvas.pixel(0, 0), src.pixel(0, 0));
        assert_eq!(canvas.pixel(102, 76), src.pixel(39, 29));
    }

    #[test]
    fn over_and_composite_follow_the_premultiplied_formula() {
        let layer = pattern(16, 16, false);
        let background = pattern(16, 16, true);
        let mut canvas = background.clone();
        composite_over(&layer, &mut canvas);
        let mut warped = background.clone();
        let source = WarpSource::new(&layer, full_grid(&layer, 3), Edges::Transparent);
        let dst: Vec<Vec2> = source.grid().vertices().collect();
        warp(&source, &dst, Blend::Over(&mut warped));
        for ((s, b), (c, w)) in layer
            .data()
            .chunks_exact(4)
            .zip(background.data().chunks_exact(4))
            .zip(
                canvas
                    .data()
                    .chunks_exact(4)
                    .zip(warped.data().chunks_exact(4)),
            )
        {
            for k in 0..4 {
                let want = s[k] as f64 + b[k] as f64 * (255 - s[3]) as f64 / 255.0;
                assert!(
                    (c[k] as f64 - want).abs() <= 0.5 + 1e-9,
                    "{s:?} over {b:?}: {c:?}"
                );
            }
            assert_eq!(c, w, "warping by the identity composites the same");
        }
    }

    /// A `w` x `h` picture with an opaque disc of radius `r` at `centre`, its edge
    /// antialiased by coverage.
    pub(crate) fn disc(w: u32, h: u32, centre: Vec2, r: f32, rgb: [u8; 3]) -> Pixmap {
        let mut data = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let d = (Vec2::new(x as f32 + 0.5, y as f32 + 0.5) - centre).length() - r;
                let a = ((0.5 - d).clamp(0.0, 1.0) * 255.0).round() as u8;
                data.extend_from_slice(&[rgb[0], rgb[1], rgb[2], a]);
            }
        }
        Pixmap::from_straight(w, h, data).unwrap()
    }

    #[test]
    fn wild_vertex_positions_draw_without_panicking() {
        let src = pattern(20, 20, false);
        let grid = full_grid(&src, 4);
        let source = WarpSource::new(&src, grid, Edges::Transparent);
        let mut canvas = Pixmap::new(32, 32);
        let wild = [f32::NAN, f32::INFINITY, -1e12, 1e12, 3e-7, 16.0, -5.0];
        let dst: Vec<Vec2> = (0..grid.vertex_count())
            .map(|i| Vec2::new(wild[i % 7], wild[(i * 3 + 1) % 7]) + Vec2::splat(i as f32 * 0.37))
            .collect();
        warp(&source, &dst, Blend::Over(&mut canvas));
        // A sliver: every vertex on one line except one a hair off it.
        let mut sliver: Vec<Vec2> = (0..grid.vertex_count())
            .map(|i| Vec2::new(i as f32, i as f32))
            .collect();
        sliver[7].x += 1e-4;
        warp(&source, &sliver, Blend::Over(&mut canvas));
    }

    /// Draws with the vector kernels on or off.
    pub(crate) fn warp_with(source: &WarpSource, dst: &[Vec2], into: Blend, kernel: Kernel) {
        draw_with(source, |i| dst[i], into, kernel);
    }

    /// Every kernel this CPU runs, the portable one first.
    pub(crate) fn kernels() -> Vec<Kernel> {
        let mut all = vec![Kernel::Scalar];
        #[cfg(target_arch = "x86_64")]
        {
            if crate::warp::simd::available() {
                all.push(Kernel::Avx2);
            }
            if crate::warp::simd512::available() {
                all.push(Kernel::Avx512);
            }
        }
        all
    }

    #[test]
    fn the_scalar_kernels_reproduce_shifts_exactly_too() {
        let src = pattern(64, 48, false);
        let grid = Grid::over_alpha(&src, 7, 5, Grid::DEFAULT_MARGIN).unwrap();
        let source = WarpSource::new(&src, grid, Edges::Transparent);
        for shift in [Vec2::ZERO, Vec2::new(-3.0, 2.0)] {
            let dst = moved(&grid, |v| v + shift);
            let mut canvas = Pixmap::new(64, 48);
            warp_with(&source, &dst, Blend::Over(&mut canvas), Kernel::Scalar);
            for y in 0..48 {
                for x in 0..64 {
                    let (sx, sy) = (x as i32 - shift.x as i32, y as i32 - shift.y as i32);
                    let want = if (0..64).contains(&sx) && (0..48).contains(&sy) {
                        src.pixel(sx as u32, sy as u32)
                    } else {
                        [0; 4]
                    };
                    assert_eq!(canvas.pixel(x, y), want, "over, pixel ({x}, {y})");
                }
            }
        }
    }

    /// A patterned picture on a larger opaque background, with its grid moved by a swirl
    /// and a fractional shift: the kernel and band comparisons draw it.
    pub(crate) fn swirled_pattern() -> (Pixmap, WarpSource, Vec<Vec2>) {
        let src = pattern(150, 110, false);
        let grid = Grid::over_alpha(&src, 9, 7, Grid::DEFAULT_MARGIN).unwrap();
        let source = WarpSource::new(&src, grid, Edges::Transparent);
        let field = swirl(Vec2::new(80.0, 60.0), 50.0, 0.7);
        let dst = moved(&grid, |v| field(v) + Vec2::new(6.3, 4.1));
        (pattern(170, 130, true), source, dst)
    }

    #[test]
    fn vector_and_scalar_kernels_agree_on_a_swirl() {
        let kernels = kernels();
        if kernels.len() == 1 {
            eprintln!("skipping: this CPU runs only the scalar kernels");
            return;
        }
        let (background, source, dst) = swirled_pattern();
        let mut results = Vec::new();
        for &kernel in &kernels {
            let mut canvas = background.clone();
            warp_with(&source, &dst, Blend::Over(&mut canvas), kernel);
            results.push((kernel, canvas));
        }
        let (_, scalar_over) = &results[0];
        assert_ne!(scalar_over, &background, "the warp drew something");
        for (kernel, over) in &results[1..] {
            // All kernels step and round identically.
            assert_eq!(over, scalar_over, "{kernel:?} over differs");
        }
    }

    #[test]
    fn bands_drawn_apart_make_the_same_frame_as_one_whole_draw() {
        let (background, source, dst) = swirled_pattern();
        for kernel in kernels() {
            let mut whole = background.clone();
            warp_with(&source, &dst, Blend::Over(&mut whole), kernel);
            for split in [0, 1, 47, 64, 129, 130] {
                let mut banded = background.clone();
                let (top, bottom) = banded.rows_mut().split_at(split);
                for mut band in [top, bottom] {
                    warp_with(&source, &dst, Blend::OverRows(band.reborrow()), kernel);
                }
                assert!(banded == whole, "{kernel:?}, split at row {split}");
            }
        }
    }
}
