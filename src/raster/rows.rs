//! A band of rows of a picture, borrowed mutably, so that two threads can draw the top and
//! the bottom of one frame at the same time.

use std::ops::Range;

use super::Pixmap;

/// Rows `rows` of a premultiplied RGBA8 picture `width` pixels wide, borrowed mutably.
/// Coordinates stay those of the whole picture: row `y` of the band is row `y` of the
/// picture, so a renderer draws a band exactly as it draws the whole.
#[derive(Debug)]
pub struct RowsMut<'a> {
    data: &'a mut [u8],
    width: u32,
    rows: Range<u32>,
}

impl<'a> RowsMut<'a> {
    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Which rows of the picture this band holds.
    pub fn rows(&self) -> Range<u32> {
        self.rows.clone()
    }

    /// The band's bytes, row `rows().start` first.
    pub fn data_mut(&mut self) -> &mut [u8] {
        self.data
    }

    /// Columns `cols` of row `y` (picture coordinates; must lie in the band).
    #[inline]
    pub fn row_mut(&mut self, y: u32, cols: Range<u32>) -> &mut [u8] {
        let start = ((y - self.rows.start) as usize * self.width as usize) * 4;
        &mut self.data[start + cols.start as usize * 4..start + cols.end as usize * 4]
    }

    /// The same band, borrowed again for a shorter while (to hand to one draw call and
    /// keep the band for the next).
    pub fn reborrow(&mut self) -> RowsMut<'_> {
        RowsMut {
            data: self.data,
            width: self.width,
            rows: self.rows.clone(),
        }
    }

    /// Splits the band into rows before `y` and rows from `y` on (`y` is clamped into the
    /// band).
    pub fn split_at(self, y: u32) -> (RowsMut<'a>, RowsMut<'a>) {
        let y = y.clamp(self.rows.start, self.rows.end);
        let at = (y - self.rows.start) as usize * self.width as usize * 4;
        let (top, bottom) = self.data.split_at_mut(at);
        (
            RowsMut {
                data: top,
                width: self.width,
                rows: self.rows.start..y,
            },
            RowsMut {
                data: bottom,
                width: self.width,
                rows: y..self.rows.end,
            },
        )
    }
}

impl Pixmap {
    /// All rows, as a band to draw into (gives the picture a new stamp, like
    /// [`Pixmap::data_mut`]).
    pub fn rows_mut(&mut self) -> RowsMut<'_> {
        let (width, height) = (self.width(), self.height());
        RowsMut {
            data: self.data_mut(),
            width,
            rows: 0..height,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_bands_write_their_own_rows_in_picture_coordinates() {
        let mut p = Pixmap::new(3, 4);
        let (mut top, mut bottom) = p.rows_mut().split_at(1);
        assert_eq!((top.rows(), bottom.rows()), (0..1, 1..4));
        top.row_mut(0, 2..3).fill(1);
        bottom.row_mut(2, 0..1).fill(2);
        let (_, mut last) = bottom.split_at(9);
        assert!(last.rows().is_empty());
        assert!(last.data_mut().is_empty());
        assert_eq!(p.pixel(2, 0), [1; 4]);
        assert_eq!(p.pixel(0, 2), [2; 4]);
        assert_eq!(p.data().iter().filter(|&&b| b != 0).count(), 8);
    }
}
