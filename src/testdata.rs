//! Where the shared test data lives, for tests and benches.
//!
//! Tests that read `../shared/data` call [`shared_data`]: on a user's fresh clone the folder
//! is absent and the test skips with a printed reason; in CI (`CI=true`) the folder is always
//! there, so its absence is a wrong path and a failure.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `../shared/data` folder relative to the crate root, or `None` (after printing why)
/// when it is absent outside CI. Panics in CI when it is absent: a skip there hides a bug.
pub fn shared_data() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!(
            "CI=true but the shared test data is missing at {}",
            dir.display()
        );
    }
    eprintln!(
        "skipping: shared test data not found at {} (only CI and developer machines have it)",
        dir.display()
    );
    None
}

/// A uniquely named temporary folder, removed with everything in it when dropped
/// (std has none, and tests must not leave files behind or collide with each other).
#[derive(Debug)]
pub struct TempDir(PathBuf);

impl TempDir {
    /// Creates a fresh folder under the system's temporary directory.
    pub fn new(tag: &str) -> std::io::Result<Self> {
        use std::sync::atomic::{AtomicU32, Ordering};
        static COUNTER: AtomicU32 = AtomicU32::new(0);
        let dir = std::env::temp_dir().join(format!(
            "inbetween-{tag}-{}-{}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&dir)?;
        Ok(TempDir(dir))
    }

    /// The folder's path.
    pub fn path(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The five real drawn sequences the in-between quality is measured on (foundation and
/// regression acceptance alike): a folder under the shared data and the glob of its frames.
pub const WALK_SEQUENCES: [(&str, &str); 5] = [
    ("registry/toon/robot", "*walk*"),
    ("registry/toon/zombie", "*walk*"),
    ("registry/toon/female_adventurer", "*walk*"),
    ("registry/toon/male_adventurer", "*walk*"),
    ("public/alien", "*.png"),
];

/// Runs `command` and returns its output, failing the test with the command's standard
/// error when it cannot start or does not succeed: what every command-line test checks first.
pub fn run_ok(command: &mut Command) -> Output {
    let out = command
        .output()
        .unwrap_or_else(|e| panic!("cannot start {command:?}: {e}"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Writes the whole of `bytes` to `path` at once, either by a rename over it (from
/// `path` + `.tmp`, what editors and deploy tools do) or in place: the two ways a watched
/// file changes under a running daemon, which the reload tests alternate.
pub fn write_whole(path: &Path, bytes: &[u8], by_rename: bool) {
    if by_rename {
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        std::fs::write(&tmp, bytes).unwrap();
        std::fs::rename(&tmp, path).unwrap();
    } else {
        std::fs::write(path, bytes).unwrap();
    }
}
