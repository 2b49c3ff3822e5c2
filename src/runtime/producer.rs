//! The producer thread: owns the playback state and draws frame after frame into buffers
//! from the pool, paced to start each frame one lead time before its deadline.
//!
//! Pacing bounds control latency: a control or swap that arrives while the producer waits
//! shows in the very next frame, one that arrives during a render in the one after, so a
//! change is on screen within one period plus the lead (the adaptive lead is half a period
//! for fast content, so at most about 1.5 periods). If the producer falls behind the clock
//! it skips ahead to the first frame whose deadline is still ahead.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, select};
use ringbuf::traits::{Consumer, Producer};

use super::clock::Clock;
use super::content::Content;
use super::metrics::Metrics;
use super::playback::Playback;
use super::pool::ProducerRings;
use crate::thread_cpu::FrameCpu;

/// A playback control from the display loop (a key press) or a test.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    /// Freeze or resume the picture.
    TogglePause,
    /// While paused, advance one frame.
    Step,
}

/// A control with the moment it was issued, for latency measurement.
#[derive(Clone, Copy, Debug)]
pub struct ControlMsg {
    /// What to do.
    pub control: Control,
    /// When the user (or test) asked for it.
    pub issued: Instant,
}

/// New prepared content for the producer to swap in at a frame boundary.
pub struct Swap<C> {
    /// The content.
    pub content: Arc<C>,
    /// When it was ready (prepared off the producer), for latency measurement.
    pub issued: Instant,
}

/// Flags shared by the producer, the display loop and the signal handler.
#[derive(Default)]
pub struct Shared {
    /// Set to end playback (quit key, frame limit, or a signal: `signal-hook` sets it).
    pub stop: Arc<AtomicBool>,
    /// Set by the producer while playback is paused, so repeats are not misses.
    pub paused: AtomicBool,
}

/// How the producer paces itself.
#[derive(Clone, Copy, Debug)]
pub struct Pacing {
    /// How long before its deadline a frame is started; `None` adapts it to recent
    /// production times (see [`AdaptiveLead`]).
    pub lead: Option<Duration>,
}

/// The longest the producer waits without looking at the stop flag (a clock whose epoch is
/// hours ahead must still stop at once).
const MAX_WAIT: Duration = Duration::from_millis(100);

/// Frames of production-time history the adaptive lead looks at.
const LEAD_HISTORY: usize = 64;

/// A start-ahead time long enough for recent frames: twice the slowest of the last
/// [`LEAD_HISTORY`] production times plus 2 ms, at least half a period (headroom for a
/// preempted frame), at most one period. A shorter lead means a control change waits less
/// for the next frame to start: control latency is at most one period plus the lead.
pub struct AdaptiveLead {
    recent_ns: [u64; LEAD_HISTORY],
    at: usize,
    period: Duration,
}

impl AdaptiveLead {
    /// Starts at one period (nothing measured yet).
    pub fn new(period: Duration) -> Self {
        AdaptiveLead {
            recent_ns: [period.as_nanos() as u64; LEAD_HISTORY],
            at: 0,
            period,
        }
    }

    /// Records one production time.
    pub fn record(&mut self, ns: u64) {
        self.recent_ns[self.at] = ns;
        self.at = (self.at + 1) % LEAD_HISTORY;
    }

    /// The lead to use now.
    pub fn lead(&self) -> Duration {
        let slowest = self.recent_ns.iter().copied().max().unwrap_or(0);
        let want = Duration::from_nanos(2 * slowest) + Duration::from_millis(2);
        want.clamp(self.period / 2, self.period)
    }
}

/// The producer's inputs.
pub struct ProducerParts<C: Content> {
    /// What to draw.
    pub playback: Playback<C>,
    /// When frames are due.
    pub clock: Clock,
    /// Buffers in and frames out.
    pub rings: ProducerRings,
    /// New content from the watcher.
    pub swaps: Receiver<Swap<C>>,
    /// Controls from the display loop.
    pub controls: Receiver<ControlMsg>,
    /// Stop and pause flags.
    pub shared: Arc<Shared>,
    /// Counters.
    pub metrics: Arc<Metrics>,
    /// Pacing.
    pub pacing: Pacing,
}

struct Schedule {
    /// The next deadline index to draw at least.
    next_deadline: u64,
    /// Content frame = deadline - offset (offset grows while paused).
    offset: u64,
    paused: bool,
    steps: u64,
    resync: bool,
    /// On resume, jump back to the wall clock (epoch mode) instead of continuing.
    rejoin_clock: bool,
    last_content_n: Option<u64>,
    control_seq: u64,
    control_issued: Option<Instant>,
}

/// Runs the producer until `shared.stop` is set.
pub fn run_producer<C: Content>(parts: ProducerParts<C>) {
    let ProducerParts {
        mut playback,
        clock,
        mut rings,
        swaps,
        controls,
        shared,
        metrics,
        pacing,
    } = parts;
    let mut sched = Schedule {
        next_deadline: 0,
        offset: 0,
        paused: false,
        steps: 0,
        resync: false,
        rejoin_clock: clock.is_epoch(),
        last_content_n: None,
        control_seq: 0,
        control_issued: None,
    };
    let mut pending: Option<(Swap<C>, u64)> = None;
    let idle_wait = clock.period() / 4;
    let mut adaptive = AdaptiveLead::new(clock.period());
    while !shared.stop.load(Ordering::Relaxed) {
        let earliest = clock.next_index_after(Instant::now());
        let deadline = sched.next_deadline.max(earliest);
        let start_at = clock
            .deadline(deadline)
            .checked_sub(pacing.lead.unwrap_or_else(|| adaptive.lead()))
            .unwrap_or_else(Instant::now);
        let idle = sched.paused && sched.steps == 0;
        let wake = if idle {
            Instant::now() + idle_wait
        } else {
            start_at
        };
        // Wait for the start time, handling controls and swaps as they arrive.
        select! {
            recv(controls) -> msg => {
                if let Ok(msg) = msg {
                    apply_control(&mut sched, msg, &shared);
                }
                continue;
            }
            recv(swaps) -> swap => {
                if let Ok(swap) = swap {
                    pending = Some((swap, clock.swap_frame(deadline)));
                }
                continue;
            }
            default(wake.saturating_duration_since(Instant::now()).min(MAX_WAIT)) => {}
        }
        if idle || Instant::now() < start_at {
            continue;
        }
        let Some(mut frame) = rings.free.try_pop() else {
            std::thread::park_timeout(Duration::from_millis(1));
            continue;
        };
        // Re-read the clock: the wait may have overslept.
        let deadline = sched
            .next_deadline
            .max(clock.next_index_after(Instant::now()));
        if sched.last_content_n.is_some() && !sched.paused && deadline > sched.next_deadline {
            metrics.add_skipped(deadline - sched.next_deadline);
        }
        let content_n = content_frame(&mut sched, deadline);
        if let Some((_, at)) = &pending
            && deadline >= *at
            && let Some((swap, _)) = pending.take()
        {
            playback.swap(swap.content, content_n);
            metrics.reload_applied();
            sched.control_seq += 1;
            sched.control_issued = Some(swap.issued);
        }
        let (t, cpu) = (Instant::now(), FrameCpu::start());
        playback.render(content_n, &mut frame.pixmap);
        frame.render_ns = t.elapsed().as_nanos() as u64;
        frame.render_cpu_ns = cpu.finish();
        adaptive.record(frame.render_ns);
        frame.deadline = deadline;
        frame.content_n = content_n;
        frame.control_seq = sched.control_seq;
        frame.control_issued = sched.control_issued;
        sched.last_content_n = Some(content_n);
        sched.next_deadline = deadline + 1;
        if rings.filled.try_push(frame).is_err() {
            // The filled ring holds the whole pool, so this would be a bug.
            tracing::error!("frame pool: filled ring full, a buffer was lost");
        }
    }
}

fn apply_control(sched: &mut Schedule, msg: ControlMsg, shared: &Shared) {
    match msg.control {
        Control::TogglePause => {
            sched.paused = !sched.paused;
            sched.steps = 0;
            if !sched.paused {
                sched.resync = true;
            }
            shared.paused.store(sched.paused, Ordering::Relaxed);
        }
        Control::Step if sched.paused => sched.steps += 1,
        Control::Step => return,
    }
    sched.control_seq += 1;
    sched.control_issued = Some(msg.issued);
}

/// The content frame to draw at `deadline`, updating the pause offset.
fn content_frame(sched: &mut Schedule, deadline: u64) -> u64 {
    let next_content = sched.last_content_n.map_or(0, |n| n + 1);
    if sched.paused {
        // A step: the next content frame, shown at the next deadline.
        sched.steps -= 1;
        sched.offset = deadline.saturating_sub(next_content);
    } else if sched.resync {
        sched.resync = false;
        sched.offset = if sched.rejoin_clock {
            0
        } else {
            deadline.saturating_sub(next_content)
        };
    }
    deadline - sched.offset.min(deadline)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adaptive_lead_follows_the_slowest_recent_frame_within_bounds() {
        let period = Duration::from_nanos(33_333_333);
        let mut lead = AdaptiveLead::new(period);
        assert_eq!(lead.lead(), period, "nothing measured: a whole period");
        for _ in 0..LEAD_HISTORY {
            lead.record(300_000);
        }
        assert_eq!(lead.lead(), period / 2);
        lead.record(9_000_000);
        assert_eq!(lead.lead(), Duration::from_millis(20));
        lead.record(40_000_000);
        assert_eq!(lead.lead(), period);
    }
}
