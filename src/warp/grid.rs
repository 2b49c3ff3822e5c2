use glam::Vec2;

use crate::raster::Pixmap;

/// A regular lattice of `cols x rows` cells over a rectangle of a layer's source picture.
///
/// The warp moves the lattice's vertices and fills each moved cell from the source, so the
/// grid is the one shape both [`BloessWeights`](super::BloessWeights) (which vertex moves
/// where) and the rasterizer (which source rectangle each cell shows) agree on. Vertices are
/// numbered row-major: vertex `(col, row)` has index `row * (cols + 1) + col`.
///
/// Coordinates are source-picture pixels, x right, y down; pixel `(x, y)` covers the square
/// `[x, x + 1) x [y, y + 1)` and its centre is `(x + 0.5, y + 0.5)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    min: Vec2,
    cell: Vec2,
    cols: u32,
    rows: u32,
}

impl Grid {
    /// Cells per side of a layer's grid unless a scene asks otherwise (the paper's 50 x 50).
    pub const DEFAULT_CELLS: u32 = 50;
    /// The smallest side of a cell, in source pixels, unless a scene asks otherwise: the
    /// BLOESS field is smooth at that scale, so finer cells only add triangles. A small
    /// sprite shown magnified (a 128-pixel prop at 4x) would otherwise be cut into
    /// 10-pixel triangles whose per-scanline set-up costs more than their pixels: the
    /// embedded demo's producer CPU time per frame fell from 9-10 ms to 5-5.5 ms at
    /// 1920 x 1080 with cells of 6 pixels, and `inbetween eval` on the five shared walk
    /// cycles moved by at most 0.0004 IoU (4, 6 and 8 pixels measured; PSNR up to +0.07 dB).
    pub const MIN_CELL_PX: f32 = 8.0;
    /// Pixels added around a picture's alpha bounding box, so that bilinear sampling at the
    /// edge of the opaque area still sees the transparent pixels beyond it.
    pub const DEFAULT_MARGIN: f32 = 2.0;

    /// A grid of `cols x rows` cells over the rectangle `[min, max]`; `None` when a side has
    /// no cells or the rectangle is empty or not finite.
    pub fn new(min: Vec2, max: Vec2, cols: u32, rows: u32) -> Option<Grid> {
        let size = max - min;
        let usable = cols > 0
            && rows > 0
            && min.is_finite()
            && max.is_finite()
            && size.x > 0.0
            && size.y > 0.0;
        usable.then(|| Grid {
            min,
            cell: size / Vec2::new(cols as f32, rows as f32),
            cols,
            rows,
        })
    }

    /// A grid over the bounding box of the picture's non-transparent pixels, grown by
    /// `margin` pixels on every side; `None` for a fully transparent picture or no cells.
    pub fn over_alpha(picture: &Pixmap, cols: u32, rows: u32, margin: f32) -> Option<Grid> {
        let (lo, hi) = alpha_bounds(picture)?;
        Grid::new(
            lo - Vec2::splat(margin),
            hi + Vec2::splat(margin),
            cols,
            rows,
        )
    }

    /// A grid over the picture's non-transparent pixels grown by `margin` (as
    /// [`Grid::over_alpha`]) with at most `max_cells` cells per side and each cell at least
    /// `min_cell` pixels a side (one cell at least); `None` as for [`Grid::over_alpha`].
    pub fn over_alpha_sized(
        picture: &Pixmap,
        max_cells: u32,
        min_cell: f32,
        margin: f32,
    ) -> Option<Grid> {
        let (lo, hi) = alpha_bounds(picture)?;
        let (lo, hi) = (lo - Vec2::splat(margin), hi + Vec2::splat(margin));
        let cells = |extent: f32| {
            let fitting = (extent / min_cell.max(f32::MIN_POSITIVE)).floor();
            (fitting.min(max_cells as f32) as u32).max(1)
        };
        let size = hi - lo;
        Grid::new(lo, hi, cells(size.x), cells(size.y))
    }

    /// Number of cells across.
    pub fn cols(&self) -> u32 {
        self.cols
    }

    /// Number of cells down.
    pub fn rows(&self) -> u32 {
        self.rows
    }

    /// The top-left corner of the covered rectangle.
    pub fn min(&self) -> Vec2 {
        self.min
    }

    /// The bottom-right corner of the covered rectangle.
    pub fn max(&self) -> Vec2 {
        self.min + self.cell * Vec2::new(self.cols as f32, self.rows as f32)
    }

    /// The size of one cell in pixels.
    pub fn cell_size(&self) -> Vec2 {
        self.cell
    }

    /// Vertices per row, `cols + 1`.
    pub fn vertices_per_row(&self) -> usize {
        self.cols as usize + 1
    }

    /// Number of vertices, `(cols + 1) * (rows + 1)`.
    pub fn vertex_count(&self) -> usize {
        self.vertices_per_row() * (self.rows as usize + 1)
    }

    /// The source position of vertex `(col, row)`.
    pub fn vertex(&self, col: u32, row: u32) -> Vec2 {
        self.min + self.cell * Vec2::new(col as f32, row as f32)
    }

    /// All vertex source positions, row-major.
    pub fn vertices(&self) -> impl Iterator<Item = Vec2> + '_ {
        (0..=self.rows).flat_map(move |r| (0..=self.cols).map(move |c| self.vertex(c, r)))
    }
}

/// The rectangle `[lo, hi]` (pixel edges) holding every pixel with non-zero alpha.
fn alpha_bounds(picture: &Pixmap) -> Option<(Vec2, Vec2)> {
    let w = picture.width() as usize;
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for (y, row) in picture.data().chunks_exact(w.max(1) * 4).enumerate() {
        let first = row.chunks_exact(4).position(|p| p[3] != 0);
        if let Some(first) = first {
            let last = row
                .chunks_exact(4)
                .rposition(|p| p[3] != 0)
                .unwrap_or(first);
            x0 = x0.min(first);
            x1 = x1.max(last + 1);
            y0 = y0.min(y);
            y1 = y + 1;
        }
    }
    (x0 != usize::MAX).then(|| {
        (
            Vec2::new(x0 as f32, y0 as f32),
            Vec2::new(x1 as f32, y1 as f32),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vertices_are_row_major_and_span_the_rectangle() {
        let g = Grid::new(Vec2::new(10.0, 20.0), Vec2::new(30.0, 60.0), 4, 2).unwrap();
        let v: Vec<Vec2> = g.vertices().collect();
        assert_eq!(v.len(), g.vertex_count());
        assert_eq!(v.len(), 15);
        assert_eq!(v[0], Vec2::new(10.0, 20.0));
        assert_eq!(v[1], Vec2::new(15.0, 20.0));
        assert_eq!(v[5], Vec2::new(10.0, 40.0));
        assert_eq!(v[14], Vec2::new(30.0, 60.0));
        assert_eq!(g.max(), Vec2::new(30.0, 60.0));
    }

    #[test]
    fn empty_grids_are_refused() {
        assert!(Grid::new(Vec2::ZERO, Vec2::ONE, 0, 3).is_none());
        assert!(Grid::new(Vec2::ONE, Vec2::ONE, 3, 3).is_none());
        assert!(Grid::new(Vec2::ZERO, Vec2::new(f32::NAN, 1.0), 3, 3).is_none());
    }

    #[test]
    fn over_alpha_covers_the_opaque_pixels_plus_the_margin() {
        let mut p = Pixmap::new(40, 30);
        for (x, y) in [(5u32, 7u32), (20, 12), (9, 25)] {
            let i = (y as usize * 40 + x as usize) * 4;
            p.data_mut()[i..i + 4].copy_from_slice(&[9, 9, 9, 9]);
        }
        let g = Grid::over_alpha(&p, 50, 50, 2.0).unwrap();
        assert_eq!(g.min(), Vec2::new(3.0, 5.0));
        assert!((g.max() - Vec2::new(23.0, 28.0)).length() < 1e-4);
        assert!(Grid::over_alpha(&Pixmap::new(8, 8), 50, 50, 2.0).is_none());
    }

    #[test]
    fn sized_grids_keep_cells_at_least_the_minimum_up_to_the_cap() {
        // Opaque from (0, 0) to (100, 40): with the 2 px margin, 104 x 44 pixels.
        let mut p = Pixmap::new(100, 40);
        p.data_mut().fill(255);
        let g = Grid::over_alpha_sized(&p, 50, 8.0, 2.0).unwrap();
        assert_eq!((g.cols(), g.rows()), (13, 5));
        assert!(g.cell_size().x >= 8.0 && g.cell_size().y >= 8.0);
        assert_eq!(g.min(), Vec2::new(-2.0, -2.0));
        // The cap wins over the minimum, and a side shorter than one cell has one.
        let g = Grid::over_alpha_sized(&p, 10, 2.0, 2.0).unwrap();
        assert_eq!((g.cols(), g.rows()), (10, 10));
        let g = Grid::over_alpha_sized(&p, 50, 64.0, 2.0).unwrap();
        assert_eq!((g.cols(), g.rows()), (1, 1));
        assert!(Grid::over_alpha_sized(&Pixmap::new(8, 8), 50, 8.0, 2.0).is_none());
    }
}
