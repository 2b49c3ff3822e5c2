//! The embedded demo: the files of `scenes/demo/` compiled into the binary, so that
//! `inbetween play` (and `cargo run --release`) works from anywhere, with no files around.
//!
//! The files go to a folder of the system's temporary directory that lives as long as the
//! run: it is removed when playback ends (normally, by SIGINT or SIGTERM, on an error or a
//! panic), and a folder left by a run that could not clean up (SIGKILL, a power cut) is
//! removed by the next start. A kiosk restarted every day keeps its temporary folder clean.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Duration;

use anyhow::Context as _;

/// The demo scene's files, by name.
const FILES: &[(&str, &[u8])] = &[
    ("scene.toml", include_bytes!("../../scenes/demo/scene.toml")),
    (
        "background.png",
        include_bytes!("../../scenes/demo/background.png"),
    ),
    ("bush.png", include_bytes!("../../scenes/demo/bush.png")),
    (
        "plantPurple.png",
        include_bytes!("../../scenes/demo/plantPurple.png"),
    ),
    (
        "robot_walk0.png",
        include_bytes!("../../scenes/demo/robot_walk0.png"),
    ),
    (
        "robot_walk2.png",
        include_bytes!("../../scenes/demo/robot_walk2.png"),
    ),
];

/// Every demo folder's name starts with this, whatever the version and process.
const PREFIX: &str = "inbetween-demo-";

/// A file in each demo folder that its run holds an exclusive lock on while it plays: a
/// folder whose lock can be taken belongs to a run that is gone.
const LOCK_FILE: &str = ".running";

/// A folder without a lock file is either being set up right now by another start or was
/// left by an older version; it counts as stale once it is this old.
const UNLOCKED_GRACE: Duration = Duration::from_secs(60);

/// The folder of this run's demo, for the exit paths that do not unwind (a signal during
/// preparation, a lost display, a panic on another thread).
static CURRENT: Mutex<Option<PathBuf>> = Mutex::new(None);

/// The extracted demo; dropping it removes the folder.
pub struct Demo {
    scene: PathBuf,
    _lock: File,
}

impl Demo {
    /// The demo's scene file.
    pub fn scene(&self) -> &Path {
        &self.scene
    }
}

impl Drop for Demo {
    fn drop(&mut self) {
        remove_current();
    }
}

/// Removes this run's demo folder now, if there is one (idempotent). For exits that skip
/// destructors: `std::process::exit` and the panic hook.
pub fn remove_current() {
    let dir = CURRENT.lock().unwrap_or_else(|p| p.into_inner()).take();
    if let Some(dir) = dir {
        let _ = std::fs::remove_dir_all(dir);
    }
}

/// Removes demo folders of runs that are gone, then writes the demo into a fresh folder
/// of the temporary directory, locked for as long as the returned [`Demo`] lives.
pub fn extract() -> anyhow::Result<Demo> {
    let temp = std::env::temp_dir();
    remove_stale(&temp);
    let dir = temp.join(format!(
        "{PREFIX}{}-{}",
        env!("CARGO_PKG_VERSION"),
        std::process::id()
    ));
    // A folder of this name is a stale one of a dead process with our PID.
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("cannot create {} for the demo", dir.display()))?;
    *CURRENT.lock().unwrap_or_else(|p| p.into_inner()) = Some(dir.clone());
    install_panic_cleanup();
    // Locked under another name and then renamed, so no other start ever sees the lock
    // file unlocked.
    let lock_path = dir.join(LOCK_FILE);
    let unnamed = dir.join(".starting");
    let lock = File::create(&unnamed)
        .and_then(|f| f.try_lock().map(|()| f).map_err(std::io::Error::other))
        .and_then(|f| std::fs::rename(&unnamed, &lock_path).map(|()| f))
        .with_context(|| format!("cannot lock {}", lock_path.display()))?;
    for (name, bytes) in FILES {
        let path = dir.join(name);
        std::fs::write(&path, bytes)
            .with_context(|| format!("cannot write the demo file {}", path.display()))?;
    }
    Ok(Demo {
        scene: dir.join("scene.toml"),
        _lock: lock,
    })
}

/// Chains a panic hook that removes the demo folder before the default report, so a panic
/// on any thread (which may end the process without unwinding `main`) leaves nothing.
fn install_panic_cleanup() {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        remove_current();
        previous(info);
    }));
}

/// Removes every demo folder in `temp` whose run is gone: its lock can be taken, or it has
/// no lock file and is older than [`UNLOCKED_GRACE`]. Errors are ignored: another start may
/// be removing the same folder.
fn remove_stale(temp: &Path) {
    let Ok(entries) = std::fs::read_dir(temp) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let name = name.to_string_lossy();
        // Only `inbetween-demo-VERSION-PID`, never another program's folder.
        let ours = name.starts_with(PREFIX)
            && name
                .rsplit('-')
                .next()
                .is_some_and(|p| p.parse::<u32>().is_ok());
        if !ours || !entry.file_type().is_ok_and(|t| t.is_dir()) {
            continue;
        }
        let dir = entry.path();
        if is_stale(&dir) {
            tracing::debug!("removing {}, left by a run that ended", dir.display());
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
}

fn is_stale(dir: &Path) -> bool {
    match File::open(dir.join(LOCK_FILE)) {
        // The lock is released when its holder exits, however it exits.
        Ok(lock) => lock.try_lock().is_ok(),
        Err(_) => {
            !owner_alive(dir)
                && std::fs::metadata(dir)
                    .and_then(|m| m.modified())
                    .ok()
                    .and_then(|t| t.elapsed().ok())
                    .is_some_and(|age| age > UNLOCKED_GRACE)
        }
    }
}

/// Whether the process whose id ends the folder's name still runs (an older version's
/// demo, which has no lock file, may still be playing). Unknown off Linux: assumed gone.
fn owner_alive(dir: &Path) -> bool {
    let pid = dir
        .file_name()
        .and_then(|n| n.to_str())
        .and_then(|n| n.rsplit('-').next())
        .and_then(|p| p.parse::<u32>().ok());
    cfg!(target_os = "linux")
        && pid.is_some_and(|p| Path::new("/proc").join(p.to_string()).exists())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_locked_folder_is_kept_and_an_unlocked_one_is_stale() {
        let root = std::env::temp_dir().join(format!("demo-stale-test-{}", std::process::id()));
        // No process has id 0 in /proc.
        let dir = root.join("inbetween-demo-x-0");
        std::fs::create_dir_all(&dir).unwrap();
        // Fresh and without a lock file: another start may be setting it up.
        assert!(!is_stale(&dir));
        let held = File::create(dir.join(LOCK_FILE)).unwrap();
        held.try_lock().unwrap();
        assert!(!is_stale(&dir));
        remove_stale(&root);
        assert!(dir.is_dir());
        drop(held);
        assert!(is_stale(&dir));
        remove_stale(&root);
        assert!(!dir.exists());
        std::fs::remove_dir_all(&root).unwrap();
    }
}
