//! Making or replacing a whole folder so that it is only ever the old folder or the new one,
//! whole: `inbetween new` builds the scene in a hidden sibling, validates it there, and only
//! then moves it into place, so a refused scene, an I/O error midway or a `kill -9` leaves
//! the folder as it was.
//!
//! Replacing a folder that exists (`new --force`) first carries its other files (the ones
//! the new folder does not replace: a retarget file, notes) into the sibling as hard links
//! (copies where links cannot be made), so the new folder is validated as it will be; then
//! the two are swapped in one `renameat2(RENAME_EXCHANGE)` and the old one is removed.
//! Nothing is ever written into the folder being replaced, so a picture in it (a source of
//! the new scene) or a symlink in it (to a file elsewhere) is never written over.

use std::io;
use std::path::{Path, PathBuf};

/// The marker in a staging folder's name, between the folder's name and the process id.
const STAGING_TAG: &str = ".inbetween-staging-";

/// A hidden folder beside the folder it will become (or replace); removed when dropped
/// without [`StagedFolder::commit`].
pub struct StagedFolder {
    staging: PathBuf,
    dir: PathBuf,
    committed: bool,
}

/// The folder holding `dir` (`.` for a bare name).
fn parent_of(dir: &Path) -> &Path {
    match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// The prefix of the staging folders of `name`: `.NAME.inbetween-staging-`.
fn staging_prefix(name: &str) -> String {
    format!(".{name}{STAGING_TAG}")
}

/// Whether the process `pid` is running (a staging folder of a live writer is left alone).
fn alive(pid: u32) -> bool {
    Path::new("/proc").join(pid.to_string()).exists()
}

/// Removes staging folders of `name` left in `parent` by writers that were killed.
fn remove_stale(parent: &Path, name: &str) {
    let prefix = staging_prefix(name);
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    for entry in entries.flatten() {
        let file_name = entry.file_name().to_string_lossy().into_owned();
        let Some(rest) = file_name.strip_prefix(&prefix) else {
            continue;
        };
        let pid = rest.split('-').next().and_then(|p| p.parse::<u32>().ok());
        if pid.is_some_and(|p| p != std::process::id() && !alive(p)) {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

impl StagedFolder {
    /// A new, empty staging folder beside `dir` (made exclusively: never one that exists).
    pub fn create(dir: &Path) -> io::Result<StagedFolder> {
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "not a folder name"))?;
        let parent = parent_of(dir);
        remove_stale(parent, &name);
        for attempt in 0..64u32 {
            let staging = parent.join(format!(
                "{}{}-{attempt}",
                staging_prefix(&name),
                std::process::id()
            ));
            match std::fs::create_dir(&staging) {
                Ok(()) => {
                    return Ok(StagedFolder {
                        staging,
                        dir: dir.to_path_buf(),
                        committed: false,
                    });
                }
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {}
                Err(e) => return Err(e),
            }
        }
        Err(io::Error::other("no free name for a staging folder"))
    }

    /// The staging folder, where the new folder's files are made.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// Carries the files of the folder being replaced that the staged folder does not
    /// have into it (hard links, else copies; symlinks as symlinks; subfolders whole), so
    /// the staged folder is what the folder will be. Nothing when the folder does not exist.
    pub fn carry_over_the_rest(&self) -> io::Result<()> {
        if std::fs::symlink_metadata(&self.dir).is_err() {
            return Ok(());
        }
        carry(&self.dir, &self.staging)
    }

    /// Moves the staged folder into place: a rename when the folder does not exist, else
    /// an atomic exchange with it, after which the old folder is removed. Flushes the
    /// parent folder so the move survives a power cut.
    pub fn commit(mut self) -> io::Result<()> {
        let parent = parent_of(&self.dir).to_path_buf();
        for_each_file(&self.staging, &mut |f| std::fs::File::open(f)?.sync_all())?;
        crate::atomic_file::sync_folder(&self.staging)?;
        if std::fs::symlink_metadata(&self.dir).is_err() {
            std::fs::rename(&self.staging, &self.dir)?;
            self.committed = true;
        } else {
            exchange(&self.staging, &self.dir)?;
            self.committed = true;
            // The staging name now holds the old folder.
            std::fs::remove_dir_all(&self.staging)?;
        }
        crate::atomic_file::sync_folder(&parent)
    }
}

impl Drop for StagedFolder {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

/// Calls `f` on every regular file under `dir`.
fn for_each_file(dir: &Path, f: &mut dyn FnMut(&Path) -> io::Result<()>) -> io::Result<()> {
    for entry in std::fs::read_dir(dir)? {
        let entry = entry?;
        let kind = entry.file_type()?;
        if kind.is_dir() {
            for_each_file(&entry.path(), f)?;
        } else if kind.is_file() {
            f(&entry.path())?;
        }
    }
    Ok(())
}

/// Links (or copies) every entry of `from` that `to` lacks into `to`, recursively.
fn carry(from: &Path, to: &Path) -> io::Result<()> {
    for entry in std::fs::read_dir(from)? {
        let entry = entry?;
        let dest = to.join(entry.file_name());
        if std::fs::symlink_metadata(&dest).is_ok() {
            continue; // replaced by the new folder
        }
        let kind = entry.file_type()?;
        let src = entry.path();
        if kind.is_symlink() {
            symlink(&std::fs::read_link(&src)?, &dest)?;
        } else if kind.is_dir() {
            std::fs::create_dir(&dest)?;
            carry(&src, &dest)?;
        } else if kind.is_file() && std::fs::hard_link(&src, &dest).is_err() {
            std::fs::copy(&src, &dest)?;
        }
        // FIFOs, sockets and devices are not carried: a scene folder has no use for them.
    }
    Ok(())
}

#[cfg(unix)]
fn symlink(target: &Path, link: &Path) -> io::Result<()> {
    std::os::unix::fs::symlink(target, link)
}

#[cfg(not(unix))]
fn symlink(_target: &Path, _link: &Path) -> io::Result<()> {
    Ok(())
}

/// Swaps two folders in one step (Linux `renameat2(RENAME_EXCHANGE)`); where the file
/// system cannot, falls back to two renames (a moment when the folder is absent, never
/// half-made).
fn exchange(a: &Path, b: &Path) -> io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::ffi::OsStrExt;
        let ca = std::ffi::CString::new(a.as_os_str().as_bytes())?;
        let cb = std::ffi::CString::new(b.as_os_str().as_bytes())?;
        // SAFETY: both paths are valid NUL-terminated strings that outlive the call.
        let r = unsafe {
            libc::renameat2(
                libc::AT_FDCWD,
                ca.as_ptr(),
                libc::AT_FDCWD,
                cb.as_ptr(),
                libc::RENAME_EXCHANGE,
            )
        };
        if r == 0 {
            return Ok(());
        }
        let e = io::Error::last_os_error();
        if !matches!(e.raw_os_error(), Some(libc::EINVAL | libc::ENOSYS)) {
            return Err(e);
        }
    }
    // `a` becomes `b`, and `b` moves to a second staging name, then takes `a`'s.
    let mut aside = a.as_os_str().to_owned();
    aside.push("-old");
    let aside = PathBuf::from(aside);
    std::fs::rename(b, &aside)?;
    std::fs::rename(a, b)?;
    std::fs::rename(&aside, a)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(dir: &Path) -> Vec<(String, String)> {
        let mut files: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| {
                let e = e.unwrap();
                let text = std::fs::read_to_string(e.path()).unwrap_or_default();
                (e.file_name().to_string_lossy().into_owned(), text)
            })
            .collect();
        files.sort();
        files
    }

    fn pair(name: &str, text: &str) -> (String, String) {
        (name.into(), text.into())
    }

    #[test]
    fn a_new_folder_appears_whole_and_a_dropped_one_leaves_nothing() {
        let root = testkit::TempDir::new("staged").unwrap();
        let dir = root.path().join("scene");
        let staged = StagedFolder::create(&dir).unwrap();
        std::fs::write(staged.path().join("a"), "1").unwrap();
        assert!(!dir.exists(), "nothing is in place before the commit");
        staged.commit().unwrap();
        assert_eq!(read(&dir), [pair("a", "1")]);

        let staged = StagedFolder::create(&root.path().join("other")).unwrap();
        std::fs::write(staged.path().join("a"), "1").unwrap();
        drop(staged);
        assert_eq!(
            read(root.path()).len(),
            1,
            "only the committed folder is left"
        );
    }

    #[cfg(unix)]
    #[test]
    fn replacing_keeps_the_other_files_and_never_writes_through_a_link() {
        let root = testkit::TempDir::new("staged-replace").unwrap();
        let dir = root.path().join("scene");
        std::fs::create_dir(&dir).unwrap();
        std::fs::write(dir.join("scene.toml"), "old").unwrap();
        std::fs::write(dir.join("notes"), "mine").unwrap();
        let outside = root.path().join("outside.png");
        std::fs::write(&outside, "outside").unwrap();
        std::os::unix::fs::symlink(&outside, dir.join("a.png")).unwrap();

        let staged = StagedFolder::create(&dir).unwrap();
        std::fs::write(staged.path().join("scene.toml"), "new").unwrap();
        std::fs::write(staged.path().join("a.png"), "picture").unwrap();
        staged.carry_over_the_rest().unwrap();
        assert_eq!(read(&dir)[2], pair("scene.toml", "old"), "old until commit");
        staged.commit().unwrap();
        assert_eq!(
            read(&dir),
            [
                pair("a.png", "picture"),
                pair("notes", "mine"),
                pair("scene.toml", "new")
            ]
        );
        assert_eq!(std::fs::read_to_string(&outside).unwrap(), "outside");
        let left: Vec<_> = read(root.path()).into_iter().map(|(n, _)| n).collect();
        assert_eq!(left, ["outside.png", "scene"], "the old folder is gone");
    }
}
