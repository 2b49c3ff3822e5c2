//! The real-time runtime: plays prepared [`Content`] at a steady frame rate.
//!
//! ```text
//!  watcher thread ──(Swap: new Arc<Content>)──► producer thread ──(filled ring)──► display loop
//!  (debounce, parse,                            draws frame n into a              (main thread: absolute
//!   validate, prepare)                          pooled buffer                      deadlines, sinks, keys)
//!                                              ◄──────────(free ring)────────────
//! ```
//!
//! The producer owns the mutable [`Playback`] state and draws frame `n` for deadline `n`
//! into one of [`pool::POOL_FRAMES`] buffers; the display loop presents it at
//! `origin + n / fps` or, if it is late, shows the last frame again and counts a miss.
//! Nothing is allocated per frame in steady state. The runtime is generic over what it plays
//! and names no content kind: scenes, shows, the test pattern and the style figure
//! ([`crate::content`]) all implement [`Content`], and a [`Loader`] builds them from files.
//!
//! The folder may import the frame buffers ([`crate::raster`]), the [`View`] and
//! [`Rotation`] it hands to content ([`crate::render`]), and the leaf utilities (errors,
//! input files, thread clocks, the atomic write behind `--stats`); never a content kind or
//! the stages behind one.

pub mod clock;
pub mod content;
pub mod display;
pub mod freed_memory;
pub mod http;
pub mod metrics;
pub mod playback;
pub mod pool;
pub mod producer;
pub mod sink;
pub mod systemd;
pub mod watcher;

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use crossbeam_channel::{Receiver, Sender, bounded};

pub use clock::Clock;
pub use content::{Content, Loader, Rotation, View};
pub use display::StopReason;
pub use metrics::{Metrics, Stats};
pub use playback::Playback;
pub use producer::{Control, ControlMsg, Swap};
pub use sink::{Input, NullSink, Sink, SinkSpec};

use display::DisplayParts;
use producer::{Pacing, ProducerParts, Shared};

/// How to play.
#[derive(Clone, Debug)]
pub struct Options {
    /// Frames per second.
    pub fps: u32,
    /// Seed of every random motion; `None`: the content's own (a scene's `[scene] seed`).
    pub seed: Option<u64>,
    /// Output size; `None` means the content's canvas size.
    pub out_size: Option<(u32, u32)>,
    /// Quarter-turn rotation of the content on the output.
    pub rotation: Rotation,
    /// Frames over which a swap cross-fades (0: cut).
    pub crossfade_frames: u64,
    /// Stop after presenting this many deadlines.
    pub frames: Option<u64>,
    /// Pin frame 0 to this Unix time (a video wall); swaps then apply at whole seconds.
    pub epoch: Option<u64>,
    /// Pin the display loop and the producer to different cores.
    pub pin_cores: bool,
    /// How long before its deadline the producer starts a frame; `None` adapts it to the
    /// recent production times (shorter lead, lower control latency).
    pub lead: Option<Duration>,
    /// Where the S key saves screenshots.
    pub screenshot_dir: PathBuf,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            fps: 30,
            seed: None,
            out_size: None,
            rotation: Rotation::None,
            crossfade_frames: 0,
            frames: None,
            epoch: None,
            pin_cores: false,
            lead: None,
            screenshot_dir: PathBuf::from("."),
        }
    }
}

/// A runtime ready to play: channels and metrics exist, so a watcher, a signal handler or a
/// test can be connected before [`Runtime::run`] takes over the calling thread.
pub struct Runtime<C: Content> {
    options: Options,
    content: Arc<C>,
    out_size: (u32, u32),
    metrics: Arc<Metrics>,
    stop: Arc<AtomicBool>,
    swaps: (Sender<Swap<C>>, Receiver<Swap<C>>),
    controls: (Sender<ControlMsg>, Receiver<ControlMsg>),
    reloads: Option<Sender<()>>,
}

impl<C: Content> Runtime<C> {
    /// Prepares to play `content`.
    pub fn new(content: Arc<C>, options: Options) -> Self {
        let out_size = options.out_size.unwrap_or_else(|| content.canvas_size());
        Runtime {
            metrics: Arc::new(Metrics::new(options.fps)),
            options,
            content,
            out_size,
            stop: Arc::new(AtomicBool::new(false)),
            swaps: bounded(4),
            controls: bounded(16),
            reloads: None,
        }
    }

    /// The output size frames are drawn at.
    pub fn out_size(&self) -> (u32, u32) {
        self.out_size
    }

    /// The metrics, shared with the watcher and the HTTP endpoint.
    pub fn metrics(&self) -> Arc<Metrics> {
        self.metrics.clone()
    }

    /// Setting this flag ends playback after the current frame (signals set it).
    pub fn stop_flag(&self) -> Arc<AtomicBool> {
        self.stop.clone()
    }

    /// Makes playback stop on `flag` instead of its own (a signal handler installed
    /// before the content was prepared, whose flag may already be set).
    pub fn set_stop_flag(&mut self, flag: Arc<AtomicBool>) {
        self.stop = flag;
    }

    /// Where new content goes to be swapped in at the next frame boundary.
    pub fn swapper(&self) -> Sender<Swap<C>> {
        self.swaps.0.clone()
    }

    /// Where playback controls go (what the keys send).
    pub fn controls(&self) -> Sender<ControlMsg> {
        self.controls.0.clone()
    }

    /// Where the R key sends reload requests (a watcher's request channel).
    pub fn set_reload_requests(&mut self, requests: Sender<()>) {
        self.reloads = Some(requests);
    }

    /// Plays on the calling thread (the display loop; a window must live here) until the
    /// frame limit, a quit key or the stop flag, then returns the stats.
    pub fn run<S: Sink>(self, sink: &mut S) -> anyhow::Result<(StopReason, Stats)> {
        let o = &self.options;
        let clock = match o.epoch {
            Some(e) => Clock::from_epoch(o.fps, e),
            None => Clock::starting_in(o.fps, Duration::from_millis(100)),
        };
        let shared = Arc::new(Shared {
            stop: self.stop.clone(),
            paused: AtomicBool::new(false),
        });
        let (producer_rings, display_rings) = pool::frame_pool(self.out_size.0, self.out_size.1);
        let playback = Playback::new(
            self.content.clone(),
            o.seed,
            self.out_size,
            o.fps,
            o.rotation,
            o.crossfade_frames,
        );
        let cores = if o.pin_cores {
            core_affinity::get_core_ids().filter(|ids| ids.len() >= 2)
        } else {
            None
        };
        if o.pin_cores && cores.is_none() {
            tracing::warn!("fewer than two cores available: not pinning threads");
        }
        let parts = ProducerParts {
            playback,
            clock,
            rings: producer_rings,
            swaps: self.swaps.1.clone(),
            controls: self.controls.1.clone(),
            shared: shared.clone(),
            metrics: self.metrics.clone(),
            pacing: Pacing { lead: o.lead },
        };
        let producer_core = cores.as_ref().map(|c| c[1]);
        let stop_on_panic = self.stop.clone();
        let producer = std::thread::Builder::new()
            .name("producer".into())
            .spawn(move || {
                if let Some(core) = producer_core {
                    core_affinity::set_for_current(core);
                }
                // A panicking producer must not leave the display showing a frozen frame
                // (with the watchdog still fed): stop playback so the process exits.
                let run = std::panic::AssertUnwindSafe(|| producer::run_producer(parts));
                let result = std::panic::catch_unwind(run);
                if result.is_err() {
                    stop_on_panic.store(true, Ordering::Relaxed);
                }
                result
            })?;
        if let Some(c) = &cores {
            core_affinity::set_for_current(c[0]);
        }
        let display = DisplayParts {
            rings: display_rings,
            clock,
            shared: shared.clone(),
            metrics: self.metrics.clone(),
            controls: self.controls.0.clone(),
            reloads: self.reloads.clone(),
            producer: producer.thread().clone(),
            limit: o.frames,
            screenshot_dir: o.screenshot_dir.clone(),
            notifier: systemd::Notifier::from_env(),
        };
        let result = display::run_display(sink, display);
        shared.stop.store(true, Ordering::Relaxed);
        if !matches!(producer.join(), Ok(Ok(()))) {
            anyhow::bail!("the producer thread panicked while drawing a frame");
        }
        let reason = result?;
        Ok((reason, self.metrics.snapshot()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::Pixmap;

    /// The player's own test content (the player names no content kind): frame `n` is grey
    /// level `n % 256`, and from frame `breaks_at` on drawing it is a bug that panics.
    struct Grey {
        breaks_at: u64,
    }

    impl Content for Grey {
        type State = ();
        fn canvas_size(&self) -> (u32, u32) {
            (64, 36)
        }
        fn new_state(&self, _seed: Option<u64>, _out: (u32, u32), _fps: u32) -> Self::State {}
        fn render(&self, _state: &mut (), n: u64, _view: &View, out: &mut Pixmap) {
            assert!(n < self.breaks_at, "a renderer bug at frame {n}");
            let level = (n % 256) as u8;
            out.fill_rect(
                [0, 0, out.width(), out.height()],
                [level, level, level, 255],
            );
        }
    }

    #[test]
    fn a_panicking_producer_ends_playback_with_an_error() {
        let runtime = Runtime::new(
            Arc::new(Grey { breaks_at: 20 }),
            Options {
                frames: Some(300),
                ..Options::default()
            },
        );
        let err = runtime.run(&mut NullSink).unwrap_err().to_string();
        assert!(err.contains("producer thread panicked"), "{err}");
    }

    #[test]
    fn limited_playback_presents_every_deadline_then_stops() {
        let runtime = Runtime::new(
            Arc::new(Grey {
                breaks_at: u64::MAX,
            }),
            Options {
                frames: Some(45),
                ..Options::default()
            },
        );
        assert_eq!(runtime.out_size(), (64, 36), "the canvas size by default");
        let (reason, stats) = runtime.run(&mut NullSink).unwrap();
        assert_eq!(reason, StopReason::Limit);
        assert_eq!(stats.frames_presented, 45);
        // Every presentation is fresh or a repeat; deadlines that passed while the sink was
        // busy (a loaded machine) are misses that were never presented.
        assert_eq!(
            stats.frames_fresh + stats.misses,
            stats.frames_presented + stats.deadlines_unshown
        );
    }
}
