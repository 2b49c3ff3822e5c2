//! What the renderer left in the output buffers it drew, so that a buffer coming back from
//! the frame pool is brought back to the frame's base by restoring only the rectangles its
//! actors covered, instead of copying the whole base (8 MB at 1080p, a fifth of a frame's
//! work when the actors cover a third of the screen).
//!
//! A buffer is recognised by its [`Pixmap::stamp`](crate::raster::Pixmap::stamp): any
//! write by someone else (a cross-fade, a debug overlay) changes it, and the buffer is then
//! restored in full.

/// A half-open pixel rectangle `[x0, x1) x [y0, y1)` of an output frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    /// First column.
    pub x0: u32,
    /// First row.
    pub y0: u32,
    /// One past the last column.
    pub x1: u32,
    /// One past the last row.
    pub y1: u32,
}

impl Rect {
    /// The pixels a warp to `vertices` can write in a `width` x `height` frame: their
    /// bounding box grown by a pixel (pixel centres and rounding), clipped to the frame.
    /// Empty when no vertex is finite.
    pub fn covering(vertices: &[glam::Vec2], width: u32, height: u32) -> Rect {
        let (mut lo, mut hi) = (glam::Vec2::INFINITY, glam::Vec2::NEG_INFINITY);
        for v in vertices.iter().filter(|v| v.is_finite()) {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
        if lo.x > hi.x {
            return Rect::EMPTY;
        }
        let clip = |v: f32, max: u32| v.clamp(0.0, max as f32) as u32;
        Rect {
            x0: clip(lo.x.floor() - 1.0, width),
            y0: clip(lo.y.floor() - 1.0, height),
            x1: clip(hi.x.ceil() + 2.0, width),
            y1: clip(hi.y.ceil() + 2.0, height),
        }
    }

    /// No pixels.
    pub const EMPTY: Rect = Rect {
        x0: 0,
        y0: 0,
        x1: 0,
        y1: 0,
    };

    /// Whether the rectangle holds no pixel.
    pub fn is_empty(&self) -> bool {
        self.x0 >= self.x1 || self.y0 >= self.y1
    }

    fn union(&self, other: &Rect) -> Rect {
        if self.is_empty() {
            return *other;
        }
        if other.is_empty() {
            return *self;
        }
        Rect {
            x0: self.x0.min(other.x0),
            y0: self.y0.min(other.y0),
            x1: self.x1.max(other.x1),
            y1: self.y1.max(other.y1),
        }
    }

    fn area(&self) -> u64 {
        if self.is_empty() {
            0
        } else {
            (self.x1 - self.x0) as u64 * (self.y1 - self.y0) as u64
        }
    }
}

/// Most rectangles a footprint keeps apart; more are merged into their cheapest neighbour.
const MAX_RECTS: usize = 16;

/// The rectangles one frame's actors drew into (possibly overlapping), in a fixed array so
/// that keeping it allocates nothing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Footprint {
    rects: [Rect; MAX_RECTS],
    len: usize,
}

impl Default for Footprint {
    fn default() -> Self {
        Footprint {
            rects: [Rect::EMPTY; MAX_RECTS],
            len: 0,
        }
    }
}

impl Footprint {
    /// Adds a rectangle; when full, it is merged with the kept rectangle whose bounding box
    /// with it grows least.
    pub fn add(&mut self, rect: Rect) {
        if rect.is_empty() {
            return;
        }
        if self.len < MAX_RECTS {
            self.rects[self.len] = rect;
            self.len += 1;
            return;
        }
        let growth = |r: &Rect| r.union(&rect).area() - r.area();
        let cheapest = (0..MAX_RECTS)
            .min_by_key(|&i| growth(&self.rects[i]))
            .unwrap_or(0);
        self.rects[cheapest] = self.rects[cheapest].union(&rect);
    }

    /// The rectangles.
    pub fn rects(&self) -> &[Rect] {
        &self.rects[..self.len]
    }

    /// The row that splits a frame of `height` rows so that about half of the footprint's
    /// area lies above it: where two threads should split a frame whose actors are where
    /// these were (the middle row when the footprint is empty).
    pub fn balanced_split(&self, height: u32) -> u32 {
        let above = |y: u32| -> u64 {
            self.rects()
                .iter()
                .map(|r| (r.x1 - r.x0) as u64 * (y.clamp(r.y0, r.y1) - r.y0) as u64)
                .sum()
        };
        let total = above(u32::MAX);
        if total == 0 {
            return height / 2;
        }
        // The first row with at least half the area above it.
        let (mut lo, mut hi) = (0, height);
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if above(mid) * 2 >= total {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        lo
    }
}

/// Output buffers remembered: more than any frame pool holds.
const SLOTS: usize = 8;

/// One buffer the renderer drew: its stamp after drawing, the base it was drawn on, and
/// where its actors went.
#[derive(Clone, Copy, Debug)]
struct Drawn<K> {
    stamp: u64,
    base: K,
    footprint: Footprint,
    age: u64,
}

/// The last [`SLOTS`] buffers drawn, keyed by stamp; `K` identifies the base they were
/// drawn on.
#[derive(Clone, Debug)]
pub struct RetainedFrames<K> {
    slots: [Option<Drawn<K>>; SLOTS],
    clock: u64,
}

impl<K: Copy> Default for RetainedFrames<K> {
    fn default() -> Self {
        RetainedFrames {
            slots: [None; SLOTS],
            clock: 0,
        }
    }
}

impl<K: Copy + PartialEq> RetainedFrames<K> {
    /// Where the actors are in a buffer with `stamp`, when this renderer drew it on the
    /// same `base` and nobody wrote to it since; `None`: restore the whole base.
    pub fn footprint(&self, stamp: u64, base: &K) -> Option<Footprint> {
        self.slots
            .iter()
            .flatten()
            .find(|d| d.stamp == stamp && d.base == *base)
            .map(|d| d.footprint)
    }

    /// Remembers a buffer just drawn (`old_stamp` is what it had before, whose entry it
    /// replaces), evicting the oldest entry when all slots are taken.
    pub fn record(&mut self, old_stamp: u64, stamp: u64, base: K, footprint: Footprint) {
        self.clock += 1;
        let entry = Drawn {
            stamp,
            base,
            footprint,
            age: self.clock,
        };
        let slot = self
            .slots
            .iter()
            .position(|s| s.is_some_and(|d| d.stamp == old_stamp))
            .or_else(|| self.slots.iter().position(Option::is_none))
            .or_else(|| (0..SLOTS).min_by_key(|&i| self.slots[i].map_or(0, |d| d.age)))
            .unwrap_or(0);
        self.slots[slot] = Some(entry);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;

    fn rect(x0: u32, y0: u32, x1: u32, y1: u32) -> Rect {
        Rect { x0, y0, x1, y1 }
    }

    #[test]
    fn covering_rect_holds_every_vertex_and_is_clipped() {
        let v = [Vec2::new(10.2, 5.5), Vec2::new(30.7, 8.0), Vec2::NAN];
        assert_eq!(Rect::covering(&v, 100, 100), rect(9, 4, 33, 10));
        assert_eq!(Rect::covering(&v, 20, 7), rect(9, 4, 20, 7));
        assert!(Rect::covering(&[Vec2::NAN], 10, 10).is_empty());
        let outside = [Vec2::new(-50.0, -50.0), Vec2::new(-20.0, -30.0)];
        assert!(Rect::covering(&outside, 10, 10).is_empty());
    }

    #[test]
    fn a_full_footprint_merges_into_the_nearest_rectangle() {
        let mut f = Footprint::default();
        for i in 0..MAX_RECTS as u32 {
            f.add(rect(i * 100, 0, i * 100 + 10, 10));
        }
        f.add(Rect::EMPTY);
        assert_eq!(f.rects().len(), MAX_RECTS);
        f.add(rect(305, 0, 320, 10));
        assert_eq!(f.rects().len(), MAX_RECTS);
        assert_eq!(f.rects()[3], rect(300, 0, 320, 10));
    }

    #[test]
    fn the_balanced_split_halves_the_area() {
        let mut f = Footprint::default();
        assert_eq!(f.balanced_split(1080), 540, "nothing drawn: the middle");
        f.add(rect(0, 100, 10, 300));
        assert_eq!(f.balanced_split(1080), 200);
        f.add(rect(0, 900, 30, 1000));
        // 2000 px in rows 100..300, 3000 px in rows 900..1000: half (2500) at row 900 + 500/30.
        assert_eq!(f.balanced_split(1080), 917);
    }

    #[test]
    fn a_buffer_is_found_only_with_its_stamp_and_base() {
        let mut frames = RetainedFrames::<u8>::default();
        let mut f = Footprint::default();
        f.add(rect(1, 1, 5, 5));
        frames.record(0, 7, 1, f);
        assert_eq!(frames.footprint(7, &1), Some(f));
        assert_eq!(frames.footprint(7, &2), None, "another base");
        assert_eq!(frames.footprint(8, &1), None, "written since");
        frames.record(7, 9, 1, Footprint::default());
        assert_eq!(frames.footprint(7, &1), None, "replaced by its redraw");
        for stamp in 10..10 + SLOTS as u64 {
            frames.record(0, stamp, 1, f);
        }
        assert_eq!(frames.footprint(9, &1), None, "the oldest is evicted");
        assert_eq!(frames.footprint(10 + SLOTS as u64 - 1, &1), Some(f));
    }
}
