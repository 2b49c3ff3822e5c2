//! Hot reload: watches the content file's folder (an atomic rename ends a watch on the file
//! itself), debounces events, and on a change parses, validates and prepares the new content
//! on this thread, off the producer; the producer swaps it in at a frame boundary.
//!
//! A broken file is one log line naming the file and the problem; the last good content
//! keeps playing. A side file (a retarget) is applied to the current content without
//! re-preparing pictures. A change whose bytes equal the last attempt's is ignored, so an
//! editor's several writes, or a rename seen in two event batches, count as one reload.
//!
//! The main file is read when its change is reported (on the debouncer's thread) and that
//! snapshot is what gets parsed and fingerprinted, so a load that takes longer than the gap
//! between two writes still sees each write once, in order: it can neither parse the later
//! write in place of the earlier one nor then take the later write for "unchanged".

use std::collections::BTreeSet;
use std::hash::{DefaultHasher, Hash, Hasher};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime};

use crossbeam_channel::{Receiver, Sender, bounded, select, unbounded};
use notify_debouncer_full::notify::RecursiveMode;
use notify_debouncer_full::{DebounceEventResult, new_debouncer};

use crate::error::InputError;

use super::content::{Loader, read_file};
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

/// The main file's bytes as read when a change was reported (or the reason they could not
/// be read).
type Snapshot = Result<Vec<u8>, InputError>;

/// Identifies one version of the content: the main file's bytes and each dependency's size
/// and modification time.
fn fingerprint(main: &Snapshot, deps: &[PathBuf]) -> u64 {
    let mut h = DefaultHasher::new();
    main.as_ref().ok().hash(&mut h);
    deps_fingerprint(h, deps)
}

fn deps_fingerprint(mut h: DefaultHasher, deps: &[PathBuf]) -> u64 {
    for d in deps {
        let meta = std::fs::metadata(d).ok();
        meta.as_ref().map(|m| m.len()).hash(&mut h);
        meta.and_then(|m| m.modified().ok()).hash(&mut h);
    }
    h.finish()
}

/// File times come from a coarse clock (a few ms behind the real one): a dependency whose
/// modification time is this close to a load's start may have been written during it.
const MTIME_SLACK: Duration = Duration::from_millis(50);

/// Whether any of `files` was modified after `since` (less the slack).
fn modified_since(files: &[PathBuf], since: SystemTime) -> bool {
    let since = since.checked_sub(MTIME_SLACK).unwrap_or(since);
    files.iter().any(|f| {
        std::fs::metadata(f)
            .and_then(|m| m.modified())
            .is_ok_and(|t| t >= since)
    })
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
    /// Loads the main file from `snapshot` unless it is the version tried last (`forced`:
    /// the R key reloads anyway).
    fn reload_main(&mut self, snapshot: Snapshot, forced: bool) {
        let print = fingerprint(&snapshot, &self.deps);
        if !forced && self.last_main == Some(print) {
            return;
        }
        self.last_main = Some(print);
        let mut main_hash = DefaultHasher::new();
        snapshot.as_ref().ok().hash(&mut main_hash);
        let started = SystemTime::now();
        let loaded = snapshot
            .and_then(|bytes| self.loader.parse(&self.main, &bytes))
            .and_then(|c| match &self.side {
                Some(side) if side.exists() => self.loader.apply_side_file(&c, side),
                _ => Ok(c),
            });
        match loaded {
            Ok(content) => {
                self.deps = absolute_all(self.loader.dependencies());
                // A picture rewritten while it was being read reports its change after
                // this load: leave no fingerprint, so that report reloads.
                self.last_main = (!modified_since(&self.deps, started))
                    .then(|| deps_fingerprint(main_hash, &self.deps));
                self.apply(content, format!("applied {}", self.main.display()));
            }
            Err(e) => self.reject(e),
        }
    }

    fn reload_side(&mut self) {
        let Some(side) = self.side.clone() else {
            return;
        };
        let print = fingerprint(&read_file(&side), &[]);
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
        let e = one_line(&e.to_string());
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

/// An error message as one log line: parsers quote the offending source over several lines
/// (`16 | sway = { piv`, a caret under the column); keep the sentences, drop the quote.
fn one_line(message: &str) -> String {
    let is_quote = |l: &str| {
        let after_number = l
            .trim_start_matches(|c: char| c.is_ascii_digit())
            .trim_start();
        after_number.starts_with('|') || l.chars().all(|c| c == '^' || c.is_whitespace())
    };
    message
        .lines()
        .map(str::trim)
        .filter(|l| !is_quote(l))
        .collect::<Vec<_>>()
        .join(": ")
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
        last_main: Some(fingerprint(&read_file(&main), &deps)),
        last_side: side.as_deref().map(|s| fingerprint(&read_file(s), &[])),
        loader,
        current: initial,
        main,
        side,
        deps,
        swaps,
        metrics,
    };
    let (events_tx, events) = unbounded::<(Vec<PathBuf>, Snapshot)>();
    let snapshot_of = state.main.clone();
    let mut debouncer =
        new_debouncer(
            DEBOUNCE,
            None,
            move |result: DebounceEventResult| match result {
                Ok(batch) => {
                    let paths = batch.into_iter().flat_map(|e| e.event.paths).collect();
                    let _ = events_tx.send((paths, read_file(&snapshot_of)));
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
    events: &Receiver<(Vec<PathBuf>, Snapshot)>,
    requests: &Receiver<()>,
    stop: &Receiver<()>,
) where
    D: notify_debouncer_full::FileIdCache + Send + 'static,
{
    loop {
        select! {
            recv(events) -> batch => {
                let Ok((paths, snapshot)) = batch else { return };
                let touches = |p: &Path| paths.iter().any(|q| q == p);
                let main_hit = touches(&state.main) || state.deps.iter().any(|d| touches(d));
                let side_hit = state.side.as_deref().is_some_and(touches);
                if main_hit {
                    state.reload_main(snapshot, false);
                } else if side_hit {
                    state.reload_side();
                }
            }
            recv(requests) -> r => {
                if r.is_ok() {
                    let snapshot = read_file(&state.main);
                    state.reload_main(snapshot, true);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quoting_parse_error_becomes_one_line() {
        let e = "a.toml: TOML parse error at line 16, column 13\n   |\n16 | sway = { piv\n   |             ^\nunclosed inline table, expected `}`\n";
        assert_eq!(
            one_line(e),
            "a.toml: TOML parse error at line 16, column 13: unclosed inline table, expected `}`"
        );
        assert_eq!(one_line("plain: message"), "plain: message");
    }
}
