//! Where the shared test data lives, for tests and benches.
//!
//! Tests that read `../shared/data` call [`shared_data`]: on a user's fresh clone the folder
//! is absent and the test skips with a printed reason; in CI (`CI=true`) the folder is always
//! there, so its absence is a wrong path and a failure.

use std::path::PathBuf;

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
