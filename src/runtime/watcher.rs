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

use std::collections::{BTreeMap, BTreeSet};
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
        metadata_print(std::fs::metadata(d).ok().as_ref()).hash(&mut h);
    }
    h.finish()
}

/// What identifies a version of a file without reading it: size and modification time,
/// and on Unix also its permissions and change time, so a file that could not be read
/// (`chmod 000`) and then can (`chmod 644`) counts as changed and its edit is retried.
fn metadata_print(meta: Option<&std::fs::Metadata>) -> impl Hash + use<> {
    let basic = meta.map(|m| (m.len(), m.modified().ok()));
    #[cfg(unix)]
    let unix = meta.map(|m| {
        use std::os::unix::fs::MetadataExt;
        (m.mode(), m.ctime(), m.ctime_nsec(), m.ino())
    });
    #[cfg(not(unix))]
    let unix: Option<()> = None;
    (basic, unix)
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
    let mut folders = Folders::default();
    for dir in state.watched_dirs() {
        debouncer
            .watch(&dir, RecursiveMode::NonRecursive)
            .map_err(|e| InputError::file(&dir, format!("cannot watch this folder: {e}")))?;
        folders.watched.insert(dir.clone(), folder_id(&dir));
    }
    let (stop_tx, stop) = bounded::<()>(0);
    let (requests, request_rx) = bounded::<()>(4);
    let thread = std::thread::Builder::new()
        .name("watcher".into())
        .spawn(move || {
            lower_priority();
            // The watcher outlives its own bugs: a panic outside a reload (those are
            // contained one by one) is logged, counted, and the loop starts again.
            loop {
                let run = std::panic::AssertUnwindSafe(|| {
                    watch_loop(
                        &mut state,
                        &mut debouncer,
                        &mut folders,
                        &events,
                        &request_rx,
                        &stop,
                    )
                });
                if std::panic::catch_unwind(run).is_ok() {
                    return;
                }
                let main = state.main.clone();
                state.reject(InputError::file(
                    main,
                    "internal error in the file watcher; watching goes on",
                ));
            }
        })
        .map_err(|e| InputError::file(&spec.main, format!("cannot start the watcher: {e}")))?;
    Ok(Watcher {
        stop: Some(stop_tx),
        requests,
        thread: Some(thread),
    })
}

/// How often the watched folders are checked for having been deleted or replaced: the
/// watch on a deleted folder ends silently, so a restored folder must be watched anew.
const FOLDER_CHECK: Duration = Duration::from_secs(1);

/// A folder's identity (device and inode), so a folder deleted and made again under the
/// same name is told from the one being watched.
/// The nice value of the watcher's thread: a reload's preparation (and the threads it
/// starts, which inherit it) yields the cores to the producer and the display loop, so a
/// reload never costs a frame; it only takes longer on a busy host.
pub const PREPARATION_NICE: i32 = 10;

/// Lowers the calling thread (on Linux nice values are per thread) to
/// [`PREPARATION_NICE`] under the batch policy (the scheduler never lets it preempt a
/// normal thread for latency). Best effort: a refusal leaves it as it was.
fn lower_priority() {
    #[cfg(target_os = "linux")]
    // SAFETY: gettid has no preconditions; setpriority and sched_setscheduler act on this
    // thread with a valid, initialised parameter block.
    unsafe {
        let tid = libc::gettid();
        let param = libc::sched_param { sched_priority: 0 };
        libc::sched_setscheduler(tid, libc::SCHED_BATCH, &param);
        libc::setpriority(libc::PRIO_PROCESS, tid as libc::id_t, PREPARATION_NICE);
    }
}

fn folder_id(dir: &Path) -> Option<(u64, u64)> {
    let meta = std::fs::metadata(dir).ok().filter(|m| m.is_dir())?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        Some((meta.dev(), meta.ino()))
    }
    #[cfg(not(unix))]
    {
        let _ = meta;
        Some((0, 0))
    }
}

/// The folders being watched and those lost (deleted, or replaced by another folder).
#[derive(Default)]
struct Folders {
    watched: BTreeMap<PathBuf, Option<(u64, u64)>>,
    lost: BTreeSet<PathBuf>,
}

impl Folders {
    /// Brings the watches in line with the folders `state` needs: drops the watch of a
    /// folder that is gone or was replaced, watches every folder that exists and is not
    /// watched. Returns true when a lost folder is watched again (its files may have
    /// changed unseen, so the caller reloads).
    fn refresh<L: Loader, W: notify_debouncer_full::notify::Watcher, C>(
        &mut self,
        state: &State<L>,
        debouncer: &mut notify_debouncer_full::Debouncer<W, C>,
    ) -> bool
    where
        C: notify_debouncer_full::FileIdCache + Send + 'static,
    {
        let mut regained = false;
        for dir in state.watched_dirs() {
            let id = folder_id(&dir);
            if let Some(old) = self.watched.get(&dir)
                && *old != id
            {
                let _ = debouncer.unwatch(&dir);
                self.watched.remove(&dir);
                if self.lost.insert(dir.clone()) {
                    tracing::warn!(
                        "watch: the folder {} was deleted or replaced; watching for it again",
                        dir.display()
                    );
                }
            }
            if id.is_some()
                && !self.watched.contains_key(&dir)
                && debouncer.watch(&dir, RecursiveMode::NonRecursive).is_ok()
            {
                self.watched.insert(dir.clone(), id);
                if self.lost.remove(&dir) {
                    tracing::info!("watch: the folder {} is back", dir.display());
                    regained = true;
                }
            }
        }
        regained
    }
}

/// Runs one reload step, turning a panic inside it (a loader bug on some input) into a
/// rejected reload naming `file`, so hot reload outlives any input.
fn supervised<L: Loader>(state: &mut State<L>, file: &Path, step: impl FnOnce(&mut State<L>)) {
    let run = std::panic::AssertUnwindSafe(|| step(state));
    if let Err(panic) = std::panic::catch_unwind(run) {
        let why = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown cause".into());
        state.reject(InputError::file(
            file,
            format!("internal error while loading ({why}); please report it"),
        ));
    }
}

fn watch_loop<L: Loader, D>(
    state: &mut State<L>,
    debouncer: &mut notify_debouncer_full::Debouncer<
        notify_debouncer_full::notify::RecommendedWatcher,
        D,
    >,
    folders: &mut Folders,
    events: &Receiver<(Vec<PathBuf>, Snapshot)>,
    requests: &Receiver<()>,
    stop: &Receiver<()>,
) where
    D: notify_debouncer_full::FileIdCache + Send + 'static,
{
    let folder_check = crossbeam_channel::tick(FOLDER_CHECK);
    // A reload's replaced content is freed on the producer within a frame: the second
    // folder check after the reload (at least a second later; the first may be one that
    // queued while the reload ran) returns that memory (see `freed_memory`).
    let mut trim_in: u8 = 0;
    loop {
        let main = state.main.clone();
        select! {
            recv(events) -> batch => {
                let Ok((paths, snapshot)) = batch else { return };
                trim_in = 2;
                let touches = |p: &Path| paths.iter().any(|q| q == p);
                let main_hit = touches(&state.main) || state.deps.iter().any(|d| touches(d));
                let side_hit = state.side.as_deref().is_some_and(touches);
                if main_hit {
                    supervised(state, &main, |s| s.reload_main(snapshot, false));
                } else if side_hit {
                    let side = state.side.clone().unwrap_or_default();
                    supervised(state, &side, State::reload_side);
                }
            }
            recv(requests) -> r => {
                if r.is_ok() {
                    trim_in = 2;
                    let snapshot = read_file(&state.main);
                    supervised(state, &main, |s| s.reload_main(snapshot, true));
                }
            }
            recv(folder_check) -> _ => {
                if trim_in > 0 {
                    trim_in -= 1;
                    if trim_in == 0 {
                        super::freed_memory::return_freed_memory();
                    }
                }
            }
            recv(stop) -> _ => return,
        }
        if folders.refresh(state, debouncer) {
            let snapshot = read_file(&state.main);
            supervised(state, &main, |s| s.reload_main(snapshot, false));
            if state.side.is_some() {
                let side = state.side.clone().unwrap_or_default();
                supervised(state, &side, State::reload_side);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    #[test]
    fn a_permission_change_changes_the_fingerprint_so_a_failed_load_is_retried() {
        use std::os::unix::fs::PermissionsExt;
        let d = testkit::TempDir::new("watch-chmod").unwrap();
        let picture = d.path().join("a.png");
        std::fs::write(&picture, b"bytes").unwrap();
        let deps = vec![picture.clone()];
        std::fs::set_permissions(&picture, std::fs::Permissions::from_mode(0o000)).unwrap();
        let locked = deps_fingerprint(DefaultHasher::new(), &deps);
        std::fs::set_permissions(&picture, std::fs::Permissions::from_mode(0o644)).unwrap();
        let open = deps_fingerprint(DefaultHasher::new(), &deps);
        assert_ne!(locked, open, "chmod 000 then 644 must count as a change");
        assert_eq!(open, deps_fingerprint(DefaultHasher::new(), &deps));
    }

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
