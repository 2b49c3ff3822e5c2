//! The CPU time the calling thread has run, and the CPU time spent by render band threads:
//! what a frame cost the machine, as opposed to how long it took on a clock that also runs
//! while the thread waits for a core. On a shared host a frame that took long on the wall
//! clock but little CPU time was descheduled, not slow.

use std::sync::atomic::{AtomicU64, Ordering};

/// CPU time run by the calling thread so far, in nanoseconds (the thread CPU clock);
/// `None` where the platform has none.
pub fn thread_cpu_ns() -> Option<u64> {
    #[cfg(target_os = "linux")]
    {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `clock_gettime` writes one `timespec`, which `ts` is.
        let ok = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) } == 0;
        ok.then(|| ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64)
    }
    #[cfg(not(target_os = "linux"))]
    None
}

/// CPU time run by helper threads drawing bands of frames (all of them in this process),
/// added after each job they take.
static BAND_THREADS_CPU_NS: AtomicU64 = AtomicU64::new(0);

/// Adds `ns` of a band thread's CPU time to [`band_threads_cpu_ns`].
pub(crate) fn add_band_thread_cpu(ns: u64) {
    BAND_THREADS_CPU_NS.fetch_add(ns, Ordering::Relaxed);
}

/// CPU time run by band helper threads so far (nanoseconds, all renderers of the process):
/// the difference across one frame is what the frame's second band cost.
pub fn band_threads_cpu_ns() -> u64 {
    BAND_THREADS_CPU_NS.load(Ordering::Relaxed)
}

/// Measures the CPU time of producing one frame: the calling thread's and that of the band
/// threads it handed work to, between [`FrameCpu::start`] and [`FrameCpu::finish`].
#[derive(Clone, Copy, Debug)]
pub struct FrameCpu {
    own: Option<u64>,
    bands: u64,
}

impl FrameCpu {
    /// Starts measuring on the calling thread.
    pub fn start() -> FrameCpu {
        FrameCpu {
            own: thread_cpu_ns(),
            bands: band_threads_cpu_ns(),
        }
    }

    /// CPU nanoseconds since [`FrameCpu::start`] (same thread); `None` without a thread
    /// CPU clock.
    pub fn finish(self) -> Option<u64> {
        let own = thread_cpu_ns()?.saturating_sub(self.own?);
        Some(own + band_threads_cpu_ns().saturating_sub(self.bands))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_thread_clock_counts_work_and_not_sleep() {
        let Some(t0) = thread_cpu_ns() else {
            eprintln!("skipping: no thread CPU clock on this platform");
            return;
        };
        std::thread::sleep(std::time::Duration::from_millis(50));
        let slept = thread_cpu_ns().unwrap() - t0;
        assert!(slept < 10_000_000, "sleeping 50 ms cost {slept} ns of CPU");
        // Spin until the clock has counted 20 ms of work: however long a busy host keeps
        // this thread from a core, the clock must get there (a stuck clock would not).
        let (start, mut x) = (std::time::Instant::now(), 1u64);
        while thread_cpu_ns().unwrap() - t0 - slept < 20_000_000 {
            x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
            let waited = start.elapsed();
            assert!(waited.as_secs() < 60, "no 20 ms of CPU time in {waited:?}");
        }
    }
}
