//! The triangle scan converter behind [`warp`](super::warp): each grid cell is two
//! triangles, each triangle one constant inverse affine map from destination pixels to
//! source texels, walked scanline by scanline with fixed-point source coordinates.
//!
//! Fill rule: a pixel belongs to a triangle when its centre lies inside, or on a top or
//! left edge. Every edge's crossing of a scanline is computed by one expression from its two
//! endpoints ordered by y, identically in both triangles that share it, so shared edges
//! have neither seams nor pixels drawn twice.

use glam::{DVec2, Vec2};

use super::source::{CellKind, WarpSource};
use super::texel::bilinear;

/// Fractional bits of the fixed-point source coordinates stepped along a scanline.
const FRAC_BITS: u32 = 32;
/// Shift from stepping precision down to the 8-bit bilinear fraction.
const TO_SUBTEXEL: u32 = FRAC_BITS - 8;
/// Rounds the stepped coordinate to the nearest 1/256 texel, so maps that are exact up
/// to float noise (identity, integer shifts) sample texel centres exactly.
const SUBTEXEL_ROUND: i64 = 1 << (TO_SUBTEXEL - 1);

/// Source coordinates along one span: texel sample position (texel `i`'s centre at `i`)
/// of the span's first pixel and its step per pixel, in 32.32 fixed point.
pub(crate) struct SpanSampler<'a> {
    texels: &'a [u64],
    stride: usize,
    u: i64,
    v: i64,
    du: i64,
    dv: i64,
    /// Clamp box in 1/256 texels: `[u_min, v_min, u_max, v_max]`.
    clamp: [i64; 4],
}

impl SpanSampler<'_> {
    /// The next pixel's bilinear sample (a spread texel). With `CLAMP`, the position is
    /// first held inside the cell's box; without, the caller has checked the whole span.
    #[inline(always)]
    pub(crate) fn next<const CLAMP: bool>(&mut self) -> u64 {
        // Wrapping: a near-degenerate triangle may step far outside any picture; such
        // spans take the `CLAMP` path, and checked spans never come near overflow.
        let mut tu = self.u.wrapping_add(SUBTEXEL_ROUND) >> TO_SUBTEXEL;
        let mut tv = self.v.wrapping_add(SUBTEXEL_ROUND) >> TO_SUBTEXEL;
        if CLAMP {
            tu = tu.clamp(self.clamp[0], self.clamp[2]);
            tv = tv.clamp(self.clamp[1], self.clamp[3]);
        }
        self.u = self.u.wrapping_add(self.du);
        self.v = self.v.wrapping_add(self.dv);
        let i = (tv >> 8) as usize * self.stride + (tu >> 8) as usize;
        let (fx, fy) = ((tu & 255) as u64, (tv & 255) as u64);
        let t = self.texels;
        bilinear(
            t[i],
            t[i + 1],
            t[i + self.stride],
            t[i + self.stride + 1],
            fx,
            fy,
        )
    }

    /// Whether every sample of a span of `n` pixels lies inside the clamp box (the map is
    /// affine, so checking both ends suffices).
    fn span_inside(&self, n: usize) -> bool {
        let last = n as i64 - 1;
        let end = |start: i64, step: i64| {
            step.checked_mul(last)
                .and_then(|d| start.checked_add(d))
                .and_then(|e| e.checked_add(SUBTEXEL_ROUND))
        };
        let inside = |t: Option<i64>, lo: i64, hi: i64| {
            t.is_some_and(|t| (lo..=hi).contains(&(t >> TO_SUBTEXEL)))
        };
        inside(end(self.u, 0), self.clamp[0], self.clamp[2])
            && inside(end(self.v, 0), self.clamp[1], self.clamp[3])
            && inside(end(self.u, self.du), self.clamp[0], self.clamp[2])
            && inside(end(self.v, self.dv), self.clamp[1], self.clamp[3])
    }
}

/// Where spans go: a blend mode over some destination buffer.
pub(crate) trait SpanWriter {
    /// Destination size in pixels.
    fn size(&self) -> (usize, usize);
    /// Fills pixels `x0..x1` of row `y`, drawing samples from `s` in order; `CLAMP` is
    /// passed on to [`SpanSampler::next`].
    fn span<const CLAMP: bool>(
        &mut self,
        y: usize,
        x0: usize,
        x1: usize,
        s: &mut SpanSampler,
        kind: CellKind,
    );
}

/// Draws every non-empty cell of `source` with its vertices moved to `vertex(index)`.
pub(crate) fn rasterize<W: SpanWriter>(
    source: &WarpSource,
    vertex: impl Fn(usize) -> Vec2,
    out: &mut W,
) {
    let grid = source.grid();
    let per_row = grid.vertices_per_row();
    let to_texel = source.origin.as_dvec2() + 0.5;
    for row in 0..grid.rows() {
        for col in 0..grid.cols() {
            let kind = source.cells[(row * grid.cols() + col) as usize];
            if kind == CellKind::Empty {
                continue;
            }
            let i00 = row as usize * per_row + col as usize;
            let corners = [i00, i00 + 1, i00 + per_row + 1, i00 + per_row];
            let dst = corners.map(|i| vertex(i).as_dvec2());
            let src = [(0, 0), (1, 0), (1, 1), (0, 1)]
                .map(|(dc, dr)| grid.vertex(col + dc, row + dr).as_dvec2() - to_texel);
            let [bx0, by0, bx1, by1] = source.sample_box(col, row);
            let clamp = [
                (bx0 * 256.0).ceil() as i64,
                (by0 * 256.0).ceil() as i64,
                (bx1 * 256.0).floor() as i64,
                (by1 * 256.0).floor() as i64,
            ];
            let cell = Cell {
                source,
                kind,
                clamp,
            };
            cell.triangle([dst[0], dst[1], dst[2]], [src[0], src[1], src[2]], out);
            cell.triangle([dst[0], dst[2], dst[3]], [src[0], src[2], src[3]], out);
        }
    }
}

/// What the two triangles of one cell share.
struct Cell<'a> {
    source: &'a WarpSource,
    kind: CellKind,
    clamp: [i64; 4],
}

impl Cell<'_> {
    /// Scan-converts the destination triangle `dst`, sampling the source triangle `src`
    /// (texel sample coordinates) through the affine map between them.
    fn triangle<W: SpanWriter>(&self, dst: [DVec2; 3], src: [DVec2; 3], out: &mut W) {
        let (e1, e2) = (dst[1] - dst[0], dst[2] - dst[0]);
        let det = e1.perp_dot(e2);
        // Degenerate (or non-finite) triangles cover no pixel centre.
        if det.is_nan() || det.abs() <= 1e-9 {
            return;
        }
        let (f1, f2) = (src[1] - src[0], src[2] - src[0]);
        let m00 = (f1.x * e2.y - f2.x * e1.y) / det;
        let m01 = (f2.x * e1.x - f1.x * e2.x) / det;
        let m10 = (f1.y * e2.y - f2.y * e1.y) / det;
        let m11 = (f2.y * e1.x - f1.y * e2.x) / det;
        let scale = (1u64 << FRAC_BITS) as f64;
        let (du, dv) = ((m00 * scale).round() as i64, (m10 * scale).round() as i64);

        let mut v = dst;
        v.sort_by(|a, b| a.y.total_cmp(&b.y));
        let (w, h) = out.size();
        let y_start = (v[0].y - 0.5).ceil().max(0.0) as usize;
        let y_end = ((v[2].y - 0.5).ceil().min(h as f64)).max(0.0) as usize;
        let long = Edge::new(v[0], v[2]);
        let (upper, lower) = (Edge::new(v[0], v[1]), Edge::new(v[1], v[2]));
        for y in y_start..y_end {
            let yc = y as f64 + 0.5;
            let xa = long.x_at(yc);
            let xb = if yc < v[1].y {
                upper.x_at(yc)
            } else {
                lower.x_at(yc)
            };
            let x0 = (xa.min(xb) - 0.5).ceil().max(0.0) as usize;
            let x1 = ((xa.max(xb) - 0.5).ceil().min(w as f64)).max(0.0) as usize;
            if x0 >= x1 {
                continue;
            }
            let p = DVec2::new(x0 as f64 + 0.5, yc) - dst[0];
            let u = m00 * p.x + m01 * p.y + src[0].x;
            let v = m10 * p.x + m11 * p.y + src[0].y;
            let mut s = SpanSampler {
                texels: &self.source.texels,
                stride: self.source.stride,
                u: (u * scale).round() as i64,
                v: (v * scale).round() as i64,
                du,
                dv,
                clamp: self.clamp,
            };
            if s.span_inside(x1 - x0) {
                out.span::<false>(y, x0, x1, &mut s, self.kind);
            } else {
                out.span::<true>(y, x0, x1, &mut s, self.kind);
            }
        }
    }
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
