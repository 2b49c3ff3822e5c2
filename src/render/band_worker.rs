//! A second thread for drawing one frame in two bands at once, so that a 1080p frame costs
//! about half its single-core time on a two-core machine.
//!
//! The calling thread and the worker take bands from a shared counter until none is left,
//! so if the worker is slow to wake (a descheduled core) the caller simply draws every band
//! itself instead of waiting. Handing work over uses a mutex, a condition variable and an
//! atomic counter: nothing is allocated per frame.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;

use crate::thread_cpu::{add_band_thread_cpu, thread_cpu_ns};

/// The bands of one frame: band `i` is drawn by `draw(i)` for `i` in `0..count`.
#[derive(Clone, Copy)]
struct Job {
    /// A `&dyn Fn(usize) + Sync` whose lifetime was erased; see [`BandWorker::run`] for why
    /// it is never used after its owner returns.
    draw: *const (dyn Fn(usize) + Sync + 'static),
    count: usize,
}

// SAFETY: the pointee is `Sync`, so calling it from the worker is sound; the pointer's
// lifetime is guarded by `BandWorker::run` (it waits until the worker stops using it).
unsafe impl Send for Job {}

/// What the worker is doing.
enum Slot {
    /// Waiting for a job.
    Idle,
    /// A job posted and not yet picked up.
    Posted(Job),
    /// Picked up; the worker is taking bands.
    Running,
    /// Done with the job (and whether a band panicked on it).
    Finished { panicked: bool },
    /// The worker should exit.
    Quit,
}

struct Shared {
    slot: Mutex<Slot>,
    changed: Condvar,
    /// The next band to take.
    next: AtomicUsize,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Slot> {
        // Nothing panics while holding the lock, but a poisoned lock holds a valid slot.
        self.slot.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn wait<'a>(&self, guard: MutexGuard<'a, Slot>) -> MutexGuard<'a, Slot> {
        self.changed
            .wait(guard)
            .unwrap_or_else(PoisonError::into_inner)
    }

    /// Draws bands until none is left to take.
    fn take_bands(&self, draw: &(dyn Fn(usize) + Sync), count: usize) {
        loop {
            let i = self.next.fetch_add(1, Ordering::AcqRel);
            if i >= count {
                return;
            }
            draw(i);
        }
    }
}

/// A thread kept ready to draw bands of frames alongside the caller.
pub struct BandWorker {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for BandWorker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("BandWorker")
    }
}

impl BandWorker {
    /// Starts the worker thread (named `render-band`).
    pub fn spawn() -> std::io::Result<BandWorker> {
        let shared = Arc::new(Shared {
            slot: Mutex::new(Slot::Idle),
            changed: Condvar::new(),
            next: AtomicUsize::new(0),
        });
        let theirs = shared.clone();
        let thread = std::thread::Builder::new()
            .name("render-band".into())
            .spawn(move || {
                run_on_any_core();
                work(&theirs)
            })?;
        Ok(BandWorker {
            shared,
            thread: Some(thread),
        })
    }

    /// Calls `draw(i)` once for every `i` in `0..count`, on this thread and the worker at
    /// once, and returns when all calls have returned. Panics if a call panicked.
    pub fn run(&mut self, count: usize, draw: &(dyn Fn(usize) + Sync)) {
        self.shared.next.store(0, Ordering::Release);
        // SAFETY: only the lifetime is changed. The worker calls the pointer between picking
        // the job up (`Posted` -> `Running`) and reporting `Finished`; `Finish` below
        // revokes a job not yet picked up or waits for `Finished`, on return and on unwind
        // alike, so the pointer is never used after `draw` goes out of scope.
        let erased: *const (dyn Fn(usize) + Sync + 'static) =
            unsafe { std::mem::transmute(draw as *const (dyn Fn(usize) + Sync + '_)) };
        *self.shared.lock() = Slot::Posted(Job {
            draw: erased,
            count,
        });
        self.shared.changed.notify_all();
        let finish = Finish(&self.shared);
        self.shared.take_bands(draw, count);
        let panicked = finish.wait();
        assert!(
            !panicked,
            "a band of the frame panicked on the render-band thread"
        );
    }
}

/// Ends a [`BandWorker::run`]: takes back a job the worker has not picked up, or waits for
/// it to finish. Runs on drop too, so a panic in the caller's band cannot leave the worker
/// holding a dangling job.
struct Finish<'a>(&'a Shared);

impl Finish<'_> {
    /// Whether a band on the worker panicked.
    fn wait(self) -> bool {
        let panicked = self.settle();
        std::mem::forget(self);
        panicked
    }

    fn settle(&self) -> bool {
        let mut slot = self.0.lock();
        loop {
            match *slot {
                Slot::Posted(_) | Slot::Idle => {
                    *slot = Slot::Idle;
                    return false;
                }
                Slot::Finished { panicked } => {
                    *slot = Slot::Idle;
                    return panicked;
                }
                Slot::Running => slot = self.0.wait(slot),
                Slot::Quit => return false,
            }
        }
    }
}

impl Drop for Finish<'_> {
    fn drop(&mut self) {
        self.settle();
    }
}

impl Drop for BandWorker {
    fn drop(&mut self) {
        *self.shared.lock() = Slot::Quit;
        self.shared.changed.notify_all();
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// Lets the calling thread run on every core. A new thread inherits its parent's
/// affinity, and the runtime pins its producer to one core: a worker started from it would
/// share that core and draw nothing in parallel.
fn run_on_any_core() {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: `cpu_set_t` is plain data, zeroed is the empty set, and CPU_SET and
        // sched_setaffinity only read and write the set they are given (CPUs that do not
        // exist are ignored by the kernel).
        let ok = unsafe {
            let mut all: libc::cpu_set_t = std::mem::zeroed();
            for cpu in 0..libc::CPU_SETSIZE as usize {
                libc::CPU_SET(cpu, &mut all);
            }
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &all) == 0
        };
        if !ok {
            tracing::warn!(
                "render-band thread: cannot widen its core affinity: {}",
                std::io::Error::last_os_error()
            );
        }
    }
}

/// The worker's loop: pick up a posted job, take bands, report, wait for the next.
fn work(shared: &Shared) {
    let mut slot = shared.lock();
    loop {
        match *slot {
            Slot::Posted(job) => {
                *slot = Slot::Running;
                drop(slot);
                // SAFETY: the job is alive until we report `Finished` (see `run`).
                let draw = unsafe { &*job.draw };
                let cpu_before = thread_cpu_ns();
                let outcome = catch_unwind(AssertUnwindSafe(|| {
                    shared.take_bands(draw, job.count);
                }));
                if let (Some(before), Some(after)) = (cpu_before, thread_cpu_ns()) {
                    add_band_thread_cpu(after.saturating_sub(before));
                }
                slot = shared.lock();
                *slot = Slot::Finished {
                    panicked: outcome.is_err(),
                };
                shared.changed.notify_all();
            }
            Slot::Quit => return,
            _ => slot = shared.wait(slot),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU64;

    #[test]
    fn every_band_is_drawn_exactly_once_per_run() {
        let mut worker = BandWorker::spawn().unwrap();
        let counts: Vec<AtomicU64> = (0..5).map(|_| AtomicU64::new(0)).collect();
        let threads = Mutex::new(std::collections::HashSet::new());
        for _ in 0..2000 {
            worker.run(counts.len(), &|i| {
                counts[i].fetch_add(1, Ordering::Relaxed);
                threads.lock().unwrap().insert(std::thread::current().id());
                std::thread::sleep(std::time::Duration::from_micros(20));
            });
        }
        assert!(counts.iter().all(|c| c.load(Ordering::Relaxed) == 2000));
        assert_eq!(threads.lock().unwrap().len(), 2, "both threads drew bands");
    }

    #[test]
    fn bands_borrow_the_callers_data() {
        let mut worker = BandWorker::spawn().unwrap();
        let mut rows = vec![0u32; 64];
        for round in 1..=50u32 {
            let bands: Vec<Mutex<&mut [u32]>> = rows.chunks_mut(16).map(Mutex::new).collect();
            worker.run(bands.len(), &|i| {
                for v in bands[i].lock().unwrap().iter_mut() {
                    *v += round + i as u32;
                }
            });
        }
        for (k, v) in rows.iter().enumerate() {
            assert_eq!(*v, (1..=50).sum::<u32>() + 50 * (k as u32 / 16));
        }
    }

    #[test]
    fn a_panicking_band_on_the_worker_is_reported_and_the_worker_goes_on() {
        let mut worker = BandWorker::spawn().unwrap();
        let main = std::thread::current().id();
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            for _ in 0..200 {
                worker.run(2, &|i| {
                    if std::thread::current().id() != main && i == 1 {
                        panic!("band {i} failed");
                    }
                    std::thread::sleep(std::time::Duration::from_micros(200));
                });
            }
        }));
        assert!(outcome.is_err(), "the worker took a band at least once");
        let done = AtomicU64::new(0);
        worker.run(2, &|_| {
            done.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(done.load(Ordering::Relaxed), 2);
    }
}
