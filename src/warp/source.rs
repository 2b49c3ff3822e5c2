use std::sync::atomic::{AtomicU64, Ordering};

use glam::Vec2;

use super::Grid;
use crate::raster::Pixmap;

/// What a sample outside the source picture sees.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Edges {
    /// Transparent pixels: a cut-out layer (a character, a prop) fades out at its border.
    Transparent,
    /// The nearest edge pixel: a background stays opaque up to the frame's border when it
    /// is scaled.
    Extend,
}

/// Which shortcut a grid cell allows, from the texels its bilinear taps can reach.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum CellKind {
    /// Every reachable texel is transparent: nothing to draw.
    Empty,
    /// Every reachable texel is opaque: samples replace the destination.
    Opaque,
    /// Anything else: samples are blended one by one.
    Mixed,
}

/// A layer's source picture prepared for warping, built once per layer.
///
/// It holds the [`Grid`], the picture's pixels over the grid's rectangle (plus a border, so
/// bilinear taps never need a bounds test) as packed RGBA8 words, and for every cell
/// whether it is empty, opaque or mixed, so the rasterizer skips transparent cells and
/// copies opaque ones without blending.
#[derive(Clone, Debug)]
pub struct WarpSource {
    grid: Grid,
    /// Premultiplied RGBA8 texels, each a little-endian `u32` (alpha in the top byte).
    pub(crate) texels: Vec<u32>,
    pub(crate) stride: usize,
    pub(crate) rows: usize,
    /// Picture coordinates of texel (0, 0)'s top-left corner.
    pub(crate) origin: Vec2,
    pub(crate) cells: Vec<CellKind>,
    /// See [`Self::id`].
    id: u64,
}

/// The next [`WarpSource::id`].
static NEXT_ID: AtomicU64 = AtomicU64::new(0);

/// Texels of border kept around the grid's rectangle.
const BORDER: i64 = 3;
/// How far (source pixels) a sample may stray from its cell through rounding before the
/// rasterizer clamps it; the cell classification covers this much more.
pub(crate) const CELL_SLACK: f64 = 1.0;

impl WarpSource {
    /// Prepares `picture` for warping through `grid` (whose rectangle may reach beyond the
    /// picture; `edges` says what lies there).
    pub fn new(picture: &Pixmap, grid: Grid, edges: Edges) -> WarpSource {
        WarpSource::from_rgba_bytes(
            (picture.width(), picture.height()),
            picture.data(),
            grid,
            edges,
        )
    }

    /// A shape field (signed distances and spread colours of a picture's pixels, see
    /// [`crate::shape::shape_field`]) prepared for warping through `grid` like the picture
    /// itself: its texels hold the colour and, in place of alpha, the coded distance, so
    /// only a morph of two of them ([`warp_pair`](super::warp_pair) with
    /// [`PairBlend::Morph`](super::PairBlend::Morph)) means anything. Outside the field
    /// everything is far outside.
    ///
    /// Panics when `colour` and `distance` do not both hold `size` pixels (a caller bug).
    pub fn shape_field(
        size: (u32, u32),
        colour: &[[u8; 3]],
        distance: &[f32],
        grid: Grid,
    ) -> WarpSource {
        let pixels = size.0 as usize * size.1 as usize;
        assert!(
            colour.len() == pixels && distance.len() == pixels,
            "field and size differ"
        );
        let texels = super::shape_code::shape_texels(colour, distance);
        WarpSource::from_rgba_bytes(size, &texels, grid, Edges::Transparent)
    }

    /// [`WarpSource::new`] over four bytes per pixel of a `size` image, row-major.
    fn from_rgba_bytes(size: (u32, u32), bytes: &[u8], grid: Grid, edges: Edges) -> WarpSource {
        let x0 = grid.min().x.floor() as i64 - BORDER;
        let y0 = grid.min().y.floor() as i64 - BORDER;
        let x1 = grid.max().x.ceil() as i64 + BORDER;
        let y1 = grid.max().y.ceil() as i64 + BORDER;
        let (stride, rows) = ((x1 - x0) as usize, (y1 - y0) as usize);
        let (pw, ph) = (size.0 as i64, size.1 as i64);
        let data = bytes;
        let mut texels = vec![0u32; stride * rows];
        for (ty, row) in texels.chunks_exact_mut(stride).enumerate() {
            let py = y0 + ty as i64;
            let py = match edges {
                Edges::Transparent if py < 0 || py >= ph => continue,
                _ => py.clamp(0, ph - 1),
            };
            for (tx, t) in row.iter_mut().enumerate() {
                let px = x0 + tx as i64;
                let px = match edges {
                    Edges::Transparent if px < 0 || px >= pw => continue,
                    _ => px.clamp(0, pw - 1),
                };
                let i = ((py * pw + px) * 4) as usize;
                *t = u32::from_le_bytes([data[i], data[i + 1], data[i + 2], data[i + 3]]);
            }
        }
        let mut source = WarpSource {
            grid,
            texels,
            stride,
            rows,
            origin: Vec2::new(x0 as f32, y0 as f32),
            cells: Vec::with_capacity((grid.cols() * grid.rows()) as usize),
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
        };
        for row in 0..grid.rows() {
            for col in 0..grid.cols() {
                let kind = source.classify(col, row);
                source.cells.push(kind);
            }
        }
        source
    }

    /// This source with only the texels `keep` holds (one flag per texel, row-major over
    /// the texture) and every other texel transparent, its cells classified anew: a part
    /// of a picture drawn on its own through the same grid.
    ///
    /// Panics when `keep` does not hold one flag per texel (a caller bug).
    pub(crate) fn masked(&self, keep: &[bool]) -> WarpSource {
        assert_eq!(keep.len(), self.texels.len(), "one flag per texel");
        let texels = self
            .texels
            .iter()
            .zip(keep)
            .map(|(&t, &k)| if k { t } else { 0 })
            .collect();
        let mut source = WarpSource {
            texels,
            cells: Vec::with_capacity(self.cells.len()),
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
            ..*self
        };
        for row in 0..self.grid.rows() {
            for col in 0..self.grid.cols() {
                let kind = source.classify(col, row);
                source.cells.push(kind);
            }
        }
        source
    }

    /// A whole picture as one cell, for drawing it under a single affine transform (a
    /// background scaled to the output).
    pub fn whole(picture: &Pixmap, edges: Edges) -> WarpSource {
        let size = Vec2::new(picture.width() as f32, picture.height() as f32);
        let grid = Grid::new(Vec2::ZERO, size.max(Vec2::ONE), 1, 1).expect("a non-empty rectangle");
        WarpSource::new(picture, grid, edges)
    }

    /// A number no other source built in this process has (a clone keeps it: same
    /// pixels), so a renderer can cache what it drew from this source and know when a
    /// reload replaced it, even if the new one sits at the freed one's address.
    pub fn id(&self) -> u64 {
        self.id
    }

    /// Whether `other` holds the same texels over the same rectangle (two poses of a
    /// layer that do not differ).
    pub fn same_texels(&self, other: &WarpSource) -> bool {
        (self.stride, self.rows, self.origin) == (other.stride, other.rows, other.origin)
            && self.texels == other.texels
    }

    /// The grid the source is cut into.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The clamp box of cell `(col, row)` in texel sample coordinates (where texel `i`'s
    /// centre is at `i`): the cell's source rectangle grown by [`CELL_SLACK`], kept where
    /// both bilinear taps exist.
    pub(crate) fn sample_box(&self, col: u32, row: u32) -> [f64; 4] {
        let lo = self.grid.vertex(col, row).as_dvec2();
        let hi = self.grid.vertex(col + 1, row + 1).as_dvec2();
        let o = self.origin.as_dvec2() + 0.5;
        let max_x = (self.stride - 1) as f64 - 1.0 / 64.0;
        let max_y = (self.rows - 1) as f64 - 1.0 / 64.0;
        [
            (lo.x - CELL_SLACK - o.x).max(0.0),
            (lo.y - CELL_SLACK - o.y).max(0.0),
            (hi.x + CELL_SLACK - o.x).min(max_x),
            (hi.y + CELL_SLACK - o.y).min(max_y),
        ]
    }

    fn classify(&self, col: u32, row: u32) -> CellKind {
        self.classify_box(self.sample_box(col, row))
    }

    /// Which shortcut the texels that bilinear taps within `sample_box` (texel sample
    /// coordinates, inside the texture) reach allow.
    pub(crate) fn classify_box(&self, sample_box: [f64; 4]) -> CellKind {
        let [x0, y0, x1, y1] = sample_box;
        let (x0, y0) = (x0.floor() as usize, y0.floor() as usize);
        let (x1, y1) = (x1.floor() as usize + 1, y1.floor() as usize + 1);
        let (mut any_visible, mut all_opaque) = (false, true);
        for y in y0..=y1 {
            for t in &self.texels[y * self.stride + x0..=y * self.stride + x1] {
                let a = *t >> 24;
                any_visible |= a != 0;
                all_opaque &= a == 255;
            }
        }
        match (any_visible, all_opaque) {
            (false, _) => CellKind::Empty,
            (true, true) => CellKind::Opaque,
            (true, false) => CellKind::Mixed,
        }
    }
}
