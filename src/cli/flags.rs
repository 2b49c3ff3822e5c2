//! Values of flags that several commands take: an output size (`--size WxH`) and a file
//! written at exit (`--stats`, `--json`, `--output`), each checked with an error naming the
//! flag.

use std::path::Path;

use inbetween::error::InputError;

/// Parses `WxH` for a flag.
pub fn parse_size(flag: &str, text: &str) -> Result<(u32, u32), InputError> {
    let bad = || {
        InputError::value(
            flag,
            format!("`{text}` is not a size; use WIDTHxHEIGHT, e.g. 1920x1080"),
        )
    };
    let (w, h) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (
        w.trim().parse().map_err(|_| bad())?,
        h.trim().parse().map_err(|_| bad())?,
    );
    let max = inbetween::raster::MAX_PICTURE_SIDE;
    if w == 0 || h == 0 || w > max || h > max {
        return Err(InputError::value(
            flag,
            format!("{w}x{h} is out of range: each side must be 1 to {max}"),
        ));
    }
    Ok((w, h))
}

/// A file the program writes at exit must have an existing folder to go in: found out now,
/// not after weeks of playback.
pub fn check_writable_file(flag: &str, path: &Path) -> Result<(), InputError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if path.is_dir() {
        return Err(InputError::value(
            flag,
            format!("{} is a folder, not a file", path.display()),
        ));
    }
    if !dir.is_dir() {
        return Err(InputError::value(
            flag,
            format!(
                "{}: the folder {} does not exist",
                path.display(),
                dir.display()
            ),
        ));
    }
    inbetween::input_file::check_output_file(path)
}
