//! Opening files the user names (scenes, retargets, shows, pictures, BVH, models, CSV):
//! only regular files, never blocking, never larger than the reader agreed to.
//!
//! A named pipe or a device where a file is expected would block `open` or `read` forever
//! (a kiosk frozen by a stray `mkfifo`), and a huge file would be read whole into memory
//! before any parser could refuse it. Every loader opens its input through
//! [`open_regular`] or [`read_bytes`], which check the metadata first, open without
//! blocking, check again on the open descriptor (the path may have been swapped in
//! between), and read at most the stated number of bytes.

use std::fs::File;
use std::io::Read;
use std::path::Path;

use crate::error::InputError;

/// The largest text input read whole (scene, retarget, show, CSV, BVH, model file): far
/// above any real one (the shared BVH files are a few MB), far below what would hurt.
pub const MAX_TEXT_BYTES: u64 = 256 * 1024 * 1024;

/// What a non-regular file is, for messages.
fn what_it_is(meta: &std::fs::Metadata) -> &'static str {
    let kind = meta.file_type();
    if kind.is_dir() {
        "a folder"
    } else if is_fifo(&kind) {
        "a named pipe (FIFO)"
    } else {
        "not a regular file (a device or a socket?)"
    }
}

fn not_regular(path: &Path, meta: &std::fs::Metadata) -> InputError {
    let what = what_it_is(meta);
    InputError::file(path, format!("is {what}; only regular files are read"))
}

#[cfg(unix)]
fn is_fifo(kind: &std::fs::FileType) -> bool {
    use std::os::unix::fs::FileTypeExt;
    kind.is_fifo()
}

#[cfg(not(unix))]
fn is_fifo(_: &std::fs::FileType) -> bool {
    false
}

fn open_error(path: &Path, e: &std::io::Error) -> InputError {
    match e.kind() {
        std::io::ErrorKind::NotFound => InputError::file(path, "file not found"),
        std::io::ErrorKind::PermissionDenied => InputError::file(path, "permission denied"),
        _ => InputError::file(path, format!("cannot open: {e}")),
    }
}

/// Opens `path` for reading if it is a regular file (symbolic links are followed), without
/// ever blocking on a FIFO or a device.
pub fn open_regular(path: &Path) -> Result<File, InputError> {
    let meta = std::fs::metadata(path).map_err(|e| open_error(path, &e))?;
    if !meta.is_file() {
        return Err(not_regular(path, &meta));
    }
    let file = open_nonblocking(path).map_err(|e| open_error(path, &e))?;
    // The path may have been replaced by a pipe between the check and the open.
    let meta = file.metadata().map_err(|e| open_error(path, &e))?;
    if !meta.is_file() {
        return Err(not_regular(path, &meta));
    }
    Ok(file)
}

fn open_nonblocking(path: &Path) -> std::io::Result<File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    // O_NONBLOCK makes opening a FIFO return at once; on a regular file it changes nothing.
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    options.open(path)
}

/// Creates (or truncates) `path` for a stream of output (a GIF, a y4m stream) without ever
/// blocking in `open`: a plain open of a FIFO waits for a reader, and a process waiting there
/// cannot act on SIGTERM. A FIFO with a reader (`y4m:` piped into ffmpeg through `mkfifo`)
/// is streamed to as usual; one nobody reads is refused at once, saying so.
pub fn create_output(path: &Path) -> Result<File, InputError> {
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create(true).truncate(true);
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    let file = options.open(path).map_err(|e| {
        #[cfg(target_os = "linux")]
        if e.raw_os_error() == Some(libc::ENXIO) {
            return InputError::file(
                path,
                "is a named pipe (FIFO) that nobody reads; start its reader first, or name a \
                 regular file",
            );
        }
        InputError::file(path, format!("cannot create: {e}"))
    })?;
    // Writes block as usual once a reader is there (a full pipe waits for it to read).
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        let fd = file.as_raw_fd();
        // SAFETY: fcntl on a descriptor this function owns, with flag arguments only.
        unsafe {
            let flags = libc::fcntl(fd, libc::F_GETFL);
            if flags >= 0 {
                libc::fcntl(fd, libc::F_SETFL, flags & !libc::O_NONBLOCK);
            }
        }
    }
    Ok(file)
}

/// Refuses an output file (written whole at the end: stats, reports) that exists and is
/// not a regular file after following links: a FIFO would block the write, a device
/// would be written over. What is written goes through
/// [`crate::atomic_file::write_atomically`].
pub fn check_output_file(path: &Path) -> Result<(), InputError> {
    match std::fs::metadata(path) {
        Ok(meta) if !meta.is_file() => Err(InputError::file(
            path,
            format!("is {}; refusing to write over it", what_it_is(&meta)),
        )),
        _ => Ok(()),
    }
}

/// Reads a regular file whole, refusing one larger than `max_bytes`.
pub fn read_bytes(path: &Path, max_bytes: u64) -> Result<Vec<u8>, InputError> {
    let file = open_regular(path)?;
    let len = file.metadata().map(|m| m.len()).unwrap_or(0);
    if len > max_bytes {
        return Err(too_large(path, len, max_bytes));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    // One byte more than allowed tells a file that grew while being read.
    file.take(max_bytes + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| InputError::file(path, format!("cannot read: {e}")))?;
    if bytes.len() as u64 > max_bytes {
        return Err(too_large(path, bytes.len() as u64, max_bytes));
    }
    Ok(bytes)
}

/// Reads a regular text file whole (at most [`MAX_TEXT_BYTES`]), which must be UTF-8.
pub fn read_text(path: &Path) -> Result<String, InputError> {
    let bytes = read_bytes(path, MAX_TEXT_BYTES)?;
    String::from_utf8(bytes).map_err(|_| InputError::file(path, "is not UTF-8 text"))
}

fn too_large(path: &Path, len: u64, max: u64) -> InputError {
    InputError::file(
        path,
        format!("is {len} bytes, more than the {max} accepted for this kind of file"),
    )
}

/// Whether `path` names a regular file (following links): the check every "is it there?"
/// question about an input uses, so a FIFO counts as absent rather than as a file to read.
pub fn is_regular(path: &Path) -> bool {
    std::fs::metadata(path).is_ok_and(|m| m.is_file())
}

/// Resolves `rel`, a path a scene or retarget file names, inside `dir` (that file's folder;
/// empty means the current one): relative, not leaving the folder by `..` or by a link,
/// naming an existing regular file. `what` names the kind of file in the advice ("the
/// pictures", "the CSV"). The one check every loader shares, so `check`, `play` and
/// retargets accept exactly the same paths.
pub fn resolve_inside(dir: &Path, rel: &str, what: &str) -> Result<std::path::PathBuf, String> {
    use std::path::Component;
    let rel_path = Path::new(rel);
    if rel.is_empty() {
        return Err("path is empty".into());
    }
    if rel_path.is_absolute() || rel_path.has_root() {
        return Err(format!(
            "`{rel}` is absolute; paths are relative to the file that names them"
        ));
    }
    let mut depth = 0i32;
    for c in rel_path.components() {
        depth += match c {
            Component::Normal(_) => 1,
            Component::CurDir => 0,
            _ => -1,
        };
        if depth < 0 {
            return Err(format!(
                "`{rel}` leaves the scene's folder; keep {what} beside the scene"
            ));
        }
    }
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let full = dir.join(rel_path);
    let meta = std::fs::metadata(&full).map_err(|_| format!("`{rel}`: file not found"))?;
    if !meta.is_file() {
        return Err(format!("`{rel}` is not a regular file"));
    }
    // Symbolic links may still point outside: compare canonical paths (and refuse when
    // they cannot be compared).
    let (Ok(d), Ok(f)) = (dir.canonicalize(), full.canonicalize()) else {
        return Err(format!("`{rel}`: cannot resolve its real location"));
    };
    if !f.starts_with(&d) {
        return Err(format!(
            "`{rel}` resolves outside the scene's folder (a link?)"
        ));
    }
    Ok(full)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(target_os = "linux")]
    #[test]
    fn a_named_pipe_is_refused_without_blocking() {
        let d = testkit::TempDir::new("fifo").unwrap();
        let p = d.path().join("scene.toml");
        testkit::make_fifo(&p);
        let started = std::time::Instant::now();
        let e = read_text(&p).unwrap_err().to_string();
        assert!(e.contains("named pipe") && e.contains("scene.toml"), "{e}");
        assert!(started.elapsed() < std::time::Duration::from_secs(1));
        assert!(!is_regular(&p));
    }

    #[test]
    fn folders_missing_files_and_oversized_files_are_named() {
        let d = testkit::TempDir::new("input-file").unwrap();
        let e = read_text(d.path()).unwrap_err().to_string();
        assert!(e.contains("a folder"), "{e}");
        let e = read_text(&d.path().join("nope")).unwrap_err().to_string();
        assert!(e.contains("file not found"), "{e}");
        let big = d.path().join("big.csv");
        std::fs::write(&big, vec![b'1'; 100]).unwrap();
        let e = read_bytes(&big, 99).unwrap_err().to_string();
        assert!(e.contains("100 bytes") && e.contains("99"), "{e}");
        assert_eq!(read_bytes(&big, 100).unwrap().len(), 100);
        std::fs::write(&big, [0xff, 0xfe]).unwrap();
        assert!(read_text(&big).unwrap_err().to_string().contains("UTF-8"));
    }

    #[cfg(unix)]
    #[test]
    fn a_link_out_of_the_folder_is_refused_with_or_without_a_directory_part() {
        let d = testkit::TempDir::new("resolve-inside").unwrap();
        let outside = d.path().join("outside.csv");
        std::fs::write(&outside, "a\n1\n").unwrap();
        let scene = d.path().join("scene");
        std::fs::create_dir(&scene).unwrap();
        std::os::unix::fs::symlink(&outside, scene.join("sway.csv")).unwrap();
        std::fs::write(scene.join("real.csv"), "a\n1\n").unwrap();
        let e = resolve_inside(&scene, "sway.csv", "the CSV").unwrap_err();
        assert!(e.contains("outside"), "{e}");
        assert!(resolve_inside(&scene, "real.csv", "the CSV").is_ok());
        assert!(
            resolve_inside(&scene, "../outside.csv", "the CSV")
                .unwrap_err()
                .contains("leaves")
        );
        assert!(
            resolve_inside(&scene, "/etc/passwd", "the CSV")
                .unwrap_err()
                .contains("absolute")
        );
    }
}
