//! Pixels bound to bones.
//!
//! Each bone is a capsule: its segment and a radius (the drawing's half-width along it).
//! Given the bones' painter's order (today the rig's layout order: far limbs, trunk, head,
//! near limbs; occlusion votes order only `--parts auto`'s layers, in `parts::depth`), a
//! pixel is bound to the front-most bone whose capsule holds it (so one-colour limbs split
//! where the near limb covers the far one), or, inside none, to the bone whose capsule is
//! nearest.

use glam::Vec2;

use crate::raster::Pixmap;

use super::trace::segment_distance;

/// One bone as the binding sees it in one pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capsule {
    /// Parent joint.
    pub from: Vec2,
    /// Child joint.
    pub to: Vec2,
    /// Half-width.
    pub radius: f32,
}

/// Distances from every pixel of `picture` to every capsule's segment:
/// `out[bone * pixels + pixel]`.
pub fn distances(picture: &Pixmap, capsules: &[Capsule]) -> Vec<f32> {
    let w = picture.width() as usize;
    let n = w * picture.height() as usize;
    let mut out = vec![f32::INFINITY; capsules.len() * n];
    for (b, c) in capsules.iter().enumerate() {
        for (i, px) in picture.data().chunks_exact(4).enumerate() {
            if px[3] > 0 {
                let p = Vec2::new((i % w) as f32, (i / w) as f32);
                out[b * n + i] = segment_distance(p, c.from, c.to);
            }
        }
    }
    out
}

/// The bone of every pixel with any coverage (`usize::MAX` for fully transparent ones;
/// a faint antialiased rim left unbound would go to the back layer and travel with the
/// back-most bone, a ghost outline of the whole figure): the front-most
/// bone (latest in `order`, back to front) whose capsule holds it, else the bone whose
/// capsule surface is nearest.
pub fn bind(picture: &Pixmap, capsules: &[Capsule], dist: &[f32], order: &[usize]) -> Vec<usize> {
    let n = (picture.width() * picture.height()) as usize;
    picture
        .data()
        .chunks_exact(4)
        .enumerate()
        .map(|(i, px)| {
            if px[3] == 0 {
                return usize::MAX;
            }
            let inside = order
                .iter()
                .rev()
                .copied()
                .find(|&b| dist[b * n + i] <= capsules[b].radius);
            inside.unwrap_or_else(|| {
                (0..capsules.len())
                    .min_by(|&x, &y| {
                        let dx = dist[x * n + i] - capsules[x].radius;
                        let dy = dist[y * n + i] - capsules[y].radius;
                        dx.total_cmp(&dy)
                    })
                    .unwrap_or(0)
            })
        })
        .collect()
}
