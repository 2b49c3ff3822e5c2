//! The display loop, on the main thread: at every absolute deadline it presents the frame
//! drawn for it or, if that frame is not ready, shows the last frame again and counts a
//! miss. It never shows a buffer the producer is still writing: buffers only change hands
//! through the rings.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::thread::Thread;
use std::time::{Duration, Instant};

use crossbeam_channel::Sender;

use super::clock::{Clock, sleep_until};
use super::metrics::Metrics;
use super::pool::{DisplayRings, Frame};
use super::producer::{Control, ControlMsg, Shared};
use super::sink::{Input, Sink};
use super::systemd::Notifier;

/// Why playback ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// The requested number of frames was presented.
    Limit,
    /// Q, Esc or the window was closed.
    Quit,
    /// The stop flag was set (SIGINT, SIGTERM, or the embedding program).
    Stopped,
    /// The sink's reader went away (the other end of a pipe closed, as when `ffmpeg` is
    /// stopped by the same Ctrl-C): playback is over, not failed.
    OutputClosed,
}

/// Whether a sink error is its reader closing the output (a broken pipe), which ends
/// playback like a stop signal instead of failing it.
pub fn is_output_closed(err: &anyhow::Error) -> bool {
    err.chain().any(|e| {
        e.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// The display loop's inputs.
pub struct DisplayParts {
    /// Frames in, buffers back.
    pub rings: DisplayRings,
    /// When frames are due.
    pub clock: Clock,
    /// Stop and pause flags.
    pub shared: Arc<Shared>,
    /// Where measurements go.
    pub metrics: Arc<Metrics>,
    /// Key presses for the producer.
    pub controls: Sender<ControlMsg>,
    /// Reload requests (R key) for the watcher, if one runs.
    pub reloads: Option<Sender<()>>,
    /// The producer thread, woken when a buffer comes back.
    pub producer: Thread,
    /// Stop after this many deadlines.
    pub limit: Option<u64>,
    /// Where S saves screenshots.
    pub screenshot_dir: PathBuf,
    /// systemd notifications, if run by systemd.
    pub notifier: Option<Notifier>,
}

/// How long after the first deadline to wait for its frame before giving up (the producer
/// died).
const FIRST_FRAME_TIMEOUT: Duration = Duration::from_secs(30);

/// Runs the display loop until a limit, a quit key or the stop flag.
pub fn run_display<S: Sink>(sink: &mut S, mut parts: DisplayParts) -> anyhow::Result<StopReason> {
    let reason = display_loop(sink, &mut parts);
    parts.shared.stop.store(true, Ordering::Relaxed);
    parts.producer.unpark();
    if let Some(n) = &parts.notifier {
        n.stopping();
    }
    match (reason, sink.finish()) {
        (Ok(reason), Ok(())) => Ok(reason),
        (Ok(_), Err(e)) if is_output_closed(&e) => Ok(StopReason::OutputClosed),
        (Ok(_), Err(e)) => Err(e),
        (Err(e), _) => Err(e),
    }
}

fn wait_first_frame(parts: &mut DisplayParts) -> anyhow::Result<Option<Frame>> {
    let give_up = parts.clock.deadline(0).max(Instant::now()) + FIRST_FRAME_TIMEOUT;
    loop {
        if parts.shared.stop.load(Ordering::Relaxed) {
            return Ok(None);
        }
        if let Some(f) = parts.rings.take_newest_due(u64::MAX) {
            return Ok(Some(f));
        }
        if Instant::now() > give_up {
            anyhow::bail!("the producer drew no frame in {FIRST_FRAME_TIMEOUT:?}");
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

fn display_loop<S: Sink>(sink: &mut S, parts: &mut DisplayParts) -> anyhow::Result<StopReason> {
    let Some(mut current) = wait_first_frame(parts)? else {
        return Ok(StopReason::Stopped);
    };
    let fps = parts.clock.fps() as u64;
    let mut deadline = current.deadline;
    let mut first = true;
    let mut presented = 0u64;
    let mut last_present: Option<Instant> = None;
    let mut last_seq = 0u64;
    let mut fresh_at_mark = 0u64;
    loop {
        sleep_until(parts.clock.deadline(deadline));
        let mut new_frame = first;
        if let Some(f) = parts.rings.take_newest_due(deadline) {
            parts.rings.recycle(std::mem::replace(&mut current, f));
            new_frame = true;
        }
        parts.producer.unpark();
        let fresh = new_frame && current.deadline == deadline;
        match sink.present(&current, fresh) {
            Ok(()) => {}
            Err(e) if is_output_closed(&e) => {
                tracing::info!("the output was closed by its reader: stopping");
                return Ok(StopReason::OutputClosed);
            }
            Err(e) => return Err(e),
        }
        let now = Instant::now();
        let latency = (new_frame && current.control_seq > last_seq)
            .then(|| {
                current
                    .control_issued
                    .map(|t| now.saturating_duration_since(t))
            })
            .flatten();
        if new_frame {
            last_seq = current.control_seq;
        }
        let interval = last_present.map(|t| now - t);
        last_present = Some(now);
        if !fresh && parts.shared.paused.load(Ordering::Relaxed) {
            parts.metrics.record_paused_presentation();
        } else {
            parts.metrics.record_presentation(
                fresh,
                interval,
                new_frame.then_some(current.render_ns),
                new_frame.then_some(current.render_cpu_ns).flatten(),
                latency,
            );
        }
        if first {
            first = false;
            if let Some(n) = &parts.notifier {
                n.ready();
            }
        }
        if let Some(n) = &mut parts.notifier {
            n.watchdog();
        }
        if deadline.is_multiple_of(fps) {
            parts.metrics.mark_second(&mut fresh_at_mark);
        }
        presented += 1;
        if parts.limit.is_some_and(|l| presented >= l) {
            return Ok(StopReason::Limit);
        }
        if parts.shared.stop.load(Ordering::Relaxed) {
            return Ok(StopReason::Stopped);
        }
        if handle_input(sink.poll_input(), &current, parts) {
            return Ok(StopReason::Quit);
        }
        // If presenting overran whole periods, those deadlines passed unshown: count them
        // as misses and rejoin the clock rather than presenting in a burst.
        let due = parts.clock.index_at(Instant::now()).unwrap_or(0);
        if due > deadline + 1 {
            parts.metrics.add_unshown_deadlines(due - deadline - 1);
            deadline = due;
        } else {
            deadline += 1;
        }
    }
}

/// Acts on keys; returns true on quit.
fn handle_input(input: Input, current: &Frame, parts: &DisplayParts) -> bool {
    if input == Input::default() {
        return false;
    }
    let issued = Instant::now();
    let send = |control| {
        let _ = parts.controls.try_send(ControlMsg { control, issued });
    };
    if input.pause {
        send(Control::TogglePause);
    }
    if input.step {
        send(Control::Step);
    }
    if input.reload
        && let Some(r) = &parts.reloads
    {
        let _ = r.try_send(());
    }
    if input.screenshot {
        let path = parts
            .screenshot_dir
            .join(format!("screenshot-{:08}.png", current.content_n));
        match current.pixmap.save_png(&path) {
            Ok(()) => tracing::info!("screenshot saved to {}", path.display()),
            Err(e) => tracing::warn!("screenshot failed: {e:#}"),
        }
    }
    input.quit
}
