//! Hot reload: watches the content file's folder (an atomic rename ends a watch on the file
//! itself), debounces events, and on a change parses, validates and prepares the new content
//! on this thread, off the producer; the producer swaps it in at a frame boundary.
//!
//! A broken file is one log line naming the file and the problem; the last good content
//! keeps playing. A side file (a retarget) is applied to the current content without
//! re-preparing pictures. A change whose bytes equal the last attempt's is ignored, so an
//! editor's several writes, or a rename seen in two event batches, count as one reload.

use std::collections::BTreeSet;
use std::hash::{DefaultHasher, Hash, Hasher};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender, bounded, select, unbounded};
use notify_debouncer_full::notify::RecursiveMode;
use notify_debouncer_full::{DebounceEventResult, new_debouncer};

use crate::error::InputError;

use super::content::Loader;
use super::metrics::Metrics;
use super::producer::Swap;

/// Quiet time before a burst of file events counts as one change.
pub const DEBOUNCE: Duration = Duration::from_millis(200);

/// What to watch.
#[derive(Clone, Debug)]
pub struct WatchSpec {
    /// The scene or show file.
    pub main: PathBuf,
    /// An optional retarget file applied on top of the main content.
    pub side: Option<PathBuf>,
}

/// A running watcher; dropping it stops the thread.
pub struct Watcher {
    stop: Option<Sender<()>>,
    requests: Sender<()>,
    thread: Option<JoinHandle<()>>,
}

impl Watcher {
    /// A channel on which each message forces a full reload (the R key).
    pub fn requests(&self) -> Sender<()> {
        self.requests.clone()
    }
}

impl Drop for Watcher {
    fn drop(&mut self) {
        drop(self.stop.take());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn absolute(path: &Path) -> Result<PathBuf, InputError> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let dir = dir
        .canonicalize()
        .map_err(|e| InputError::file(dir, format!("cannot watch this folder: {e}")))?;
    let name = path
        .file_name()
        .ok_or_else(|| InputError::file(path, "not a file name"))?;
    Ok(dir.join(name))
}

fn absolute_all(paths: Vec<PathBuf>) -> Vec<PathBuf> {
    paths.iter().filter_map(|p| absolute(p).ok()).collect()
}

fn fingerprint(main: &Path, deps: &[PathBuf]) -> u64 {
    let mut h = DefaultHasher::new();
    std::fs::read(main).ok().hash(&mut h);
    for d in deps {
        let meta = std::fs::metadata(d).ok();
        meta.as_ref().map(|m| m.len()).hash(&mut h);
        meta.and_then(|m| m.modified().ok()).hash(&mut h);
    }
    h.finish()
}

struct State<L: Loader> {
    loader: L,
    current: Arc<L::Content>,
    main: PathBuf,
    side: Option<PathBuf>,
    deps: Vec<PathBuf>,
    last_main: Option<u64>,
    last_side: Option<u64>,
    swaps: Sender<Swap<L::Content>>,
    metrics: Arc<Metrics>,
}

impl<L: Loader> State<L> {
    fn reload_main(&mut self, forced: bool) {
        let print = fingerprint(&self.main, &self.deps);
        if !forced && self.last_main == Some(print) {
            return;
        }
        self.last_main = Some(print);
        let loaded = self.loader.load(&self.main).and_then(|c| match &self.side {
            Some(side) if side.exists() => self.loader.apply_side_file(&c, side),
            _ => Ok(c),
        });
        match loaded {
            Ok(content) => {
                self.deps = absolute_all(self.loader.dependencies());
                self.last_main = Some(fingerprint(&self.main, &self.deps));
                self.apply(content, format!("applied {}", self.main.display()));
            }
            Err(e) => self.reject(e),
        }
    }

    fn reload_side(&mut self) {
        let Some(side) = self.side.clone() else {
            return;
        };
        let print = fingerprint(&side, &[]);
        if self.last_side == Some(print) {
            return;
        }
        self.last_side = Some(print);
        match self.loader.apply_side_file(&self.current, &side) {
            Ok(content) => self.apply(content, format!("applied {}", side.display())),
            Err(e) => self.reject(e),
        }
    }

    fn apply(&mut self, content: Arc<L::Content>, what: String) {
        self.current = content.clone();
        tracing::info!("reload: {what}");
        self.metrics.set_last_reload(what, false);
        let _ = self.swaps.send(Swap {
            content,
            issued: Instant::now(),
        });
    }

    fn reject(&mut self, e: InputError) {
        tracing::error!("reload rejected, the last good content keeps playing: {e}");
        self.metrics.set_last_reload(format!("rejected: {e}"), true);
    }

    fn watched_dirs(&self) -> BTreeSet<PathBuf> {
        std::iter::once(&self.main)
            .chain(&self.side)
            .chain(&self.deps)
            .filter_map(|p| p.parent().map(Path::to_path_buf))
            .collect()
    }
}

/// Starts watching. `initial` is the content already playing (loaded by the caller, who
/// reported its errors); new content goes to `swaps`, outcomes to `metrics`.
pub fn spawn<L: Loader>(
    loader: L,
    spec: &WatchSpec,
    initial: Arc<L::Content>,
    swaps: Sender<Swap<L::Content>>,
    metrics: Arc<Metrics>,
) -> Result<Watcher, InputError> {
    let main = absolute(&spec.main)?;
    let side = spec.side.as_deref().map(absolute).transpose()?;
    let deps = absolute_all(loader.dependencies());
    let mut state = State {
        last_main: Some(fingerprint(&main, &deps)),
        last_side: side.as_deref().map(|s| fingerprint(s, &[])),
        loader,
        current: initial,
        main,
        side,
        deps,
        swaps,
        metrics,
    };
    let (events_tx, events) = unbounded::<Vec<PathBuf>>();
    let mut debouncer =
        new_debouncer(
            DEBOUNCE,
            None,
            move |result: DebounceEventResult| match result {
                Ok(batch) => {
                    let paths = batch.into_iter().flat_map(|e| e.event.paths).collect();
                    let _ = events_tx.send(paths);
                }
                Err(errors) => {
                    for e in errors {
                        tracing::warn!("file watch error: {e}");
                    }
                }
            },
        )
        .map_err(|e| {
            InputError::file(&state.main, format!("cannot start the file watcher: {e}"))
        })?;
    let mut watched = BTreeSet::new();
    for dir in state.watched_dirs() {
        debouncer
            .watch(&dir, RecursiveMode::NonRecursive)
            .map_err(|e| InputError::file(&dir, format!("cannot watch this folder: {e}")))?;
        watched.insert(dir);
    }
    let (stop_tx, stop) = bounded::<()>(0);
    let (requests, request_rx) = bounded::<()>(4);
    let thread = std::thread::Builder::new()
        .name("watcher".into())
        .spawn(move || {
            watch_loop(
                &mut state,
                &mut debouncer,
                &mut watched,
                &events,
                &request_rx,
                &stop,
            )
        })
        .map_err(|e| InputError::file(&spec.main, format!("cannot start the watcher: {e}")))?;
    Ok(Watcher {
        stop: Some(stop_tx),
        requests,
        thread: Some(thread),
    })
}

fn watch_loop<L: Loader, D>(
    state: &mut State<L>,
    debouncer: &mut notify_debouncer_full::Debouncer<
        notify_debouncer_full::notify::RecommendedWatcher,
        D,
    >,
    watched: &mut BTreeSet<PathBuf>,
    events: &Receiver<Vec<PathBuf>>,
    requests: &Receiver<()>,
    stop: &Receiver<()>,
) where
    D: notify_debouncer_full::FileIdCache + Send + 'static,
{
    loop {
        select! {
            recv(events) -> paths => {
                let Ok(paths) = paths else { return };
                let touches = |p: &Path| paths.iter().any(|q| q == p);
                let main_hit = touches(&state.main) || state.deps.iter().any(|d| touches(d));
                let side_hit = state.side.as_deref().is_some_and(touches);
                if main_hit {
                    state.reload_main(false);
                } else if side_hit {
                    state.reload_side();
                }
            }
            recv(requests) -> r => {
                if r.is_ok() {
                    state.reload_main(true);
                }
            }
            recv(stop) -> _ => return,
        }
        for dir in state.watched_dirs() {
            if !watched.contains(&dir) && debouncer.watch(&dir, RecursiveMode::NonRecursive).is_ok()
            {
                watched.insert(dir);
            }
        }
    }
}
