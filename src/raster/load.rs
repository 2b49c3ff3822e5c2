use std::io::BufReader;
use std::path::Path;

use crate::error::InputError;

use super::Pixmap;

/// The largest width or height of a picture we agree to decode.
pub const MAX_PICTURE_SIDE: u32 = 16_384;
/// The largest pixel count of a picture we agree to decode (64 Mpx, 256 MB as RGBA8).
pub const MAX_PICTURE_PIXELS: u64 = 64 * 1024 * 1024;

/// Decodes a PNG or JPEG into straight RGBA8, refusing oversized headers before allocating.
///
/// Errors name the file and say what is wrong: missing, unreadable, not a picture, or too
/// large.
pub fn load_straight_rgba(path: &Path) -> Result<image::RgbaImage, InputError> {
    let file = std::fs::File::open(path).map_err(|e| {
        let what = if e.kind() == std::io::ErrorKind::NotFound {
            "file not found".to_string()
        } else {
            format!("cannot open: {e}")
        };
        InputError::file(path, what)
    })?;
    let mut reader = image::ImageReader::new(BufReader::new(file))
        .with_guessed_format()
        .map_err(|e| InputError::file(path, format!("cannot read: {e}")))?;
    if reader.format().is_none() {
        return Err(InputError::file(
            path,
            "not a picture (expected a PNG or JPEG file)",
        ));
    }
    let (w, h) = reader
        .into_dimensions()
        .map_err(|e| InputError::file(path, format!("not a readable picture: {e}")))?;
    check_size(path, w, h)?;
    // Reopen: `into_dimensions` consumed the reader.
    let file = std::fs::File::open(path)
        .map_err(|e| InputError::file(path, format!("cannot open: {e}")))?;
    reader = image::ImageReader::new(BufReader::new(file))
        .with_guessed_format()
        .map_err(|e| InputError::file(path, format!("cannot read: {e}")))?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_PICTURE_SIDE);
    limits.max_image_height = Some(MAX_PICTURE_SIDE);
    reader.limits(limits);
    let img = reader
        .decode()
        .map_err(|e| InputError::file(path, format!("cannot decode picture: {e}")))?;
    Ok(img.to_rgba8())
}

/// Decodes a picture file into a premultiplied [`Pixmap`].
pub fn load_picture(path: &Path) -> Result<Pixmap, InputError> {
    let img = load_straight_rgba(path)?;
    let (w, h) = img.dimensions();
    Ok(Pixmap::from_straight(w, h, img.into_raw()).expect("decoder returns w*h*4 bytes"))
}

fn check_size(path: &Path, w: u32, h: u32) -> Result<(), InputError> {
    if w == 0 || h == 0 {
        return Err(InputError::file(
            path,
            format!("picture is empty ({w} x {h})"),
        ));
    }
    if w > MAX_PICTURE_SIDE || h > MAX_PICTURE_SIDE || w as u64 * h as u64 > MAX_PICTURE_PIXELS {
        return Err(InputError::file(
            path,
            format!(
                "picture is too large ({w} x {h}); the limit is {MAX_PICTURE_SIDE} pixels a side \
                 and {MAX_PICTURE_PIXELS} pixels in all"
            ),
        ));
    }
    Ok(())
}
