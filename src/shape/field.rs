//! A pose's silhouette as a signed distance field, for in-betweens that morph one shape
//! into the other instead of cross-dissolving two.
//!
//! Where the two warped poses of a layer disagree (a limb that moved further than the
//! correspondence says), a weighted mix of their pixels shows both, each half transparent:
//! a double exposure. Mixing their signed distances instead and drawing where the mix is
//! negative gives one shape between the two, opaque inside and antialiased at its edge
//! (the classic distance-field shape interpolation). The field is a texture like the
//! pose's own, so the warp moves it with the same grid: each texel holds the pose's
//! straight colour (spread outward from the silhouette, so a mixed shape that reaches past
//! one pose's outline still finds that pose's colour nearby) and the signed distance to
//! the outline; the warp stage codes the distance into the texel's fourth byte.

use std::collections::VecDeque;

use crate::raster::Pixmap;

use super::matte::distance_field;

/// A pose's signed distance field and spread colours, one value per pixel (row-major).
#[derive(Clone, Debug, PartialEq)]
pub struct ShapeField {
    /// Width in pixels (the picture's).
    pub width: u32,
    /// Height in pixels (the picture's).
    pub height: u32,
    /// Signed distance from each pixel centre to the alpha >= 128 outline, in pixels,
    /// positive outside.
    pub distance: Vec<f32>,
    /// Straight RGB of each pixel (spread outward where the picture has no alpha).
    pub colour: Vec<[u8; 3]>,
}

/// The shape field of `picture` (premultiplied).
///
/// Distances are exact Euclidean between pixel centres away from the outline; pixels of
/// the antialiased fringe (0 < alpha < 255) take their sub-pixel distance from alpha, as
/// their coverage says how far the outline passes from their centre. Colours outside the
/// silhouette come from the nearest pixel inside (breadth first), so a morph that reaches
/// beyond this pose's outline blends with this pose's colour there.
pub fn shape_field(picture: &Pixmap) -> ShapeField {
    let (w, h) = (picture.width() as usize, picture.height() as usize);
    let data = picture.data();
    let alpha = |i: usize| data[i * 4 + 3];
    let (mut inside, mut outside) = (Vec::new(), Vec::new());
    for i in 0..w * h {
        let seed = ((i % w) as u32, (i / w) as u32);
        if alpha(i) >= 128 {
            inside.push(seed);
        } else {
            outside.push(seed);
        }
    }
    let to_inside = distance_field(&inside, w as u32, h as u32);
    let to_outside = distance_field(&outside, w as u32, h as u32);
    let distance = (0..w * h)
        .map(|i| match alpha(i) {
            a @ 1..=254 => (127.5 - a as f32) / 255.0,
            a if a >= 128 => 0.5 - to_outside[i] as f32,
            _ => to_inside[i] as f32 - 0.5,
        })
        .collect();
    ShapeField {
        width: w as u32,
        height: h as u32,
        distance,
        colour: spread_colours(picture),
    }
}

/// Straight RGB of every pixel: its own inside the silhouette (alpha >= 128, where
/// un-premultiplying is exact to a level), else that of the nearest pixel inside
/// (4-connected breadth-first order), black in a picture with no silhouette.
fn spread_colours(picture: &Pixmap) -> Vec<[u8; 3]> {
    let (w, h) = (picture.width() as usize, picture.height() as usize);
    let data = picture.data();
    let mut colours = vec![[0u8; 3]; w * h];
    let mut known = vec![false; w * h];
    let mut queue = VecDeque::new();
    for (i, px) in data.chunks_exact(4).enumerate() {
        let a = px[3] as u32;
        if a >= 128 {
            let un = |c: u8| ((c as u32 * 255 + a / 2) / a).min(255) as u8;
            colours[i] = [un(px[0]), un(px[1]), un(px[2])];
            known[i] = true;
            queue.push_back(i);
        }
    }
    while let Some(i) = queue.pop_front() {
        let (x, y) = (i % w, i / w);
        let neighbours = [
            (x > 0).then(|| i - 1),
            (x + 1 < w).then(|| i + 1),
            (y > 0).then(|| i - w),
            (y + 1 < h).then(|| i + w),
        ];
        for j in neighbours.into_iter().flatten() {
            if !known[j] {
                known[j] = true;
                colours[j] = colours[i];
                queue.push_back(j);
            }
        }
    }
    colours
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `size` x `size` picture with an opaque disc of radius `r` at its centre, its edge
    /// antialiased by coverage.
    fn disc(size: u32, r: f32, rgb: [u8; 3]) -> Pixmap {
        let c = size as f32 / 2.0;
        let mut data = Vec::new();
        for y in 0..size {
            for x in 0..size {
                let d = (x as f32 + 0.5 - c).hypot(y as f32 + 0.5 - c) - r;
                let a = ((0.5 - d).clamp(0.0, 1.0) * 255.0).round() as u8;
                data.extend_from_slice(&[rgb[0], rgb[1], rgb[2], a]);
            }
        }
        Pixmap::from_straight(size, size, data).unwrap()
    }

    #[test]
    fn a_disc_field_is_its_signed_distance() {
        let (size, r) = (48, 10.0);
        let field = shape_field(&disc(size, r, [200, 40, 10]));
        let c = size as f32 / 2.0;
        for y in 0..size as usize {
            for x in 0..size as usize {
                let want = (x as f32 + 0.5 - c).hypot(y as f32 + 0.5 - c) - r;
                let got = field.distance[y * size as usize + x];
                assert!((got - want).abs() < 0.75, "({x}, {y}): {got} vs {want}");
            }
        }
    }

    #[test]
    fn colours_spread_out_from_the_silhouette() {
        let field = shape_field(&disc(32, 6.0, [200, 40, 10]));
        for c in &field.colour {
            assert!(c[0].abs_diff(200) <= 2 && c[1].abs_diff(40) <= 2 && c[2].abs_diff(10) <= 2);
        }
    }
}
