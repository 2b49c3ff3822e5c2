//! Playback metrics: histograms of production time, presentation interval and jitter, and
//! control latency; counts of frames, misses, skips and reloads.
//!
//! The display loop records into [`Metrics`] once per deadline (a short uncontended lock,
//! no allocation); the watcher counts rejected reloads; the HTTP endpoint and the exit
//! report read [`Metrics::snapshot`].

use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use hdrhistogram::Histogram;
use serde::Serialize;

/// Longest duration the histograms resolve (longer values saturate): one minute.
const MAX_TRACKED_NS: u64 = 60_000_000_000;

struct Histograms {
    production: Histogram<u64>,
    production_cpu: Histogram<u64>,
    interval: Histogram<u64>,
    jitter: Histogram<u64>,
    control_latency: Histogram<u64>,
}

fn histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, MAX_TRACKED_NS, 3).expect("static histogram bounds are valid")
}

/// Metrics shared by the runtime's threads.
pub struct Metrics {
    fps: u32,
    started: Instant,
    histograms: Mutex<Histograms>,
    presented: AtomicU64,
    fresh: AtomicU64,
    misses: AtomicU64,
    skipped: AtomicU64,
    unshown: AtomicU64,
    reloads_applied: AtomicU64,
    reloads_rejected: AtomicU64,
    fresh_last_second: AtomicU64,
    last_reload: Mutex<String>,
}

/// Summary of one histogram, in milliseconds.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Summary {
    /// Number of values recorded.
    pub count: u64,
    /// Median.
    pub p50_ms: f64,
    /// 99th percentile.
    pub p99_ms: f64,
    /// Largest value.
    pub max_ms: f64,
    /// Mean.
    pub mean_ms: f64,
}

impl Summary {
    /// Summarises a histogram of nanoseconds (the bench summarises its own measurements
    /// with it too).
    pub fn of(h: &Histogram<u64>) -> Self {
        let ms = |ns: u64| ns as f64 / 1e6;
        if h.is_empty() {
            return Summary {
                count: 0,
                p50_ms: 0.0,
                p99_ms: 0.0,
                max_ms: 0.0,
                mean_ms: 0.0,
            };
        }
        Summary {
            count: h.len(),
            p50_ms: ms(h.value_at_quantile(0.5)),
            p99_ms: ms(h.value_at_quantile(0.99)),
            max_ms: ms(h.max()),
            mean_ms: h.mean() / 1e6,
        }
    }
}

/// Everything the runtime measured, as written by `--stats FILE.json`.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Stats {
    /// Frames per second of the clock.
    pub fps: u32,
    /// Seconds since playback started.
    pub seconds: f64,
    /// Deadlines met with a picture (fresh or repeated): one per deadline.
    pub frames_presented: u64,
    /// Deadlines met with the frame drawn for them.
    pub frames_fresh: u64,
    /// Deadlines whose frame was not shown (the last frame was shown again, or the sink
    /// was still busy).
    pub misses: u64,
    /// Frames the producer skipped to get back on the clock.
    pub frames_skipped: u64,
    /// Deadlines that passed while the sink was still busy (counted in `misses` too).
    pub deadlines_unshown: u64,
    /// Content swaps the producer applied.
    pub reloads_applied: u64,
    /// Reloads refused because the file was broken.
    pub reloads_rejected: u64,
    /// The last reload's outcome ("" before any).
    pub last_reload: String,
    /// Time the producer took per frame (wall clock, start to finish).
    pub production: Summary,
    /// CPU time per frame: the producer thread's plus its band threads' (empty without a
    /// thread CPU clock). Far below `production` means the threads waited for a core.
    pub production_cpu: Summary,
    /// Time between consecutive presentations.
    pub presentation_interval: Summary,
    /// |interval - period| per presentation.
    pub presentation_jitter: Summary,
    /// Control change (swap, key) to the first presented frame showing it.
    pub control_latency: Summary,
}

impl Metrics {
    /// Empty metrics for a clock at `fps`.
    pub fn new(fps: u32) -> Self {
        Metrics {
            fps,
            started: Instant::now(),
            histograms: Mutex::new(Histograms {
                production: histogram(),
                production_cpu: histogram(),
                interval: histogram(),
                jitter: histogram(),
                control_latency: histogram(),
            }),
            presented: AtomicU64::new(0),
            fresh: AtomicU64::new(0),
            misses: AtomicU64::new(0),
            skipped: AtomicU64::new(0),
            unshown: AtomicU64::new(0),
            reloads_applied: AtomicU64::new(0),
            reloads_rejected: AtomicU64::new(0),
            fresh_last_second: AtomicU64::new(0),
            last_reload: Mutex::new(String::new()),
        }
    }

    /// Records one presentation: whether the frame was fresh, the interval since the last
    /// presentation, and (for a fresh frame) its production time on the wall clock and in
    /// CPU time, and any control latency.
    pub fn record_presentation(
        &self,
        fresh: bool,
        interval: Option<Duration>,
        production_ns: Option<u64>,
        production_cpu_ns: Option<u64>,
        control_latency: Option<Duration>,
    ) {
        self.presented.fetch_add(1, Ordering::Relaxed);
        if fresh {
            self.fresh.fetch_add(1, Ordering::Relaxed);
        } else {
            self.misses.fetch_add(1, Ordering::Relaxed);
        }
        let mut h = self.histograms.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(iv) = interval {
            let ns = iv.as_nanos() as u64;
            let period = 1_000_000_000 / self.fps.max(1) as u64;
            h.interval.saturating_record(ns.max(1));
            h.jitter.saturating_record(ns.abs_diff(period).max(1));
        }
        if let Some(ns) = production_ns {
            h.production.saturating_record(ns.max(1));
        }
        if let Some(ns) = production_cpu_ns {
            h.production_cpu.saturating_record(ns.max(1));
        }
        if let Some(lat) = control_latency {
            h.control_latency
                .saturating_record((lat.as_nanos() as u64).max(1));
        }
    }

    /// Records a deadline shown while paused: presented, neither fresh nor a miss.
    pub fn record_paused_presentation(&self) {
        self.presented.fetch_add(1, Ordering::Relaxed);
    }

    /// Counts deadlines the display loop itself was too late to present (a slow sink).
    pub fn add_unshown_deadlines(&self, deadlines: u64) {
        self.misses.fetch_add(deadlines, Ordering::Relaxed);
        self.unshown.fetch_add(deadlines, Ordering::Relaxed);
    }

    /// Counts frames the producer skipped to stay on the clock.
    pub fn add_skipped(&self, frames: u64) {
        self.skipped.fetch_add(frames, Ordering::Relaxed);
    }

    /// Counts a content swap applied by the producer.
    pub fn reload_applied(&self) {
        self.reloads_applied.fetch_add(1, Ordering::Relaxed);
    }

    /// Records the outcome of a reload attempt: rejected attempts are counted.
    pub fn set_last_reload(&self, outcome: String, rejected: bool) {
        if rejected {
            self.reloads_rejected.fetch_add(1, Ordering::Relaxed);
        }
        *self.last_reload.lock().unwrap_or_else(|e| e.into_inner()) = outcome;
    }

    /// Called at every whole second of the clock: remembers how many fresh frames were shown
    /// during the last second, for `/health`.
    pub fn mark_second(&self, fresh_at_last_mark: &mut u64) {
        let now = self.fresh.load(Ordering::Relaxed);
        self.fresh_last_second
            .store(now - *fresh_at_last_mark, Ordering::Relaxed);
        *fresh_at_last_mark = now;
    }

    /// Fresh frames presented during the last whole second of the clock.
    pub fn fresh_last_second(&self) -> u64 {
        self.fresh_last_second.load(Ordering::Relaxed)
    }

    /// Deadlines presented so far (a counter: no lock).
    pub fn presented_total(&self) -> u64 {
        self.presented.load(Ordering::Relaxed)
    }

    /// Misses so far (a counter: no lock).
    pub fn misses_total(&self) -> u64 {
        self.misses.load(Ordering::Relaxed)
    }

    /// The last reload's outcome ("" before any), without touching the histograms.
    pub fn last_reload(&self) -> String {
        self.last_reload
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    /// Fresh frames presented so far.
    pub fn fresh_total(&self) -> u64 {
        self.fresh.load(Ordering::Relaxed)
    }

    /// A consistent copy of everything measured so far.
    pub fn snapshot(&self) -> Stats {
        let h = self.histograms.lock().unwrap_or_else(|e| e.into_inner());
        Stats {
            fps: self.fps,
            seconds: self.started.elapsed().as_secs_f64(),
            frames_presented: self.presented.load(Ordering::Relaxed),
            frames_fresh: self.fresh.load(Ordering::Relaxed),
            misses: self.misses.load(Ordering::Relaxed),
            frames_skipped: self.skipped.load(Ordering::Relaxed),
            deadlines_unshown: self.unshown.load(Ordering::Relaxed),
            reloads_applied: self.reloads_applied.load(Ordering::Relaxed),
            reloads_rejected: self.reloads_rejected.load(Ordering::Relaxed),
            last_reload: self
                .last_reload
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .clone(),
            production: Summary::of(&h.production),
            production_cpu: Summary::of(&h.production_cpu),
            presentation_interval: Summary::of(&h.interval),
            presentation_jitter: Summary::of(&h.jitter),
            control_latency: Summary::of(&h.control_latency),
        }
    }
}

impl Stats {
    /// Writes the stats as pretty JSON.
    pub fn write_json(&self, path: &std::path::Path) -> anyhow::Result<()> {
        let text = serde_json::to_string_pretty(self)?;
        crate::atomic_file::write_atomically(path, (text + "\n").as_bytes()).map_err(|e| {
            crate::error::InputError::file(path, format!("cannot write stats: {e}"))
        })?;
        Ok(())
    }

    /// The stats in the Prometheus text exposition format (version 0.0.4).
    pub fn prometheus(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::with_capacity(2048);
        let counters = [
            (
                "frames_presented",
                "Deadlines met with a picture.",
                self.frames_presented,
            ),
            (
                "frames_fresh",
                "Deadlines met with their own frame.",
                self.frames_fresh,
            ),
            (
                "frame_misses",
                "Deadlines whose frame was late.",
                self.misses,
            ),
            (
                "frames_skipped",
                "Frames skipped to catch up.",
                self.frames_skipped,
            ),
            (
                "reloads_applied",
                "Content swaps applied.",
                self.reloads_applied,
            ),
            (
                "reloads_rejected",
                "Reloads refused (broken file).",
                self.reloads_rejected,
            ),
        ];
        for (name, help, value) in counters {
            let _ = writeln!(s, "# HELP inbetween_{name}_total {help}");
            let _ = writeln!(s, "# TYPE inbetween_{name}_total counter");
            let _ = writeln!(s, "inbetween_{name}_total {value}");
        }
        let summaries = [
            (
                "production_seconds",
                "Frame production time.",
                &self.production,
            ),
            (
                "production_cpu_seconds",
                "Frame production CPU time (producer and band threads).",
                &self.production_cpu,
            ),
            (
                "presentation_interval_seconds",
                "Time between presentations.",
                &self.presentation_interval,
            ),
            (
                "control_latency_seconds",
                "Control change to first frame showing it.",
                &self.control_latency,
            ),
        ];
        for (name, help, sum) in summaries {
            let _ = writeln!(s, "# HELP inbetween_{name} {help}");
            let _ = writeln!(s, "# TYPE inbetween_{name} summary");
            for (q, v) in [("0.5", sum.p50_ms), ("0.99", sum.p99_ms), ("1", sum.max_ms)] {
                let _ = writeln!(s, "inbetween_{name}{{quantile=\"{q}\"}} {}", v / 1e3);
            }
            let _ = writeln!(
                s,
                "inbetween_{name}_sum {}",
                sum.mean_ms * sum.count as f64 / 1e3
            );
            let _ = writeln!(s, "inbetween_{name}_count {}", sum.count);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presentations_feed_counts_and_histograms() {
        let m = Metrics::new(30);
        m.record_presentation(true, None, Some(4_000_000), Some(3_000_000), None);
        m.record_presentation(
            false,
            Some(Duration::from_micros(33_833)),
            None,
            None,
            Some(Duration::from_millis(40)),
        );
        m.set_last_reload("rejected".into(), true);
        let s = m.snapshot();
        assert_eq!((s.frames_presented, s.frames_fresh, s.misses), (2, 1, 1));
        assert_eq!(s.reloads_rejected, 1);
        assert!((s.production.p50_ms - 4.0).abs() < 0.01);
        assert!((s.production_cpu.p50_ms - 3.0).abs() < 0.01);
        assert!((s.presentation_jitter.max_ms - 0.5).abs() < 0.01);
        assert!((s.control_latency.max_ms - 40.0).abs() < 0.05);
        let text = s.prometheus();
        assert!(text.contains("inbetween_frame_misses_total 1\n"), "{text}");
        assert!(
            text.contains("inbetween_production_seconds_count 1\n"),
            "{text}"
        );
    }
}
