//! The memory a scene needs, estimated from the scene file and its pictures' headers before
//! any picture is decoded, so a scene too big for the machine is refused at once with an
//! error naming the limit, instead of growing for minutes until the kernel kills the player.
//!
//! The estimate is a sum of measured costs, rounded up (release build, peak resident sizes
//! of `play --sink null` on the shipped scenes and of `render` on pairs of sprites, line art
//! and colour noise with and without `--parts auto`): a fixed base, a cost per layer
//! (contour, anchors, a grid of at most 50 x 50 cells and its BLOESS weights), a cost per
//! pixel of a character's or prop's picture (decoded, premultiplied, matte, shape field,
//! layer copies), less for a background (decoded and drawn only), more for pictures matted
//! automatically (GrabCut's models and graph) or split into parts automatically (a layer
//! per part), and a cost per canvas pixel (the frame pool, the retained base and the
//! renderer's scratch). Every per-picture stage has a bound of its own that keeps it
//! within these costs: at most [`crate::shape::MAX_ANCHORS`] anchors and
//! [`crate::shape::MAX_PIECES`] contour pieces per picture (contour points are at most two
//! per pixel), at most [`crate::parts::MAX_REGIONS`] automatic parts.

use std::path::Path;

use super::{ActorKind, Scene};
use crate::error::InputError;
use crate::raster::picture_size;

/// The default of `--max-memory`: 2 GiB, far above any scene made of the shared pictures
/// (the garden needs about 40 MiB) and within what a kiosk computer has to spare.
pub const DEFAULT_MAX_MEMORY: u64 = 2 << 30;

/// What every run costs before its actors (threads, the binary, buffers).
const BASE_BYTES: u64 = 8 << 20;
/// Per layer of a character (or per prop): contours, anchors, grid and its weights.
const LAYER_BYTES: u64 = 512 << 10;
/// Per pixel of a character's or prop's picture with its own alpha.
const PICTURE_PIXEL_BYTES: u64 = 96;
/// Per pixel of the background picture.
const BACKGROUND_PIXEL_BYTES: u64 = 8;
/// Per pixel of a picture matted automatically.
const MATTED_PIXEL_BYTES: u64 = 160;
/// Per pixel of a picture split into parts automatically (`--parts auto`), on top of its
/// picture cost.
const PARTS_PIXEL_BYTES: u64 = 200;
/// Per pixel of the canvas.
const CANVAS_PIXEL_BYTES: u64 = 16;

fn pixels(path: &Path) -> Result<u64, InputError> {
    let (w, h) = picture_size(path)?;
    Ok(w as u64 * h as u64)
}

/// The estimated bytes `render A B` needs for two pictures (one character of one layer,
/// on a canvas the size of the larger), `parts` when they are split into parts
/// automatically; reads the pictures' headers.
pub fn estimate_pair(a: &Path, b: &Path, parts: bool) -> Result<u64, InputError> {
    let (sa, sb) = (picture_size(a)?, picture_size(b)?);
    let picture = sa.0 as u64 * sa.1 as u64 + sb.0 as u64 * sb.1 as u64;
    let canvas = sa.0.max(sb.0) as u64 * sa.1.max(sb.1) as u64;
    let per_pixel = PICTURE_PIXEL_BYTES + if parts { PARTS_PIXEL_BYTES } else { 0 };
    Ok(BASE_BYTES + LAYER_BYTES + picture * per_pixel + canvas * CANVAS_PIXEL_BYTES)
}

/// Refuses a pair of pictures whose [`estimate_pair`] exceeds `max_memory` bytes, naming
/// pose A's file; returns the estimate otherwise.
pub fn check_pair_memory(
    a: &Path,
    b: &Path,
    parts: bool,
    max_memory: u64,
) -> Result<u64, InputError> {
    let need = estimate_pair(a, b, parts)?;
    if need > max_memory {
        return Err(InputError::file(
            a,
            format!(
                "these two pictures need about {} MiB of memory, more than --max-memory \
                 allows ({} MiB); raise --max-memory or use smaller pictures",
                need.div_ceil(1 << 20),
                max_memory >> 20
            ),
        ));
    }
    Ok(need)
}

/// The estimated bytes a scene needs to prepare and play at its canvas size; reads the
/// header of every picture (not the pixels).
pub fn estimate(scene: &Scene) -> Result<u64, InputError> {
    let mut bytes = BASE_BYTES + scene.size[0] as u64 * scene.size[1] as u64 * CANVAS_PIXEL_BYTES;
    if let Some(bg) = &scene.background {
        bytes += pixels(bg)? * BACKGROUND_PIXEL_BYTES;
    }
    for actor in &scene.actors {
        let (pictures, layers, matted): (Vec<&Path>, usize, bool) = match &actor.kind {
            ActorKind::Character(c) => {
                // Each step is prepared as a two-pose character of its own: its two poses'
                // pictures (and label images) and its layers, so N steps cost N pairs.
                let pairs = c.cycle.pairs(c.poses.len());
                let mut pictures = Vec::with_capacity(pairs.len() * 4);
                for [from, to] in &pairs {
                    for k in [*from, *to] {
                        pictures.push(c.poses[k].as_path());
                        pictures.extend(c.labels.iter().map(|l| l[k].as_path()));
                    }
                }
                (pictures, c.layers.len() * pairs.len(), c.matte.is_some())
            }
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
    fn a_pose_sequence_costs_one_pair_per_step() {
        let d = testkit::TempDir::new("budget-steps").unwrap();
        let pixels = 12 * 10;
        image::save_buffer(
            d.path().join("a.png"),
            &[255u8; 4 * 120],
            12,
            10,
            image::ColorType::Rgba8,
        )
        .unwrap();
        let scene_of = |poses: usize, cycle: &str| {
            let list = vec!["\"a.png\""; poses].join(", ");
            let text = format!(
                "[scene]\nsize = [50, 50]\n[[actor]]\nname = \"c\"\nposes = [{list}]\n\
                 cycle = \"{cycle}\"\nat = [0, 0]\n"
            );
            super::super::parse(&d.path().join("scene.toml"), &text).unwrap()
        };
        let pair = estimate(&scene_of(2, "pingpong")).unwrap();
        let one_pair = LAYER_BYTES + 2 * pixels * PICTURE_PIXEL_BYTES;
        // Eight poses round: eight steps (the last back to the first); there and back:
        // seven, played both ways.
        let round = estimate(&scene_of(8, "loop")).unwrap();
        assert_eq!(round - pair, 7 * one_pair);
        let there_and_back = estimate(&scene_of(8, "pingpong")).unwrap();
        assert_eq!(there_and_back - pair, 6 * one_pair);
    }

    #[test]
    fn the_estimate_grows_with_actors_and_canvas_and_is_enforced() {
        let d = testkit::TempDir::new("budget").unwrap();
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
