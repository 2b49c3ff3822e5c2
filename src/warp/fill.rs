//! The triangle scan converter behind [`warp`](super::warp): each grid cell is two
//! triangles, each triangle one constant inverse affine map from destination pixels to
//! source texels, walked scanline by scanline with fixed-point source coordinates.
//!
//! Fill rule: a pixel belongs to a triangle when its centre lies inside, or on a top or
//! left edge. Every edge's crossing of a scanline is computed by one expression from its two
//! endpoints ordered by y, identically in both triangles that share it, so shared edges
//! have neither seams nor pixels drawn twice.

use std::ops::Range;

use glam::{DVec2, Vec2};

use super::source::{CellKind, WarpSource};
use super::texel::bilinear;

/// Fractional bits of the source coordinates stepped along a scanline (16.16 fixed point).
const STEP_BITS: u32 = 16;
/// Fractional bits of a sample position: 1/64 texel, the precision of the bilinear
/// weights (what the vector kernels can multiply in bytes).
pub(crate) const SUB_BITS: u32 = 6;
/// Shift from stepping precision down to sample precision.
pub(crate) const TO_SUB: u32 = STEP_BITS - SUB_BITS;
/// Rounds the stepped coordinate to the nearest 1/64 texel, so maps that are exact up to
/// float noise (identity, integer shifts) sample texel centres exactly.
pub(crate) const SUB_ROUND: i32 = 1 << (TO_SUB - 1);

/// Source coordinates along one span: texel sample position (texel `i`'s centre at `i`)
/// of the span's first pixel and its step per pixel, in 16.16 fixed point. The scalar
/// and vector kernels step and round identically, so they sample identically.
pub(crate) struct SpanSampler<'a> {
    texels: &'a [u32],
    stride: usize,
    u: i32,
    v: i32,
    du: i32,
    dv: i32,
    /// Clamp box in 1/64 texels: `[u_min, v_min, u_max, v_max]`.
    clamp: [i32; 4],
}

impl SpanSampler<'_> {
    /// The next pixel's bilinear sample (packed premultiplied RGBA8). With `CLAMP`, the
    /// position is first held inside the cell's box; without, the caller has checked the
    /// whole span with [`Self::span_inside`].
    #[inline(always)]
    pub(crate) fn next<const CLAMP: bool>(&mut self) -> u32 {
        // Wrapping: a near-degenerate triangle may step far outside any picture; such
        // spans take the `CLAMP` path, and checked spans never come near overflow.
        let mut tu = self.u.wrapping_add(SUB_ROUND) >> TO_SUB;
        let mut tv = self.v.wrapping_add(SUB_ROUND) >> TO_SUB;
        if CLAMP {
            tu = tu.clamp(self.clamp[0], self.clamp[2]);
            tv = tv.clamp(self.clamp[1], self.clamp[3]);
        }
        self.u = self.u.wrapping_add(self.du);
        self.v = self.v.wrapping_add(self.dv);
        let i = (tv >> SUB_BITS) as usize * self.stride + (tu >> SUB_BITS) as usize;
        let frac = (1 << SUB_BITS) - 1;
        let t = self.texels;
        let (top, bottom) = (&t[i..i + 2], &t[i + self.stride..i + self.stride + 2]);
        bilinear(
            top[0],
            top[1],
            bottom[0],
            bottom[1],
            (tu & frac) as u32,
            (tv & frac) as u32,
        )
    }

    /// The texels sampled from (row-major, `stride` per row).
    pub(crate) fn texels(&self) -> &[u32] {
        self.texels
    }

    /// Texels per texture row.
    pub(crate) fn stride(&self) -> usize {
        self.stride
    }

    /// The clamp box in 1/64 texels: `[u_min, v_min, u_max, v_max]`.
    pub(crate) fn clamp_box(&self) -> [i32; 4] {
        self.clamp
    }

    /// The first pixel's position and the step per pixel, 16.16: `[u, v, du, dv]`.
    pub(crate) fn steps(&self) -> [i32; 4] {
        [self.u, self.v, self.du, self.dv]
    }

    /// Whether every sample of a span of `n` pixels lies inside the clamp box (the map is
    /// affine, so checking both ends suffices).
    pub(crate) fn span_inside(&self, n: usize) -> bool {
        let last = n as i64 - 1;
        let at = |start: i32, step: i32| {
            (start as i64 + step as i64 * last + SUB_ROUND as i64) >> TO_SUB
        };
        let first = |start: i32| (start as i64 + SUB_ROUND as i64) >> TO_SUB;
        let inside = |t: i64, lo: i32, hi: i32| (lo as i64..=hi as i64).contains(&t);
        inside(first(self.u), self.clamp[0], self.clamp[2])
            && inside(first(self.v), self.clamp[1], self.clamp[3])
            && inside(at(self.u, self.du), self.clamp[0], self.clamp[2])
            && inside(at(self.v, self.dv), self.clamp[1], self.clamp[3])
    }
}

/// Where spans go: a blend mode over some destination buffer.
pub(crate) trait SpanWriter {
    /// Destination width in pixels and the rows it holds (all of a frame's, or one band's:
    /// nothing is drawn outside them).
    fn bounds(&self) -> (usize, Range<usize>);
    /// Fills pixels `x0..x1` of row `y`, drawing samples from `s` in order.
    fn span(&mut self, y: usize, x0: usize, x1: usize, s: &mut SpanSampler, kind: CellKind);
    /// Hints that pixels `x0..x1` of rows `y0..y1` (already clipped) are drawn next.
    fn prefetch(&self, y0: usize, y1: usize, x0: usize, x1: usize);
}

/// Asks the cache for the lines holding `bytes`, to be written soon.
#[inline(always)]
pub(crate) fn prefetch_bytes<T>(bytes: &[T]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_ET0, _mm_prefetch};
        let (start, len) = (bytes.as_ptr() as *const i8, std::mem::size_of_val(bytes));
        let mut offset = 0;
        while offset < len + 63 {
            // SAFETY: a prefetch is only a hint; the addresses stay within (or one line
            // past the end of) the slice and are never dereferenced.
            unsafe {
                _mm_prefetch::<_MM_HINT_ET0>(start.wrapping_add(offset.min(len.saturating_sub(1))))
            };
            offset += 64;
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = bytes;
}

/// Draws every non-empty cell of `source` with its vertices moved to `vertex(index)`.
///
/// Always inlined, so that [`rasterize_avx2`](super::simd) compiles the whole scan
/// conversion, span setup included, with the vector kernels inlined into it.
#[inline(always)]
pub(crate) fn rasterize<W: SpanWriter>(
    source: &WarpSource,
    vertex: impl Fn(usize) -> Vec2,
    out: &mut W,
) {
    let grid = source.grid();
    let per_row = grid.vertices_per_row();
    let to_texel = source.origin.as_dvec2() + 0.5;
    let (_, rows) = out.bounds();
    for row in 0..grid.rows() {
        for col in 0..grid.cols() {
            let kind = source.cells[(row * grid.cols() + col) as usize];
            if kind == CellKind::Empty {
                continue;
            }
            let i00 = row as usize * per_row + col as usize;
            if col + 1 < grid.cols() {
                prefetch_cell(source, col + 1, row);
                prefetch_destination(
                    out,
                    [i00 + 1, i00 + 2, i00 + per_row + 1, i00 + per_row + 2].map(&vertex),
                );
            }
            let corners = [i00, i00 + 1, i00 + per_row + 1, i00 + per_row];
            let dst = corners.map(|i| vertex(i).as_dvec2());
            if outside_rows(&dst, &rows) {
                continue;
            }
            let src = [(0, 0), (1, 0), (1, 1), (0, 1)]
                .map(|(dc, dr)| grid.vertex(col + dc, row + dr).as_dvec2() - to_texel);
            let cell = Cell {
                source,
                kind,
                clamp: clamp_box(source.sample_box(col, row)),
            };
            cell.triangle([dst[0], dst[1], dst[2]], [src[0], src[1], src[2]], out);
            cell.triangle([dst[0], dst[2], dst[3]], [src[0], src[2], src[3]], out);
        }
    }
}

/// A clamp box in texel sample coordinates as 1/64 texels, rounded inward.
#[inline(always)]
pub(crate) fn clamp_box([x0, y0, x1, y1]: [f64; 4]) -> [i32; 4] {
    let sub = (1 << SUB_BITS) as f64;
    [
        (x0 * sub).ceil() as i32,
        (y0 * sub).ceil() as i32,
        (x1 * sub).floor() as i32,
        (y1 * sub).floor() as i32,
    ]
}

/// Whether a cell with corners `dst` covers no pixel centre of rows `rows`: every corner is
/// above the first row's centre or below the last one's (a band drawn by another thread).
/// NaN corners are left to the triangle setup, which skips them.
#[inline(always)]
pub(crate) fn outside_rows(dst: &[DVec2; 4], rows: &Range<usize>) -> bool {
    let above = dst.iter().all(|p| p.y - 0.5 <= rows.start as f64);
    let below = dst.iter().all(|p| p.y - 0.5 > rows.end as f64 - 1.0);
    above || below
}

/// Asks the cache for the texels of cell `(col, row)` while the previous cell is drawn:
/// the first touch of each texture line would otherwise stall the sampling loop.
#[inline(always)]
pub(crate) fn prefetch_cell(source: &WarpSource, col: u32, row: u32) {
    prefetch_texels(source, source.sample_box(col, row));
}

/// Asks the cache for the texels of `source` that samples inside `sample_box` (texel
/// sample coordinates, inside the texture) read: both taps of every row and column.
#[inline(always)]
pub(crate) fn prefetch_texels(source: &WarpSource, sample_box: [f64; 4]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let [x0, y0, x1, y1] = sample_box;
        let (x0, x1) = (x0 as usize, x1 as usize + 1);
        for y in y0 as usize..=y1 as usize + 1 {
            let line = &source.texels[y * source.stride + x0..=y * source.stride + x1];
            for chunk in line.chunks(16) {
                // SAFETY: a prefetch is a hint; the address is inside the texture anyway.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(chunk.as_ptr() as *const i8) };
            }
            // The chunks may start mid-line: also touch the line holding the last texel.
            // SAFETY: as above.
            unsafe {
                _mm_prefetch::<_MM_HINT_T0>(&line[line.len() - 1] as *const u32 as *const i8)
            };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (source, sample_box);
}

/// Hints the writer about the destination box of the cell with corners `corners`.
#[inline(always)]
fn prefetch_destination<W: SpanWriter>(out: &W, corners: [Vec2; 4]) {
    let (w, rows) = out.bounds();
    if let Some([y0, y1, x0, x1]) = destination_box(w, &rows, corners) {
        out.prefetch(y0, y1, x0, x1);
    }
}

/// The pixels `[y0, y1, x0, x1]` (end exclusive) of a destination `w` wide holding rows
/// `rows` that the cell with corners `corners` may touch; `None` when none.
#[inline(always)]
pub(crate) fn destination_box(
    w: usize,
    rows: &Range<usize>,
    corners: [Vec2; 4],
) -> Option<[usize; 4]> {
    let lo = corners.iter().fold(Vec2::INFINITY, |m, c| m.min(*c));
    let hi = corners.iter().fold(Vec2::NEG_INFINITY, |m, c| m.max(*c));
    // `as` saturates (NaN gives 0), so wild corners give an empty or clipped box.
    let (x0, y0) = (
        (lo.x.max(0.0) as usize).min(w),
        (lo.y.max(0.0) as usize).clamp(rows.start, rows.end),
    );
    let (x1, y1) = (
        (hi.x.max(0.0) as usize).saturating_add(1).min(w),
        (hi.y.max(0.0) as usize)
            .saturating_add(1)
            .clamp(rows.start, rows.end),
    );
    (x0 < x1 && y0 < y1).then_some([y0, y1, x0, x1])
}

/// What the two triangles of one cell share.
struct Cell<'a> {
    source: &'a WarpSource,
    kind: CellKind,
    clamp: [i32; 4],
}

impl Cell<'_> {
    /// Scan-converts the destination triangle `dst`, sampling the source triangle `src`
    /// (texel sample coordinates) through the affine map between them.
    #[inline(always)]
    fn triangle<W: SpanWriter>(&self, dst: [DVec2; 3], src: [DVec2; 3], out: &mut W) {
        let Some(map) = TexelMap::new(&dst, &src) else {
            return;
        };
        let (w, rows) = out.bounds();
        for (y, x0, x1) in TriangleSpans::new(dst, w, &rows) {
            let mut s = map.sampler(&self.source.texels, self.source.stride, self.clamp, x0, y);
            out.span(y, x0, x1, &mut s, self.kind);
        }
    }
}

/// The inverse affine map of one destination triangle onto its source triangle: the
/// texel sample position of pixel `(x, y)`'s centre is `u00 + dudx * x + dudy * y` (and
/// likewise `v`), in 32.32 fixed point so a span's start costs two integer multiply-adds.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TexelMap {
    u00: i64,
    dudx: i64,
    dudy: i64,
    v00: i64,
    dvdx: i64,
    dvdy: i64,
    /// The per-pixel steps in 16.16.
    du: i32,
    dv: i32,
}

impl TexelMap {
    /// The map taking destination triangle `dst` (pixels) onto `src` (texel sample
    /// coordinates); `None` for a degenerate (or non-finite) triangle, which covers no
    /// pixel centre.
    #[inline(always)]
    pub(crate) fn new(dst: &[DVec2; 3], src: &[DVec2; 3]) -> Option<TexelMap> {
        let (e1, e2) = (dst[1] - dst[0], dst[2] - dst[0]);
        let det = e1.perp_dot(e2);
        if det.is_nan() || det.abs() <= 1e-9 {
            return None;
        }
        let (f1, f2) = (src[1] - src[0], src[2] - src[0]);
        let m00 = (f1.x * e2.y - f2.x * e1.y) / det;
        let m01 = (f2.x * e1.x - f1.x * e2.x) / det;
        let m10 = (f1.y * e2.y - f2.y * e1.y) / det;
        let m11 = (f2.y * e1.x - f1.y * e2.x) / det;
        let u00 = m00 * (0.5 - dst[0].x) + m01 * (0.5 - dst[0].y) + src[0].x;
        let v00 = m10 * (0.5 - dst[0].x) + m11 * (0.5 - dst[0].y) + src[0].y;
        let (u00, dudx, dudy) = (to_32_32(u00), to_32_32(m00), to_32_32(m01));
        let (v00, dvdx, dvdy) = (to_32_32(v00), to_32_32(m10), to_32_32(m11));
        Some(TexelMap {
            u00,
            dudx,
            dudy,
            v00,
            dvdx,
            dvdy,
            du: to_16_16(dudx),
            dv: to_16_16(dvdx),
        })
    }

    /// The sampler of the span starting at pixel `(x0, y)` over `texels` (`stride` per
    /// row), held inside `clamp` (1/64 texels).
    #[inline(always)]
    pub(crate) fn sampler<'a>(
        &self,
        texels: &'a [u32],
        stride: usize,
        clamp: [i32; 4],
        x0: usize,
        y: usize,
    ) -> SpanSampler<'a> {
        let (x, yi) = (x0 as i64, y as i64);
        SpanSampler {
            texels,
            stride,
            u: to_16_16(
                self.u00
                    .wrapping_add(self.dudx.wrapping_mul(x))
                    .wrapping_add(self.dudy.wrapping_mul(yi)),
            ),
            v: to_16_16(
                self.v00
                    .wrapping_add(self.dvdx.wrapping_mul(x))
                    .wrapping_add(self.dvdy.wrapping_mul(yi)),
            ),
            du: self.du,
            dv: self.dv,
            clamp,
        }
    }
}

/// The scanline runs `(y, x0, x1)` of pixels of rows `rows` (and columns `0..w`) whose
/// centres a destination triangle covers under the top-left fill rule, top to bottom.
///
/// An iterator rather than a callback: a closure would not inherit the vector
/// instruction set of the rasterizer it is defined in, and the span kernels it calls
/// would then not inline.
pub(crate) struct TriangleSpans {
    /// The corners sorted by y.
    v: [DVec2; 3],
    long: Edge,
    upper: Edge,
    lower: Edge,
    y: usize,
    y_end: usize,
    w: usize,
}

impl TriangleSpans {
    /// The runs of triangle `dst` within `w` columns and rows `rows`.
    #[inline(always)]
    pub(crate) fn new(dst: [DVec2; 3], w: usize, rows: &Range<usize>) -> TriangleSpans {
        let mut v = dst;
        v.sort_by(|a, b| a.y.total_cmp(&b.y));
        let y_start = ceil_to_int(v[0].y - 0.5).max(rows.start as i64) as usize;
        let y_end = ceil_to_int(v[2].y - 0.5).clamp(rows.start as i64, rows.end as i64) as usize;
        TriangleSpans {
            v,
            long: Edge::new(v[0], v[2]),
            upper: Edge::new(v[0], v[1]),
            lower: Edge::new(v[1], v[2]),
            y: y_start,
            y_end,
            w,
        }
    }
}

impl Iterator for TriangleSpans {
    type Item = (usize, usize, usize);

    #[inline(always)]
    fn next(&mut self) -> Option<(usize, usize, usize)> {
        while self.y < self.y_end {
            let y = self.y;
            self.y += 1;
            let yc = y as f64 + 0.5;
            let xa = self.long.x_at(yc);
            let xb = if yc < self.v[1].y {
                self.upper.x_at(yc)
            } else {
                self.lower.x_at(yc)
            };
            let x0 = ceil_to_int(xa.min(xb) - 0.5).max(0) as usize;
            let x1 = ceil_to_int(xa.max(xb) - 0.5).clamp(0, self.w as i64) as usize;
            if x0 < x1 {
                return Some((y, x0, x1));
            }
        }
        None
    }
}

/// `ceil(x)` as an integer without a libm call (the baseline x86-64 target has no
/// rounding instruction); saturating, NaN gives 0.
fn ceil_to_int(x: f64) -> i64 {
    let t = x as i64;
    t + ((t as f64) < x) as i64
}

/// `x` in 32.32 fixed point, rounded; saturating.
fn to_32_32(x: f64) -> i64 {
    let t = x * (1u64 << 32) as f64 + 0.5;
    let i = t as i64;
    i - ((i as f64) > t) as i64
}

/// 32.32 to 16.16 fixed point, rounded; saturating (such values only reach clamped spans).
fn to_16_16(x: i64) -> i32 {
    (x.saturating_add(1 << 15) >> 16).clamp(i32::MIN as i64, i32::MAX as i64) as i32
}

/// A triangle edge with its endpoints ordered by y, so both triangles sharing it compute
/// bit-identical crossings.
struct Edge {
    top: DVec2,
    dx_dy: f64,
}

impl Edge {
    fn new(a: DVec2, b: DVec2) -> Edge {
        let (top, bottom) = if (a.y, a.x) <= (b.y, b.x) {
            (a, b)
        } else {
            (b, a)
        };
        Edge {
            top,
            dx_dy: (bottom.x - top.x) / (bottom.y - top.y),
        }
    }

    /// The edge's x at height `y` (only asked strictly within its y range).
    fn x_at(&self, y: f64) -> f64 {
        self.top.x + (y - self.top.y) * self.dx_dy
    }
}
