//! The memory a scene needs, estimated from the scene file and its pictures' headers before
//! any picture is decoded, so a scene too big for the machine is refused at once with an
//! error naming the limit, instead of growing for minutes until the kernel kills the player.
//!
//! The estimate is a sum of measured costs, rounded up (release build, `check` and `play`
//! peak resident sizes on scenes of 1 to 50 characters, 40 to 1000 pixel pictures, canvases
//! up to 4000 x 4000): a fixed base, a cost per layer (contour, anchors, a grid of at most 50 x 50 cells and
//! its BLOESS weights), a cost per picture pixel (decoded, premultiplied, matte, layer
//! copies), more for pictures matted automatically (GrabCut's models and graph), and a cost
//! per canvas pixel (the frame pool, the retained base and the renderer's scratch).

use super::{ActorKind, Scene};
use crate::error::InputError;
use crate::raster::picture_size;

/// The default of `--max-memory`: 2 GiB, far above any scene made of the shared pictures
/// (the garden needs about 90 MiB) and within what a kiosk computer has to spare.
pub const DEFAULT_MAX_MEMORY: u64 = 2 << 30;

/// What every playing scene costs before its actors (threads, the binary, buffers).
const BASE_BYTES: u64 = 32 << 20;
/// Per layer of a character (or per prop): contours, anchors, grid and its weights.
const LAYER_BYTES: u64 = 4 << 20;
/// Per pixel of a picture with its own alpha.
const PICTURE_PIXEL_BYTES: u64 = 32;
/// Per pixel of a picture matted automatically.
const MATTED_PIXEL_BYTES: u64 = 256;
/// Per pixel of the canvas.
const CANVAS_PIXEL_BYTES: u64 = 24;

/// The estimated bytes a scene needs to prepare and play at its canvas size; reads the
/// header of every picture (not the pixels).
pub fn estimate(scene: &Scene) -> Result<u64, InputError> {
    let pixels = |path: &std::path::Path| -> Result<u64, InputError> {
        let (w, h) = picture_size(path)?;
        Ok(w as u64 * h as u64)
    };
    let mut bytes = BASE_BYTES + scene.size[0] as u64 * scene.size[1] as u64 * CANVAS_PIXEL_BYTES;
    if let Some(bg) = &scene.background {
        bytes += pixels(bg)? * PICTURE_PIXEL_BYTES;
    }
    for actor in &scene.actors {
        let (pictures, layers, matted): (Vec<&std::path::Path>, usize, bool) = match &actor.kind {
            ActorKind::Character(c) => (
                c.poses
                    .iter()
                    .chain(c.labels.iter().flatten())
                    .map(|p| p.as_path())
                    .collect(),
                c.layers.len(),
                c.matte.is_some(),
            ),
            ActorKind::Prop(p) => (vec![p.picture.as_path()], 1, p.matte.is_some()),
        };
        let per_pixel = if matted {
            MATTED_PIXEL_BYTES
        } else {
            PICTURE_PIXEL_BYTES
        };
        bytes += layers as u64 * LAYER_BYTES;
        for p in pictures {
            bytes += pixels(p)? * per_pixel;
        }
    }
    Ok(bytes)
}

/// Refuses a scene whose [`estimate`] exceeds `max_memory` bytes, before any work starts;
/// returns the estimate otherwise.
pub fn check_memory(scene: &Scene, max_memory: u64) -> Result<u64, InputError> {
    let need = estimate(scene)?;
    if need > max_memory {
        return Err(InputError::file(
            &scene.path,
            format!(
                "the scene needs about {} MiB of memory ({} actor(s), canvas {} x {}), more \
                 than --max-memory allows ({} MiB); raise --max-memory or make the scene smaller",
                need.div_ceil(1 << 20),
                scene.actors.len(),
                scene.size[0],
                scene.size[1],
                max_memory >> 20
            ),
        ));
    }
    Ok(need)
}

/// Parses a memory size for `--max-memory`: bytes, or a number with K, M, G or T (powers
/// of 1024; `2G`, `1.5G`, `512M`).
pub fn parse_memory_size(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let (number, unit) = match t.char_indices().find(|(_, c)| c.is_ascii_alphabetic()) {
        Some((i, _)) => t.split_at(i),
        None => (t, ""),
    };
    let shift = match unit.to_ascii_uppercase().trim_end_matches(['B', 'I']) {
        "" => 0,
        "K" => 10,
        "M" => 20,
        "G" => 30,
        "T" => 40,
        _ => return Err(format!("`{text}`: unknown unit (use K, M, G or T)")),
    };
    let value: f64 = number
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a size such as 2G or 512M"))?;
    let bytes = value * (1u64 << shift) as f64;
    if !(bytes.is_finite() && bytes >= (16u64 << 20) as f64 && bytes < u64::MAX as f64) {
        return Err(format!("`{text}`: give at least 16M"));
    }
    Ok(bytes as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_with_binary_units() {
        assert_eq!(parse_memory_size("2G"), Ok(2 << 30));
        assert_eq!(parse_memory_size("512M"), Ok(512 << 20));
        assert_eq!(parse_memory_size("1.5GiB"), Ok(3 << 29));
        assert_eq!(parse_memory_size("33554432"), Ok(32 << 20));
        assert!(parse_memory_size("2X").is_err());
        assert!(parse_memory_size("1K").is_err(), "below 16M");
        assert!(parse_memory_size("lots").is_err());
    }

    #[test]
    fn the_estimate_grows_with_actors_and_canvas_and_is_enforced() {
        let d = crate::testdata::TempDir::new("budget").unwrap();
        image::save_buffer(
            d.path().join("a.png"),
            &[255u8; 4 * 100],
            10,
            10,
            image::ColorType::Rgba8,
        )
        .unwrap();
        let scene_of = |actors: usize, side: u32| {
            let mut text = format!("[scene]\nsize = [{side}, {side}]\n");
            for i in 0..actors {
                text.push_str(&format!(
                    "[[actor]]\nname = \"c{i}\"\nposes = [\"a.png\", \"a.png\"]\nat = [0, 0]\n"
                ));
            }
            super::super::parse(&d.path().join("scene.toml"), &text).unwrap()
        };
        let one = estimate(&scene_of(1, 100)).unwrap();
        let ten = estimate(&scene_of(10, 100)).unwrap();
        assert_eq!(ten - one, 9 * (LAYER_BYTES + 2 * 100 * PICTURE_PIXEL_BYTES));
        let wide = estimate(&scene_of(1, 1000)).unwrap();
        assert_eq!(wide - one, (1_000_000 - 10_000) * CANVAS_PIXEL_BYTES);
        let e = check_memory(&scene_of(10, 100), one)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--max-memory") && e.contains("10 actor(s)"),
            "{e}"
        );
        assert!(check_memory(&scene_of(10, 100), ten).is_ok());
    }
}
