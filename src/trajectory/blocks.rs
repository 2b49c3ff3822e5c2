//! Determinism by blocks: a recursive motion whose value at frame n depends on
//! (parameters, seed, n) alone, at bounded cost.
//!
//! Time is cut into blocks of `block_frames`. Block b's generator starts `fade_frames`
//! before the block (after its own warm-up, seeded by the source seed and b) and runs to the
//! block's end; over the last `fade_frames` of block b the output cross-fades from block b's
//! generator into block b+1's. A late start, a skipped frame or a second screen computes any
//! frame from at most one warm-up and one block of steps per generator, and gets the same
//! bits as a player that stepped there frame by frame.

/// A recursive process that can be restarted at the start of any block.
pub trait BlockGenerator: Send {
    /// Resets the process so that the next [`BlockGenerator::next_value`] is the value at
    /// `first_frame`, the first frame of block `block`'s range (after a warm-up seeded by the
    /// source seed and `block`).
    fn start(&mut self, block: u64, first_frame: u64);
    /// The value at the next frame.
    fn next_value(&mut self) -> f64;
}

/// One generator and where it stands.
#[derive(Debug)]
struct Slot<G> {
    generator: G,
    /// The block it is running, or None when never started.
    block: Option<u64>,
    /// The frame of the value [`Slot::last`] holds.
    frame: u64,
    last: f64,
}

impl<G: BlockGenerator> Slot<G> {
    /// The generator's value at `frame` of `block`, stepping forward when it can and
    /// restarting the block when it must.
    fn value_at(&mut self, block: u64, frame: u64, first: u64) -> f64 {
        let reusable = self.block == Some(block) && self.frame <= frame;
        if !reusable {
            self.generator.start(block, first);
            self.block = Some(block);
            self.frame = first;
            self.last = self.generator.next_value();
        }
        while self.frame < frame {
            self.last = self.generator.next_value();
            self.frame += 1;
        }
        self.last
    }
}

/// A [`crate::motion::MotionSource`]-ready wrapper that makes a [`BlockGenerator`]
/// a function of the frame index.
#[derive(Debug)]
pub struct Blocked<G> {
    slots: [Slot<G>; 2],
    /// Which slot runs the current block.
    current: usize,
    block_frames: u64,
    fade_frames: u64,
}

impl<G: BlockGenerator> Blocked<G> {
    /// Wraps two copies of a generator (one runs the current block, one fades in the next)
    /// with blocks of `block_frames` frames cross-faded over `fade_frames` (clamped to less
    /// than a block).
    pub fn new(make: impl Fn() -> G, block_frames: u64, fade_frames: u64) -> Blocked<G> {
        let block_frames = block_frames.max(2);
        let slot = || Slot {
            generator: make(),
            block: None,
            frame: 0,
            last: 0.0,
        };
        Blocked {
            slots: [slot(), slot()],
            current: 0,
            block_frames,
            fade_frames: fade_frames.min(block_frames - 1),
        }
    }

    /// The first frame of block `b`'s generator range.
    fn first_frame(&self, b: u64) -> u64 {
        (b * self.block_frames).saturating_sub(self.fade_frames)
    }

    /// The value at frame `n`.
    pub fn value(&mut self, n: u64) -> f64 {
        let b = n / self.block_frames;
        let offset = n % self.block_frames;
        let other = 1 - self.current;
        if self.slots[self.current].block != Some(b) && self.slots[other].block == Some(b) {
            self.current = other;
        }
        let first = self.first_frame(b);
        let here = self.slots[self.current].value_at(b, n, first);
        let fade_start = self.block_frames - self.fade_frames;
        if offset < fade_start {
            return here;
        }
        let first_next = self.first_frame(b + 1);
        let next = self.slots[1 - self.current].value_at(b + 1, n, first_next);
        let x = (offset - fade_start + 1) as f64 / (self.fade_frames + 1) as f64;
        let w = x * x * (3.0 - 2.0 * x);
        here + w * (next - here)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A generator whose value at frame f of block b is known in closed form, so the test
    /// can check which block every frame came from.
    #[derive(Debug)]
    struct Counter {
        block: u64,
        frame: u64,
    }

    impl BlockGenerator for Counter {
        fn start(&mut self, block: u64, first_frame: u64) {
            self.block = block;
            self.frame = first_frame;
        }
        fn next_value(&mut self) -> f64 {
            let v = self.block as f64 * 1e6 + self.frame as f64;
            self.frame += 1;
            v
        }
    }

    #[test]
    fn random_access_equals_stepping_and_fades_between_blocks() {
        let make = || Blocked::new(|| Counter { block: 0, frame: 0 }, 100, 10);
        let mut stepped = make();
        let seq: Vec<f64> = (0..450).map(|n| stepped.value(n)).collect();
        for n in [0u64, 5, 89, 90, 95, 99, 100, 101, 250, 449] {
            let mut fresh = make();
            assert_eq!(fresh.value(n), seq[n as usize], "frame {n}");
        }
        // Inside a block, the value is block b's own.
        assert_eq!(seq[50], 50.0);
        assert_eq!(seq[150], 1e6 + 150.0);
        // In the fade, strictly between the two blocks' values.
        assert!(seq[95] > 95.0 && seq[95] < 1e6 + 95.0);
        // Backwards jumps work too.
        let mut back = make();
        back.value(300);
        assert_eq!(back.value(120), seq[120]);
    }
}
