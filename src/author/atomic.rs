//! Replacing a file so that nobody ever sees half of it: a player watching the scene, a
//! power cut or a `kill -9` in the middle of a save find the old file or the new one.

use std::io::Write;
use std::path::{Path, PathBuf};

/// The temporary name `path` is written under before the rename: hidden, in the same
/// folder (a rename only replaces atomically within one file system), and tagged with the
/// process id so two writers never share one.
pub fn temporary_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// Writes `bytes` to `path` atomically: to [`temporary_name`], flushed to disk, then
/// renamed over `path`. An existing file's permissions are kept. On failure the temporary
/// file is removed and `path` is untouched.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = temporary_name(path);
    let written = (|| {
        let mut file = std::fs::File::create(&tmp)?;
        file.write_all(bytes)?;
        if let Ok(meta) = std::fs::metadata(path) {
            file.set_permissions(meta.permissions())?;
        }
        file.sync_all()?;
        drop(file);
        std::fs::rename(&tmp, path)
    })();
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_the_file_and_leaves_no_temporary_file() {
        let dir = crate::testdata::TempDir::new("atomic").unwrap();
        let file = dir.path().join("scene.toml");
        std::fs::write(&file, "old").unwrap();
        write_atomically(&file, b"new text").unwrap();
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "new text");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["scene.toml"]);
    }

    #[test]
    fn a_failed_write_leaves_the_old_file() {
        let dir = crate::testdata::TempDir::new("atomic-fail").unwrap();
        // The target is a folder: the rename fails, and the temporary file goes.
        let target = dir.path().join("scene.toml");
        std::fs::create_dir(&target).unwrap();
        std::fs::write(target.join("inside"), "x").unwrap();
        assert!(write_atomically(&target, b"new").is_err());
        assert!(target.join("inside").exists());
        assert!(!temporary_name(&target).exists());
    }
}
