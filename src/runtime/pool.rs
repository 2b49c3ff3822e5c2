//! The fixed frame pool: a few buffers allocated once, moved between the producer and the
//! display loop through two lock-free single-producer rings (free, filled).
//!
//! The display loop always keeps one buffer (the frame on screen), the producer draws into
//! one, and one more can wait in the filled ring. Three buffers are enough: the producer is
//! paced to start a frame at most one period before its deadline, so a deeper pool would
//! only let it render further ahead and delay the response to a control change.

use std::time::Instant;

use ringbuf::traits::{Consumer, Observer, Producer, Split};
use ringbuf::{HeapCons, HeapProd, HeapRb};

use crate::raster::Pixmap;

/// Buffers in the pool.
pub const POOL_FRAMES: usize = 3;

/// One frame buffer and what the producer drew into it.
#[derive(Debug)]
pub struct Frame {
    /// The picture (premultiplied RGBA8, output size).
    pub pixmap: Pixmap,
    /// The deadline index (clock frame) this picture is for.
    pub deadline: u64,
    /// The content frame index drawn (differs from `deadline` after a pause).
    pub content_n: u64,
    /// How long the producer took to draw it, in nanoseconds.
    pub render_ns: u64,
    /// The CPU time drawing it cost (the producer thread's and its band threads'), in
    /// nanoseconds; `None` without a thread CPU clock.
    pub render_cpu_ns: Option<u64>,
    /// The number of controls (swaps, key presses) applied before drawing it.
    pub control_seq: u64,
    /// When the newest of those controls was issued, for control-latency measurement.
    pub control_issued: Option<Instant>,
}

impl Frame {
    fn blank(width: u32, height: u32) -> Self {
        Frame {
            pixmap: Pixmap::new(width, height),
            deadline: 0,
            content_n: 0,
            render_ns: 0,
            render_cpu_ns: None,
            control_seq: 0,
            control_issued: None,
        }
    }
}

/// The producer's ends: takes free buffers, hands filled ones on.
pub struct ProducerRings {
    /// Free buffers to draw into.
    pub free: HeapCons<Frame>,
    /// Finished frames for the display loop.
    pub filled: HeapProd<Frame>,
}

/// The display loop's ends: takes filled frames, gives buffers back.
pub struct DisplayRings {
    /// Finished frames, oldest first.
    pub filled: HeapCons<Frame>,
    /// Buffers given back to the producer.
    pub free: HeapProd<Frame>,
}

impl DisplayRings {
    /// Returns a buffer to the producer. The free ring holds the whole pool, so this never
    /// fails; a failure would be a lost buffer (a bug), reported loudly.
    pub fn recycle(&mut self, frame: Frame) {
        if self.free.try_push(frame).is_err() {
            tracing::error!("frame pool: free ring full, a buffer was lost");
        }
    }

    /// Takes the newest filled frame whose deadline is at or before `deadline`, recycling
    /// the older ones it passes over. Frames for later deadlines stay queued.
    pub fn take_newest_due(&mut self, deadline: u64) -> Option<Frame> {
        let mut newest: Option<Frame> = None;
        while self.filled.first().is_some_and(|f| f.deadline <= deadline) {
            let Some(frame) = self.filled.try_pop() else {
                break;
            };
            if let Some(old) = newest.replace(frame) {
                self.recycle(old);
            }
        }
        newest
    }

    /// Whether no filled frame is waiting.
    pub fn nothing_filled(&self) -> bool {
        self.filled.is_empty()
    }
}

/// Allocates the pool (all buffers at the output size) and splits the two rings.
pub fn frame_pool(width: u32, height: u32) -> (ProducerRings, DisplayRings) {
    let (mut free_prod, free_cons) = HeapRb::<Frame>::new(POOL_FRAMES).split();
    let (filled_prod, filled_cons) = HeapRb::<Frame>::new(POOL_FRAMES).split();
    for _ in 0..POOL_FRAMES {
        if free_prod.try_push(Frame::blank(width, height)).is_err() {
            unreachable!("the free ring holds the whole pool");
        }
    }
    (
        ProducerRings {
            free: free_cons,
            filled: filled_prod,
        },
        DisplayRings {
            filled: filled_cons,
            free: free_prod,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn newest_due_frame_wins_and_older_ones_return_to_the_pool() {
        let (mut p, mut d) = frame_pool(2, 2);
        for deadline in [4, 5, 7] {
            let mut f = p.free.try_pop().unwrap();
            f.deadline = deadline;
            p.filled.try_push(f).unwrap();
        }
        assert!(p.free.try_pop().is_none(), "pool is exhausted");
        let f = d.take_newest_due(6).unwrap();
        assert_eq!(f.deadline, 5);
        // Frame 4 went back to the free ring; frame 7 still waits.
        assert_eq!(p.free.occupied_len(), 1);
        assert_eq!(d.filled.first().unwrap().deadline, 7);
        assert!(d.take_newest_due(6).is_none());
        d.recycle(f);
        assert_eq!(p.free.occupied_len(), 2);
    }
}
