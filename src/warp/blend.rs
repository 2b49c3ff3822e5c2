//! Where warped pixels go: premultiplied "over" into a canvas, or a weighted sum into an
//! [`AccumBuffer`] that is later composited over a canvas.

use std::ops::Range;

use glam::{Affine2, Vec2};

use super::fill::{SpanSampler, SpanWriter, prefetch_bytes, rasterize};
use super::source::{CellKind, WarpSource};
use super::texel::{alpha, over, pack, spread, unweight};
use crate::raster::{Pixmap, RowsMut};

/// A premultiplied sum of weighted warped layers, 16 bits per channel.
///
/// The in-between at phase s is `(1 - s) * warp(A, s) + s * warp(B, 1 - s)`: both warps
/// are accumulated here with their weights, then [`composite_onto`](Self::composite_onto)
/// lays the sum over the background. Weights are quantised to 1/256 and their running
/// total is capped at 1, so the sum cannot overflow, and two identical layers with weights
/// `1 - s` and `s` give back the layer exactly.
///
/// The buffer remembers the rectangle its warps wrote to, so clearing and compositing
/// touch only that: a character covers a small part of a 1080p frame, and clearing and
/// compositing the whole buffer cost more than warping the character.
#[derive(Clone, Debug)]
pub struct AccumBuffer {
    width: u32,
    height: u32,
    /// The rows warps draw into: all of them, or one thread's band of the frame.
    rows: Range<u32>,
    data: Vec<u64>,
    weight_used: u64,
    dirty: Dirty,
}

/// The rows `y0..y1` and, within them, columns `x0..x1` written since the last clear
/// (empty when `y0 >= y1`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Dirty {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
}

impl Dirty {
    const EMPTY: Dirty = Dirty {
        x0: usize::MAX,
        y0: usize::MAX,
        x1: 0,
        y1: 0,
    };

    /// Grows the rectangle to hold pixels `x0..x1` of row `y`.
    #[inline(always)]
    fn add_span(&mut self, y: usize, x0: usize, x1: usize) {
        self.x0 = self.x0.min(x0);
        self.x1 = self.x1.max(x1);
        self.y0 = self.y0.min(y);
        self.y1 = self.y1.max(y + 1);
    }

    /// The smallest rectangle holding both.
    fn union(&self, other: &Dirty) -> Dirty {
        Dirty {
            x0: self.x0.min(other.x0),
            y0: self.y0.min(other.y0),
            x1: self.x1.max(other.x1),
            y1: self.y1.max(other.y1),
        }
    }

    /// Each written row's index and its written column range.
    fn rows(&self) -> impl Iterator<Item = (usize, std::ops::Range<usize>)> {
        let cols = self.x0..self.x1;
        (self.y0..self.y1).map(move |y| (y, cols.clone()))
    }
}

impl AccumBuffer {
    /// An empty (all zero) buffer of the given size.
    pub fn new(width: u32, height: u32) -> AccumBuffer {
        AccumBuffer {
            width,
            height,
            data: vec![0; width as usize * height as usize],
            rows: 0..height,
            weight_used: 0,
            dirty: Dirty::EMPTY,
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Index of the first pixel of row `y` in `data`.
    fn row_start(&self, y: usize) -> usize {
        y * self.width as usize
    }

    /// Empties the buffer for the next frame, keeping its allocation (only the rectangle
    /// written since the last clear is zeroed: everything else is still zero).
    pub fn clear(&mut self) {
        for (y, cols) in self.dirty.rows() {
            let at = self.row_start(y);
            self.data[at + cols.start..at + cols.end].fill(0);
        }
        self.dirty = Dirty::EMPTY;
        self.weight_used = 0;
    }

    /// [`clear`](Self::clear), then limits the next warps to rows `rows` (clamped to the
    /// buffer): one band of a frame drawn by two threads, each with its own buffer.
    pub fn clear_for_rows(&mut self, rows: Range<u32>) {
        self.clear();
        let end = rows.end.min(self.height);
        self.rows = rows.start.min(end)..end;
    }

    /// Composites the accumulated sum over `canvas` (same size).
    ///
    /// Panics when the sizes differ (a caller bug).
    pub fn composite_onto(&self, canvas: &mut Pixmap) {
        self.composite_onto_rows(&mut canvas.rows_mut());
    }

    /// Composites the accumulated sum over a band of a frame (same width, and the rows
    /// warps were limited to).
    ///
    /// Panics when the band differs (a caller bug).
    pub fn composite_onto_rows(&self, canvas: &mut RowsMut) {
        assert_eq!(
            (self.width, self.rows.clone()),
            (canvas.width(), canvas.rows()),
            "accumulation buffer and canvas differ in size"
        );
        for (y, cols) in self.dirty.rows() {
            let at = self.row_start(y);
            let sums = &self.data[at + cols.start..at + cols.end];
            let row = canvas.row_mut(y as u32, cols.start as u32..cols.end as u32);
            for (acc, px) in sums.iter().zip(row.chunks_exact_mut(4)) {
                over_pixel(unweight(*acc), px);
            }
        }
    }
}

/// How [`composite_morph_onto_rows`] turns two warped shape fields into one in-between.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Morph {
    /// Phase of the in-between: 0 is pose A's warp, 1 is pose B's.
    pub phase: f32,
    /// How many output pixels one pixel of the fields' pictures spans (the layer's scale
    /// times the view's), so edges stay one output pixel wide at any size.
    pub out_px_per_field_px: f32,
    /// Colours of the two warps closer than this (largest channel difference, 0..=255)
    /// are mixed by the phase; farther apart they are two different features (an eye that
    /// the correspondence put in two places) and the in-between shows one of them,
    /// switching from A's to B's over [`MORPH_SWITCH_SPAN`] of phase from 0.5.
    pub colour_tolerance: f32,
}

/// How far outside its own outline (field pixels) a warp's spread colour still takes part
/// in a morph's colour mix: its own edge colour, a pixel or two past where it was drawn.
pub const MORPH_MIX_BAND: f32 = 2.0;

/// The span of phase over which a morph switches from pose A's colour to pose B's where
/// the two disagree: about two frames of a 0.9 s walk cycle at 30 fps.
pub const MORPH_SWITCH_SPAN: f32 = 0.15;

/// Composites the in-between of two warped shape fields ([`WarpSource::shape_field`]),
/// each accumulated alone at full weight into its own buffer (`a` for pose A, `b` for
/// pose B), over a band of a frame.
///
/// The outline is where the two signed distances, mixed by the phase, cross zero: one
/// opaque shape between the two warps wherever they disagree, never two half-transparent
/// ones. Inside it a pixel takes the colour of the warp it lies inside (both: their mix,
/// or where their colours are far apart the one [`Morph::colour_tolerance`] picks), so
/// no feature is double exposed either. A warp that did not reach a pixel counts as far
/// outside there.
///
/// Panics when the buffers and the band differ in size (a caller bug).
pub fn composite_morph_onto_rows(
    a: &AccumBuffer,
    b: &AccumBuffer,
    morph: &Morph,
    canvas: &mut RowsMut,
) {
    for buffer in [a, b] {
        assert_eq!(
            (buffer.width, buffer.rows.clone()),
            (canvas.width(), canvas.rows()),
            "accumulation buffer and canvas differ in size"
        );
    }
    let pixel = MorphPixel::new(morph);
    let union = a.dirty.union(&b.dirty);
    for (y, cols) in union.rows() {
        let span = a.row_start(y) + cols.start..a.row_start(y) + cols.end;
        let (row_a, row_b) = (&a.data[span.clone()], &b.data[span]);
        let out = canvas.row_mut(y as u32, cols.start as u32..cols.end as u32);
        for ((&ta, &tb), px) in row_a.iter().zip(row_b).zip(out.chunks_exact_mut(4)) {
            if ta | tb == 0 {
                continue;
            }
            if let Some(src) = pixel.of(unweight(ta), unweight(tb)) {
                over_pixel(src, px);
            }
        }
    }
}

/// The per-pixel arithmetic of [`composite_morph_onto_rows`], its constants worked out once
/// per composite: coverage is linear in the mixed distance code.
struct MorphPixel {
    /// Weight of pose B in the mixed distance and in agreeing colours.
    s: f32,
    /// Weight of pose B's colour where the two disagree beyond the tolerance.
    switch: f32,
    /// Coverage of a mixed code `c` is `offset + slope * c`, clamped to 0..=1.
    offset: f32,
    slope: f32,
    /// Codes at or above this are within [`MORPH_MIX_BAND`] of their warp's outline.
    near_code: u64,
    colour_tolerance: f32,
}

impl MorphPixel {
    fn new(morph: &Morph) -> Self {
        let s = morph.phase.clamp(0.0, 1.0);
        // outside = (127.5 - code) * RANGE / 127.5 * scale; coverage = 0.5 - outside.
        let slope = super::shape_code::SHAPE_FIELD_RANGE / 127.5 * morph.out_px_per_field_px;
        MorphPixel {
            s,
            switch: ((s - 0.5) / MORPH_SWITCH_SPAN).clamp(0.0, 1.0),
            offset: 0.5 - 127.5 * slope,
            slope,
            near_code: super::shape_code::encode_distance(MORPH_MIX_BAND) as u64,
            colour_tolerance: morph.colour_tolerance,
        }
    }

    /// One pixel from the two warped field texels (spread: straight colour lanes, coded
    /// distance in the alpha lane); `None` when it is outside the in-between.
    #[inline(always)]
    fn of(&self, ta: u64, tb: u64) -> Option<u64> {
        let (code_a, code_b) = (alpha(ta), alpha(tb));
        const COLOUR: u64 = 0x0000_FFFF_FFFF_FFFF;
        // Deep inside one warp and far outside the other (they disagree by more than twice
        // the field's range): the mixed distance would sit on the outline for a whole region
        // near half way, a half-transparent patch. Show pose A's side before 0.5, B's after.
        match (code_a, code_b) {
            (255, 0) => return (self.s < 0.5).then_some((ta & COLOUR) | (255 << 48)),
            (0, 255) => return (self.s >= 0.5).then_some((tb & COLOUR) | (255 << 48)),
            _ => {}
        }
        let code = code_a as f32 + (code_b as f32 - code_a as f32) * self.s;
        let coverage = (self.offset + self.slope * code).clamp(0.0, 1.0);
        if coverage <= 0.0 {
            return None;
        }
        let (colour_a, colour_b) = (ta & COLOUR, tb & COLOUR);
        // Inside both (or both near): mix; else the colour of the warp the pixel is in.
        let weight_b = if colour_a == colour_b {
            0.0
        } else if code_a >= self.near_code && code_b >= self.near_code {
            let lane = |t: u64, k: u32| ((t >> (16 * k)) & 0xFF) as f32;
            let differ = (0..3)
                .map(|k| (lane(ta, k) - lane(tb, k)).abs())
                .fold(0.0, f32::max);
            if differ <= self.colour_tolerance {
                self.s
            } else {
                self.switch
            }
        } else if code_a > code_b {
            0.0
        } else {
            1.0
        };
        if coverage >= 1.0 && (weight_b == 0.0 || weight_b == 1.0) {
            let colour = if weight_b == 0.0 { colour_a } else { colour_b };
            return Some(colour | (255 << 48));
        }
        let a = (coverage * 255.0).round();
        let channel = |k: u32| {
            let (ca, cb) = (
                ((ta >> (16 * k)) & 0xFF) as f32,
                ((tb >> (16 * k)) & 0xFF) as f32,
            );
            let straight = ca + (cb - ca) * weight_b;
            ((straight * coverage).round().min(a) as u64) << (16 * k)
        };
        Some(channel(0) | channel(1) | channel(2) | ((a as u64) << 48))
    }
}

/// How a warp combines its pixels with the destination.
#[derive(Debug)]
pub enum Blend<'a> {
    /// Premultiplied "over" onto a canvas (a layer drawn in painter's order).
    Over(&'a mut Pixmap),
    /// [`Blend::Over`] onto a band of a frame: only the band's rows are drawn.
    OverRows(RowsMut<'a>),
    /// Adds `weight` (in 0..=1) times the warped layer into an accumulation buffer.
    Accumulate {
        /// The buffer summed into.
        buffer: &'a mut AccumBuffer,
        /// This layer's share of the sum.
        weight: f32,
    },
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
enum Kernel {
    /// Portable integer code, one pixel at a time.
    Scalar,
    /// Eight pixels per step (x86-64 with AVX2).
    Avx2,
    /// Sixteen pixels per step (x86-64 with AVX-512 F and BW).
    Avx512,
}

impl Kernel {
    /// The fastest kernel this CPU runs (feature detection is cached by `std`).
    fn best() -> Kernel {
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
        Blend::Accumulate { buffer, weight } => {
            let wanted = (weight.clamp(0.0, 1.0) * 256.0).round() as u64;
            let weight = wanted.min(256 - buffer.weight_used);
            if weight == 0 {
                return;
            }
            buffer.weight_used += weight;
            let mut writer = AccumWriter {
                data: &mut buffer.data,
                width: buffer.width as usize,
                rows: buffer.rows.start as usize..buffer.rows.end as usize,
                weight,
                kernel,
                dirty: buffer.dirty,
            };
            run(source, vertex, &mut writer, kernel);
            buffer.dirty = writer.dirty;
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

/// Lays one spread premultiplied pixel `src` over the RGBA8 pixel `px`.
#[inline(always)]
fn over_pixel(src: u64, px: &mut [u8]) {
    match alpha(src) {
        0 => {}
        255 => px.copy_from_slice(&pack(src).to_le_bytes()),
        _ => {
            let dst = spread(u32::from_le_bytes([px[0], px[1], px[2], px[3]]));
            px.copy_from_slice(&pack(over(src, dst)).to_le_bytes());
        }
    }
}

/// The accumulated alpha of an opaque pixel at full weight: 255 * 256.
const FULL_WEIGHT_ALPHA: u64 = 255 * 256;

struct AccumWriter<'a> {
    /// The whole buffer (warps draw only rows `rows` of it).
    data: &'a mut [u64],
    width: usize,
    rows: Range<usize>,
    weight: u64,
    /// As in [`OverWriter`].
    kernel: Kernel,
    /// The buffer's written rectangle, grown by every span.
    dirty: Dirty,
}

impl SpanWriter for AccumWriter<'_> {
    fn bounds(&self) -> (usize, Range<usize>) {
        (self.width, self.rows.clone())
    }

    #[inline(always)]
    fn span(&mut self, y: usize, x0: usize, x1: usize, s: &mut SpanSampler, _kind: CellKind) {
        self.dirty.add_span(y, x0, x1);
        let at = y * self.width;
        let row = &mut self.data[at + x0..at + x1];
        // SAFETY: as in `OverWriter::span`.
        #[cfg(target_arch = "x86_64")]
        match self.kernel {
            Kernel::Avx512 => {
                return unsafe { super::simd512::accumulate_span(row, s, self.weight) };
            }
            Kernel::Avx2 => return unsafe { super::simd::accumulate_span(row, s, self.weight) },
            Kernel::Scalar => {}
        }
        if s.span_inside(x1 - x0) {
            accumulate_scalar::<false>(row, s, self.weight);
        } else {
            accumulate_scalar::<true>(row, s, self.weight);
        }
    }

    #[inline(always)]
    fn prefetch(&self, y0: usize, y1: usize, x0: usize, x1: usize) {
        for y in y0..y1 {
            let at = y * self.width;
            prefetch_bytes(&self.data[at + x0..at + x1]);
        }
    }
}

/// The portable accumulation span: `CLAMP` as in [`SpanSampler::next`].
#[inline(always)]
fn accumulate_scalar<const CLAMP: bool>(row: &mut [u64], s: &mut SpanSampler, weight: u64) {
    for acc in row {
        // Premultiplied colour never exceeds alpha, so a sum whose alpha lane fits fits in
        // every lane. A folded warp may hit a pixel twice; the second hit is then dropped
        // rather than overflowing.
        let (sum, carried) = acc.overflowing_add(spread(s.next::<CLAMP>()) * weight);
        if !carried && alpha(sum) <= FULL_WEIGHT_ALPHA {
            *acc = sum;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::warp::{Edges, Grid};

    /// A deterministic premultiplied pattern with transparent, partial and opaque pixels.
    fn pattern(w: u32, h: u32, opaque: bool) -> Pixmap {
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

    fn full_grid(p: &Pixmap, cells: u32) -> Grid {
        let size = Vec2::new(p.width() as f32, p.height() as f32);
        Grid::new(Vec2::ZERO, size, cells, cells).unwrap()
    }

    fn moved(grid: &Grid, f: impl Fn(Vec2) -> Vec2) -> Vec<Vec2> {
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

        let mut acc = AccumBuffer::new(97, 61);
        let dst = moved(&grid, |v| v);
        for weight in [0.3, 0.7] {
            warp(
                &source,
                &dst,
                Blend::Accumulate {
                    buffer: &mut acc,
                    weight,
                },
            );
        }
        let mut canvas = Pixmap::new(97, 61);
        acc.composite_onto(&mut canvas);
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
    fn swirl(centre: Vec2, radius: f32, turn: f32) -> impl Fn(Vec2) -> Vec2 {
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

    #[test]
    fn a_smooth_warp_hits_every_pixel_inside_its_hull_exactly_once() {
        let src = pattern(120, 90, true);
        let grid = full_grid(&src, 12);
        // Extended edges keep every sample opaque, so the alpha lane counts hits exactly.
        let source = WarpSource::new(&src, grid, Edges::Extend);
        let field = swirl(Vec2::new(70.0, 50.0), 40.0, 0.9);
        let dst = moved(&grid, |v| field(v) + Vec2::new(5.0, 7.0));
        // Weight 1/256 adds each sample once: the alpha lane counts hits times 255.
        let mut acc = AccumBuffer::new(140, 110);
        warp(
            &source,
            &dst,
            Blend::Accumulate {
                buffer: &mut acc,
                weight: 1.0 / 256.0,
            },
        );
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
                let hits = alpha(acc.data[y * 140 + x]);
                let want = if inside_polygon(p, &hull) { 255 } else { 0 };
                assert_eq!(hits, want, "pixel ({x}, {y})");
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
    fn disc(w: u32, h: u32, centre: Vec2, r: f32, rgb: [u8; 3]) -> Pixmap {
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

    /// The morph at `phase` of two pictures drawn where they are (identity warps).
    fn morph_of(a: &Pixmap, b: &Pixmap, phase: f32, colour_tolerance: f32) -> Pixmap {
        let (w, h) = (a.width(), a.height());
        let mut buffers = [a, b].map(|p| {
            let field = crate::shape::shape_field(p);
            let source =
                WarpSource::shape_field((w, h), &field.colour, &field.distance, full_grid(p, 4));
            let dst: Vec<Vec2> = source.grid().vertices().collect();
            let mut acc = AccumBuffer::new(w, h);
            let into = Blend::Accumulate {
                buffer: &mut acc,
                weight: 1.0,
            };
            warp(&source, &dst, into);
            acc
        });
        let mut out = Pixmap::new(w, h);
        let morph = Morph {
            phase,
            out_px_per_field_px: 1.0,
            colour_tolerance,
        };
        let [fa, fb] = &mut buffers;
        composite_morph_onto_rows(fa, fb, &morph, &mut out.rows_mut());
        out
    }

    #[test]
    fn a_morph_of_two_discs_is_one_opaque_shape_between_them() {
        // Two discs of radius 10 whose centres are 6 px apart: halfway, the points whose
        // mean distance to the two centres is below 10 (an ellipse with the centres as
        // foci), opaque inside, an antialiased pixel wide at its outline; a dissolve shows
        // each disc's crescent that the other lacks at half alpha instead.
        let (w, h, r) = (64, 40, 10.0);
        let (ca, cb) = (Vec2::new(27.0, 20.0), Vec2::new(33.0, 20.0));
        let a = disc(w, h, ca, r, [200, 30, 30]);
        let b = disc(w, h, cb, r, [30, 30, 200]);
        let morph = morph_of(&a, &b, 0.5, 255.0);
        let mut half = 0usize;
        for y in 0..h {
            for x in 0..w {
                let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let mean = 0.5 * ((p - ca).length() + (p - cb).length());
                let alpha = morph.alpha(x, y);
                if mean < r - 1.5 {
                    assert_eq!(alpha, 255, "inside at ({x}, {y})");
                } else if mean > r + 1.5 {
                    assert_eq!(alpha, 0, "outside at ({x}, {y})");
                }
                half += (32..=223).contains(&alpha) as usize;
            }
        }
        // Colours mix by the phase where both discs are.
        let [r0, _, b0, _] = morph.pixel(30, 20);
        assert!(r0.abs_diff(115) <= 3 && b0.abs_diff(115) <= 3, "{r0} {b0}");
        // The dissolve of the same pair: the crescents show at half alpha.
        let mut dissolve = AccumBuffer::new(w, h);
        for p in [&a, &b] {
            let source = WarpSource::new(p, full_grid(p, 4), Edges::Transparent);
            let dst: Vec<Vec2> = source.grid().vertices().collect();
            let into = Blend::Accumulate {
                buffer: &mut dissolve,
                weight: 0.5,
            };
            warp(&source, &dst, into);
        }
        let mut out = Pixmap::new(w, h);
        dissolve.composite_onto(&mut out);
        assert!(
            (120..=135).contains(&out.alpha(18, 20)),
            "{}",
            out.alpha(18, 20)
        );
        let dissolve_half = out
            .data()
            .chunks_exact(4)
            .filter(|px| (32..=223).contains(&px[3]))
            .count();
        assert!(
            dissolve_half > 2 * half,
            "dissolve {dissolve_half}, morph {half}"
        );
    }

    #[test]
    fn a_part_far_from_its_other_pose_switches_whole_at_half_way_never_half_transparent() {
        // Discs of radius 6 whose centres are 24 px apart: each centre is deep inside one
        // pose and far outside the other, beyond the field's range on both sides.
        let (w, h) = (64, 24);
        let (ca, cb) = (Vec2::new(18.0, 12.0), Vec2::new(42.0, 12.0));
        let a = disc(w, h, ca, 6.0, [200, 30, 30]);
        let b = disc(w, h, cb, 6.0, [30, 30, 200]);
        for (phase, a_alpha, b_alpha) in [(0.45, 255, 0), (0.5, 0, 255), (0.55, 0, 255)] {
            let out = morph_of(&a, &b, phase, 255.0);
            assert_eq!(out.alpha(18, 12), a_alpha, "pose A's centre at {phase}");
            assert_eq!(out.alpha(42, 12), b_alpha, "pose B's centre at {phase}");
        }
    }

    #[test]
    fn a_morph_shows_one_of_two_far_apart_colours_and_switches_after_half_way() {
        let (w, h) = (40, 40);
        let centre = Vec2::new(20.0, 20.0);
        let a = disc(w, h, centre, 12.0, [220, 20, 20]);
        let b = disc(w, h, centre, 12.0, [20, 20, 220]);
        for (phase, want) in [
            (0.3, [220, 20, 20]),
            (0.5, [220, 20, 20]),
            (0.7, [20, 20, 220]),
        ] {
            let px = morph_of(&a, &b, phase, 48.0).pixel(20, 20);
            assert_eq!(px, [want[0], want[1], want[2], 255], "phase {phase}");
        }
        // Within the tolerance they mix.
        let px = morph_of(&a, &b, 0.25, 255.0).pixel(20, 20);
        assert!(
            px[0].abs_diff(170) <= 2 && px[2].abs_diff(70) <= 2,
            "{px:?}"
        );
    }

    #[test]
    fn accumulated_weights_are_capped_at_one() {
        let src = pattern(8, 8, true);
        let source = WarpSource::whole(&src, Edges::Transparent);
        let mut acc = AccumBuffer::new(8, 8);
        for _ in 0..3 {
            warp_affine(
                &source,
                Affine2::IDENTITY,
                Blend::Accumulate {
                    buffer: &mut acc,
                    weight: 0.6,
                },
            );
        }
        let mut canvas = Pixmap::new(8, 8);
        acc.composite_onto(&mut canvas);
        assert_eq!(canvas, src);
    }

    #[test]
    fn wild_vertex_positions_draw_without_panicking() {
        let src = pattern(20, 20, false);
        let grid = full_grid(&src, 4);
        let source = WarpSource::new(&src, grid, Edges::Transparent);
        let mut canvas = Pixmap::new(32, 32);
        let mut acc = AccumBuffer::new(32, 32);
        let wild = [f32::NAN, f32::INFINITY, -1e12, 1e12, 3e-7, 16.0, -5.0];
        let dst: Vec<Vec2> = (0..grid.vertex_count())
            .map(|i| Vec2::new(wild[i % 7], wild[(i * 3 + 1) % 7]) + Vec2::splat(i as f32 * 0.37))
            .collect();
        warp(&source, &dst, Blend::Over(&mut canvas));
        warp(
            &source,
            &dst,
            Blend::Accumulate {
                buffer: &mut acc,
                weight: 1.0,
            },
        );
        // A sliver: every vertex on one line except one a hair off it.
        let mut sliver: Vec<Vec2> = (0..grid.vertex_count())
            .map(|i| Vec2::new(i as f32, i as f32))
            .collect();
        sliver[7].x += 1e-4;
        warp(&source, &sliver, Blend::Over(&mut canvas));
    }

    /// Draws with the vector kernels on or off.
    fn warp_with(source: &WarpSource, dst: &[Vec2], into: Blend, kernel: Kernel) {
        draw_with(source, |i| dst[i], into, kernel);
    }

    /// Every kernel this CPU runs, the portable one first.
    fn kernels() -> Vec<Kernel> {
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
            let mut acc = AccumBuffer::new(64, 48);
            for weight in [0.25, 0.75] {
                warp_with(
                    &source,
                    &dst,
                    Blend::Accumulate {
                        buffer: &mut acc,
                        weight,
                    },
                    Kernel::Scalar,
                );
            }
            let mut summed = Pixmap::new(64, 48);
            acc.composite_onto(&mut summed);
            for y in 0..48 {
                for x in 0..64 {
                    let (sx, sy) = (x as i32 - shift.x as i32, y as i32 - shift.y as i32);
                    let want = if (0..64).contains(&sx) && (0..48).contains(&sy) {
                        src.pixel(sx as u32, sy as u32)
                    } else {
                        [0; 4]
                    };
                    assert_eq!(canvas.pixel(x, y), want, "over, pixel ({x}, {y})");
                    assert_eq!(summed.pixel(x, y), want, "accumulated, pixel ({x}, {y})");
                }
            }
        }
    }

    /// A patterned picture on a larger opaque background, with its grid moved by a swirl
    /// and a fractional shift: the kernel and band comparisons draw it.
    fn swirled_pattern() -> (Pixmap, WarpSource, Vec<Vec2>) {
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
            let mut acc = AccumBuffer::new(170, 130);
            let into = Blend::Accumulate {
                buffer: &mut acc,
                weight: 0.4,
            };
            warp_with(&source, &dst, into, kernel);
            let mut summed = background.clone();
            acc.composite_onto(&mut summed);
            results.push((kernel, canvas, summed));
        }
        let (_, scalar_over, scalar_sum) = &results[0];
        assert_ne!(scalar_over, &background, "the warp drew something");
        for (kernel, over, sum) in &results[1..] {
            // All kernels step and round identically; only the saturation of folded pixels
            // in accumulation differs, and this swirl does not fold.
            assert_eq!(over, scalar_over, "{kernel:?} over differs");
            assert_eq!(sum, scalar_sum, "{kernel:?} accumulation differs");
        }
    }

    #[test]
    fn bands_drawn_apart_make_the_same_frame_as_one_whole_draw() {
        let (background, source, dst) = swirled_pattern();
        for kernel in kernels() {
            let mut whole = background.clone();
            warp_with(&source, &dst, Blend::Over(&mut whole), kernel);
            let mut acc = AccumBuffer::new(170, 130);
            let into = Blend::Accumulate {
                buffer: &mut acc,
                weight: 0.6,
            };
            warp_with(&source, &dst, into, kernel);
            acc.composite_onto(&mut whole);
            for split in [0, 1, 47, 64, 129, 130] {
                let mut banded = background.clone();
                let (top, bottom) = banded.rows_mut().split_at(split);
                for mut band in [top, bottom] {
                    let rows = band.rows();
                    warp_with(&source, &dst, Blend::OverRows(band.reborrow()), kernel);
                    let mut acc = AccumBuffer::new(170, 130);
                    acc.clear_for_rows(rows);
                    let into = Blend::Accumulate {
                        buffer: &mut acc,
                        weight: 0.6,
                    };
                    warp_with(&source, &dst, into, kernel);
                    acc.composite_onto_rows(&mut band);
                }
                assert!(banded == whole, "{kernel:?}, split at row {split}");
            }
        }
    }

    #[test]
    fn a_cleared_buffer_keeps_nothing_of_a_warp_elsewhere() {
        let src = pattern(40, 30, false);
        let grid = Grid::over_alpha(&src, 5, 4, Grid::DEFAULT_MARGIN).unwrap();
        let source = WarpSource::new(&src, grid, Edges::Transparent);
        let background = pattern(200, 120, true);
        let accumulate = |acc: &mut AccumBuffer, shift: Vec2| {
            let dst = moved(&grid, |v| v + shift);
            for weight in [0.25, 0.25] {
                let into = Blend::Accumulate {
                    buffer: acc,
                    weight,
                };
                warp(&source, &dst, into);
            }
        };
        let mut reused = AccumBuffer::new(200, 120);
        accumulate(&mut reused, Vec2::new(3.0, 2.0));
        accumulate(&mut reused, Vec2::new(150.0, 80.0));
        reused.clear();
        accumulate(&mut reused, Vec2::new(90.0, 40.0));
        let mut fresh = AccumBuffer::new(200, 120);
        accumulate(&mut fresh, Vec2::new(90.0, 40.0));
        let (mut from_reused, mut from_fresh) = (background.clone(), background.clone());
        reused.composite_onto(&mut from_reused);
        fresh.composite_onto(&mut from_fresh);
        assert_eq!(from_reused, from_fresh);
        assert_ne!(from_fresh, background, "the warp drew something");
        assert_eq!(
            reused.data, fresh.data,
            "no stale sums outside the last warp"
        );
    }
}
