use std::io::Cursor;
use std::path::Path;

use crate::error::InputError;

use super::Pixmap;
use super::png_chunks;

/// The largest width or height of a picture we agree to decode.
pub const MAX_PICTURE_SIDE: u32 = 16_384;
/// The largest pixel count of a picture we agree to decode (64 Mpx, 256 MB as RGBA8).
pub const MAX_PICTURE_PIXELS: u64 = 64 * 1024 * 1024;

/// The largest picture file read (compressed): a 64 Mpx PNG of noise still fits.
pub const MAX_PICTURE_FILE_BYTES: u64 = 512 * 1024 * 1024;

/// Decodes a PNG or JPEG into straight RGBA8, refusing oversized headers before allocating.
///
/// Only regular files are opened (a FIFO is refused without blocking), a PNG's chunk
/// structure is checked before the decoder sees it, and a panic inside the decoder (a
/// library bug on a malformed file) becomes an error naming the file instead of taking the
/// thread down. Errors name the file and say what is wrong: missing, unreadable, not a
/// picture, malformed, or too large.
pub fn load_straight_rgba(path: &Path) -> Result<image::RgbaImage, InputError> {
    let bytes = crate::input_file::read_bytes(path, MAX_PICTURE_FILE_BYTES)?;
    decode_straight_rgba(path, &bytes)
}

/// Decodes picture bytes as [`load_straight_rgba`] does; `path` names them in errors.
pub fn decode_straight_rgba(path: &Path, bytes: &[u8]) -> Result<image::RgbaImage, InputError> {
    if bytes.starts_with(&png_chunks::SIGNATURE) {
        png_chunks::check(bytes)
            .map_err(|what| InputError::file(path, format!("malformed PNG: {what}")))?;
    }
    let decode = std::panic::AssertUnwindSafe(|| decode_checked(path, bytes));
    std::panic::catch_unwind(decode).unwrap_or_else(|_| {
        Err(InputError::file(
            path,
            "malformed picture: the decoder failed on it",
        ))
    })
}

fn decode_checked(path: &Path, bytes: &[u8]) -> Result<image::RgbaImage, InputError> {
    let reader = || {
        image::ImageReader::new(Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| InputError::file(path, format!("cannot read: {e}")))
    };
    let probe = reader()?;
    if probe.format().is_none() {
        return Err(InputError::file(
            path,
            "not a picture (expected a PNG or JPEG file)",
        ));
    }
    let (w, h) = probe
        .into_dimensions()
        .map_err(|e| InputError::file(path, format!("not a readable picture: {e}")))?;
    check_size(path, w, h)?;
    let mut reader = reader()?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_PICTURE_SIDE);
    limits.max_image_height = Some(MAX_PICTURE_SIDE);
    reader.limits(limits);
    let img = reader
        .decode()
        .map_err(|e| InputError::file(path, format!("cannot decode picture: {e}")))?;
    Ok(img.to_rgba8())
}

/// The width and height a picture file declares, read from its header without decoding
/// its pixels (for estimates made before any work starts).
pub fn picture_size(path: &Path) -> Result<(u32, u32), InputError> {
    let file = crate::input_file::open_regular(path)?;
    let read = std::panic::AssertUnwindSafe(|| {
        let reader = image::ImageReader::new(std::io::BufReader::new(file))
            .with_guessed_format()
            .map_err(|e| InputError::file(path, format!("cannot read: {e}")))?;
        if reader.format().is_none() {
            return Err(InputError::file(
                path,
                "not a picture (expected a PNG or JPEG file)",
            ));
        }
        reader
            .into_dimensions()
            .map_err(|e| InputError::file(path, format!("not a readable picture: {e}")))
    });
    let (w, h) = std::panic::catch_unwind(read)
        .unwrap_or_else(|_| Err(InputError::file(path, "malformed picture header")))?;
    check_size(path, w, h)?;
    Ok((w, h))
}

/// Decodes a picture file into a premultiplied [`Pixmap`].
pub fn load_picture(path: &Path) -> Result<Pixmap, InputError> {
    let img = load_straight_rgba(path)?;
    let (w, h) = img.dimensions();
    Ok(Pixmap::from_straight(w, h, img.into_raw()).expect("decoder returns w*h*4 bytes"))
}

/// Decodes a pose or prop picture, which is drawn as a cut-out: refused when no pixel is
/// transparent (a JPEG, a photo, a sprite on a painted backdrop), since the whole rectangle
/// would then morph or sway as one opaque block. The message says how to cut it out.
pub fn load_cut_out(path: &Path) -> Result<Pixmap, InputError> {
    let picture = load_picture(path)?;
    if picture.data().chunks_exact(4).all(|px| px[3] == 255) {
        return Err(InputError::file(
            path,
            "has no transparent pixel, so the whole picture would be drawn as one block; cut \
             the subject out: add `matte = { rect = [x, y, w, h] }` to its actor (`matte = {}` \
             takes the whole picture), press M in `inbetween edit` and drag a rectangle, or \
             make the scene with `inbetween new --matte`",
        ));
    }
    Ok(picture)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_palette_png_with_a_ragged_palette_is_an_input_error_not_a_panic() {
        let d = testkit::TempDir::new("ragged-palette").unwrap();
        let bad = d.path().join("pose.png");
        std::fs::write(&bad, testkit::palette_png(&[255, 0, 0, 7])).unwrap();
        let e = load_picture(&bad).unwrap_err().to_string();
        assert!(e.contains("pose.png") && e.contains("PLTE"), "{e}");
        let good = d.path().join("good.png");
        std::fs::write(&good, testkit::palette_png(&[255, 0, 0])).unwrap();
        let p = load_picture(&good).unwrap();
        assert_eq!(
            (p.width(), p.height(), p.pixel(1, 1)),
            (2, 2, [255, 0, 0, 255])
        );
    }
}
