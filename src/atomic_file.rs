//! The one path every write that replaces a user's file goes through, so that nobody ever
//! sees half of it: a player watching the scene, a power cut or a `kill -9` in the middle
//! of a save find the old file or the new one.
//!
//! The new text goes to a fresh temporary file beside the target, created with create-new
//! (`O_EXCL`: a link planted under that name is never followed), flushed to disk, renamed
//! over the target, and the folder is flushed so the rename itself survives a power cut.
//! A target that is a symlink is written through: the file it points to (at the end of the
//! chain) is the one replaced, atomically, and the link stays a link. A link that points
//! nowhere, and a target that is not a regular file (a folder, a FIFO, a block device), are
//! refused with a message saying so; nothing is written. A character device (`/dev/null`)
//! is written to directly: there is no file to replace.

use std::fs::{File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// How many temporary names are tried before giving up (each taken name is another
/// writer's, or one planted there).
const NAME_ATTEMPTS: u64 = 64;

/// Temporary files made by this process so far: part of each one's name, so two threads
/// never pick the same.
static CALLS: AtomicU64 = AtomicU64::new(0);

/// The folder holding `path` (`.` for a bare file name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// The file a write to `path` replaces: `path` itself, or the end of its symlink chain.
/// `None` when nothing is there yet (a new file).
fn target_of(path: &Path) -> io::Result<(PathBuf, Option<std::fs::Metadata>)> {
    let meta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok((path.to_path_buf(), None)),
        Err(e) => return Err(e),
    };
    let (target, meta) = if meta.file_type().is_symlink() {
        let real = std::fs::canonicalize(path).map_err(|e| {
            let to = std::fs::read_link(path).unwrap_or_default();
            io::Error::new(
                e.kind(),
                format!(
                    "is a symlink to {}, which does not resolve ({e}); refusing to write \
                     through it",
                    to.display()
                ),
            )
        })?;
        let meta = std::fs::metadata(&real)?;
        (real, meta)
    } else {
        (path.to_path_buf(), meta)
    };
    if !meta.is_file() && !is_char_device(&meta) {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!(
                "{} is not a regular file (a folder, FIFO or device); refusing to replace it",
                target.display()
            ),
        ));
    }
    Ok((target, Some(meta)))
}

/// A character device (`/dev/null`, a terminal): written to directly, since nothing on
/// disk is replaced and a rename over it would replace the device itself.
fn is_char_device(meta: &std::fs::Metadata) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        meta.file_type().is_char_device()
    }
    #[cfg(not(unix))]
    {
        let _ = meta;
        false
    }
}

/// Creates a new file in `folder` under a fresh hidden name derived from `name`, with
/// create-new (never an existing file, never through a link), and returns it and its path.
fn create_temporary(folder: &Path, name: &str) -> io::Result<(File, PathBuf)> {
    let mut last = None;
    for _ in 0..NAME_ATTEMPTS {
        let call = CALLS.fetch_add(1, Ordering::Relaxed);
        let tmp = folder.join(format!(".{name}.{}-{call}.tmp", std::process::id()));
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(file) => return Ok((file, tmp)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last.unwrap_or_else(|| io::Error::other("no free temporary name")))
}

/// Flushes `folder`'s entries (a rename or a new name in it) to disk.
pub fn sync_folder(folder: &Path) -> io::Result<()> {
    File::open(folder)?.sync_all()
}

/// Writes `bytes` to the new file `path` (refused when anything, even a dangling link, is
/// there) and flushes it to disk: for files made inside a folder nobody else sees yet.
pub fn write_new(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut file = OpenOptions::new().write(true).create_new(true).open(path)?;
    file.write_all(bytes)?;
    file.sync_all()
}

/// A replacement of a user's file being written: a temporary file beside the file it will
/// replace, which [`Replacement::commit`] renames over it. Dropped without a commit, the
/// temporary file is removed and the user's file is untouched. Lets a writer stream (a GIF
/// of many frames) with the same guarantees as [`write_atomically`].
pub struct Replacement {
    file: Option<File>,
    tmp: PathBuf,
    target: PathBuf,
    permissions: Option<std::fs::Permissions>,
}

impl Replacement {
    /// Starts replacing `path` (or, when it is a symlink, the file it points to); refuses a
    /// dangling link and anything that is not a regular file.
    pub fn create(path: &Path) -> io::Result<Replacement> {
        let (target, meta) = target_of(path)?;
        if meta.as_ref().is_some_and(is_char_device) {
            let file = OpenOptions::new().write(true).open(&target)?;
            return Ok(Replacement {
                file: Some(file),
                tmp: PathBuf::new(),
                target,
                permissions: None,
            });
        }
        let name = target
            .file_name()
            .map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
        let (file, tmp) = create_temporary(folder_of(&target), &name)?;
        Ok(Replacement {
            file: Some(file),
            tmp,
            target,
            permissions: meta.map(|m| m.permissions()),
        })
    }

    /// The temporary file to write the new contents to.
    pub fn file(&mut self) -> &mut File {
        self.file
            .as_mut()
            .expect("a replacement holds its file until committed")
    }

    /// Flushes the new contents to disk, renames them over the file (keeping an existing
    /// file's permissions) and flushes the folder; returns the file replaced.
    pub fn commit(mut self) -> io::Result<PathBuf> {
        let file = self.file.take().expect("committed once");
        if self.tmp.as_os_str().is_empty() {
            // A device, written directly: nothing to rename.
            return Ok(std::mem::take(&mut self.target));
        }
        if let Some(permissions) = self.permissions.take() {
            file.set_permissions(permissions)?;
        }
        file.sync_all()?;
        drop(file);
        std::fs::rename(&self.tmp, &self.target)?;
        // Renamed: nothing left for drop to remove.
        self.tmp = PathBuf::new();
        sync_folder(folder_of(&self.target))?;
        Ok(std::mem::take(&mut self.target))
    }
}

impl Write for Replacement {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.file().write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.file().flush()
    }
}

impl Drop for Replacement {
    fn drop(&mut self) {
        if !self.tmp.as_os_str().is_empty() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Writes `bytes` over `path` atomically (see the module notes) and returns the file that
/// was replaced: `path`, or the file its symlink points to. An existing file's permissions
/// are kept. On failure the temporary file is removed and the file is untouched.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> io::Result<PathBuf> {
    let mut replacement = Replacement::create(path)?;
    replacement.file().write_all(bytes)?;
    replacement.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut names: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn replaces_the_file_and_leaves_no_temporary_file() {
        let dir = testkit::TempDir::new("atomic").unwrap();
        let file = dir.path().join("scene.toml");
        std::fs::write(&file, "old").unwrap();
        assert_eq!(write_atomically(&file, b"new text").unwrap(), file);
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "new text");
        assert_eq!(names(dir.path()), ["scene.toml"]);
    }

    #[test]
    fn a_failed_write_leaves_the_old_file() {
        let dir = testkit::TempDir::new("atomic-fail").unwrap();
        // The target is a folder: refused, and no temporary file is left.
        let target = dir.path().join("scene.toml");
        std::fs::create_dir(&target).unwrap();
        std::fs::write(target.join("inside"), "x").unwrap();
        let e = write_atomically(&target, b"new").unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
        assert!(target.join("inside").exists());
        assert_eq!(names(dir.path()), ["scene.toml"]);
    }

    #[cfg(unix)]
    #[test]
    fn dev_null_is_written_to_directly() {
        let null = Path::new("/dev/null");
        assert_eq!(write_atomically(null, b"discarded").unwrap(), null);
        let meta = std::fs::metadata(null).unwrap();
        assert!(is_char_device(&meta), "/dev/null is still the device");
    }

    #[cfg(unix)]
    #[test]
    fn a_symlink_is_written_through_and_stays_a_link() {
        let dir = testkit::TempDir::new("atomic-link").unwrap();
        let real = dir.path().join("real.toml");
        std::fs::write(&real, "old").unwrap();
        let link = dir.path().join("scene.toml");
        std::os::unix::fs::symlink("real.toml", &link).unwrap();
        let replaced = write_atomically(&link, b"new").unwrap();
        assert_eq!(replaced, std::fs::canonicalize(&real).unwrap());
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read_to_string(&real).unwrap(), "new");
        assert_eq!(names(dir.path()), ["real.toml", "scene.toml"]);
    }

    #[cfg(unix)]
    #[test]
    fn a_dangling_symlink_is_refused_and_a_planted_temporary_link_not_followed() {
        let dir = testkit::TempDir::new("atomic-dangling").unwrap();
        let link = dir.path().join("scene.toml");
        std::os::unix::fs::symlink("nowhere.toml", &link).unwrap();
        let e = write_atomically(&link, b"new").unwrap_err();
        assert!(
            e.to_string().contains("refusing to write through it"),
            "{e}"
        );
        assert!(!dir.path().join("nowhere.toml").exists());

        // Links planted under every name the next write could pick: none is followed.
        let file = dir.path().join("other.toml");
        std::fs::write(&file, "old").unwrap();
        let victim = dir.path().join("victim");
        std::fs::write(&victim, "keep").unwrap();
        let first = CALLS.load(Ordering::Relaxed);
        for call in first..first + NAME_ATTEMPTS - 1 {
            let name = format!(".other.toml.{}-{call}.tmp", std::process::id());
            std::os::unix::fs::symlink(&victim, dir.path().join(name)).unwrap();
        }
        write_atomically(&file, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "new");
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep");
    }
}
