//! The frame clock: frame `n` is due at an absolute deadline `origin + n / fps`.
//!
//! Deadlines are computed from the frame index in integer nanoseconds (never accumulated),
//! so pacing does not drift. The origin is either "now plus a short start margin" or, with
//! `--epoch`, a Unix time shared by every screen of a video wall: then frame `n` is due at
//! `epoch + n / fps` of the wall clock and screens with synchronised clocks agree.

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

const NANOS_PER_SECOND: u128 = 1_000_000_000;

/// Maps frame indices to monotonic-clock deadlines and back.
#[derive(Clone, Copy, Debug)]
pub struct Clock {
    fps: u32,
    /// A monotonic instant taken at construction.
    base: Instant,
    /// Nanoseconds from the clock's origin (frame 0) to `base`; negative when frame 0 is
    /// still in the future.
    base_ns: i128,
    epoch: bool,
}

impl Clock {
    /// A clock whose frame 0 is due `margin` from now.
    pub fn starting_in(fps: u32, margin: Duration) -> Self {
        Clock {
            fps: fps.max(1),
            base: Instant::now(),
            base_ns: -(margin.as_nanos() as i128),
            epoch: false,
        }
    }

    /// A clock whose frame 0 was (or will be) due at `epoch_seconds` of the Unix wall clock.
    pub fn from_epoch(fps: u32, epoch_seconds: u64) -> Self {
        let base = Instant::now();
        let wall = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .unwrap_or(Duration::ZERO)
            .as_nanos() as i128;
        Clock {
            fps: fps.max(1),
            base,
            base_ns: wall - epoch_seconds as i128 * NANOS_PER_SECOND as i128,
            epoch: true,
        }
    }

    /// Frames per second.
    pub fn fps(&self) -> u32 {
        self.fps
    }

    /// Whether frame 0 is pinned to a wall-clock epoch (a video wall).
    pub fn is_epoch(&self) -> bool {
        self.epoch
    }

    /// The frame period.
    pub fn period(&self) -> Duration {
        Duration::from_nanos((NANOS_PER_SECOND / self.fps as u128) as u64)
    }

    fn offset_ns(&self, n: u64) -> i128 {
        (n as u128 * NANOS_PER_SECOND / self.fps as u128) as i128
    }

    /// When frame `n` is due. Deadlines before the clock was made are clamped to that moment.
    pub fn deadline(&self, n: u64) -> Instant {
        let rel = self.offset_ns(n) - self.base_ns;
        if rel <= 0 {
            self.base
        } else {
            self.base + Duration::from_nanos(rel.min(u64::MAX as i128) as u64)
        }
    }

    /// The index of the latest frame whose deadline is at or before `t`, or `None` before
    /// frame 0 is due.
    pub fn index_at(&self, t: Instant) -> Option<u64> {
        let since_origin = t.saturating_duration_since(self.base).as_nanos() as i128 + self.base_ns;
        if since_origin < 0 {
            return None;
        }
        // Deadlines are rounded down to whole nanoseconds: step up when the next one is due.
        let n = (since_origin as u128 * self.fps as u128 / NANOS_PER_SECOND) as u64;
        Some(if self.offset_ns(n + 1) <= since_origin {
            n + 1
        } else {
            n
        })
    }

    /// The first frame index whose deadline is still ahead of `t`.
    pub fn next_index_after(&self, t: Instant) -> u64 {
        self.index_at(t).map_or(0, |n| n + 1)
    }

    /// The frame at which a content swap seen before frame `n` takes effect: on an epoch
    /// clock the next whole second (so every screen of a wall swaps together), else `n`.
    pub fn swap_frame(&self, n: u64) -> u64 {
        if self.epoch {
            n.div_ceil(self.fps as u64) * self.fps as u64
        } else {
            n
        }
    }
}

/// Sleeps until `deadline`: a coarse sleep, then a short spin for the last fraction of a
/// millisecond (thread sleeps overshoot by tens of microseconds).
pub fn sleep_until(deadline: Instant) {
    const SPIN: Duration = Duration::from_micros(300);
    loop {
        let now = Instant::now();
        if now >= deadline {
            return;
        }
        let left = deadline - now;
        if left > SPIN {
            std::thread::sleep(left - SPIN);
        } else {
            std::hint::spin_loop();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deadlines_are_exact_multiples_of_the_period() {
        let c = Clock::starting_in(30, Duration::from_millis(10));
        let d0 = c.deadline(0);
        assert_eq!(c.deadline(30) - d0, Duration::from_secs(1));
        assert_eq!(c.deadline(3_000_000) - d0, Duration::from_secs(100_000));
        assert_eq!(c.index_at(d0), Some(0));
        assert_eq!(c.index_at(c.deadline(7)), Some(7));
        assert_eq!(c.index_at(c.deadline(7) - Duration::from_nanos(1)), Some(6));
        assert_eq!(c.index_at(d0 - Duration::from_millis(1)), None);
    }

    #[test]
    fn epoch_clock_places_now_at_the_elapsed_frame() {
        let now = SystemTime::now().duration_since(UNIX_EPOCH).unwrap();
        let epoch = now.as_secs() - 100;
        let c = Clock::from_epoch(30, epoch);
        let n = c.index_at(Instant::now()).unwrap();
        let want = ((now.as_secs_f64() - epoch as f64) * 30.0) as u64;
        assert!(n.abs_diff(want) <= 2, "{n} vs {want}");
        assert_eq!(c.swap_frame(3001), 3030);
        assert_eq!(c.swap_frame(3030), 3030);
    }
}
