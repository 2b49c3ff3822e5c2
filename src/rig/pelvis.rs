//! The pelvis where the legs' colour ends on the way up the spine.
//!
//! The skeleton of a figure forks where its two legs part, which is the crotch when they
//! stand apart but the knees when the thighs overlap (a walker mid-stride, seen from the
//! side). Trousers, shorts or a skirt end at the hips, so the colour tells the hips where
//! the shape does not: from the fork up along the spine, the pelvis is the last point in
//! the legs' colour before the trunk's (ink, the outlines crossed, is passed over). Where
//! the colour does not change near the fork (one colour head to toe) there is no answer,
//! and the shape's estimate stands.

use crate::raster::Pixmap;

use super::ink::is_ink;
use super::trace::Traced;

/// The colour changes within this share of the figure's height above the fork, or the
/// colour says nothing about the pelvis.
const MAX_CLIMB: f32 = 0.45;
/// Two colours differ when a channel (straight, 0-255) differs by more than this.
const COLOUR_STEP: i32 = 48;
/// The trunk's colour holds over at least this share of the figure's height.
const MIN_RUN: f32 = 0.02;

/// The pixel (index into `t`) of `up`, a skeleton path from the legs' fork towards the
/// head, where the legs' colour ends; `None` when it does not end within [`MAX_CLIMB`].
/// The legs' colour is the median along `legs` (the two legs' paths below the fork); the
/// trunk's must hold for [`MIN_RUN`] of the height, so one antialiased pixel is no edge.
pub fn where_legs_end(picture: &Pixmap, t: &Traced, up: &[usize], legs: &[usize]) -> Option<usize> {
    let colour = |i: usize| -> Option<[i32; 3]> {
        let (x, y) = ((i % t.width) as u32, (i / t.width) as u32);
        let px = picture.pixel(x, y);
        if is_ink(&px) || px[3] == 0 {
            return None;
        }
        let a = px[3] as i32;
        Some([0, 1, 2].map(|c| px[c] as i32 * 255 / a))
    };
    let samples: Vec<[i32; 3]> = legs.iter().filter_map(|&i| colour(i)).collect();
    if samples.is_empty() {
        return None;
    }
    let leg_colour = [0, 1, 2].map(|c| {
        let mut v: Vec<i32> = samples.iter().map(|s| s[c]).collect();
        v.sort_unstable();
        v[v.len() / 2]
    });
    let is_leg = |c: [i32; 3]| (0..3).all(|k| (c[k] - leg_colour[k]).abs() <= COLOUR_STEP);
    let height = t.figure_height();
    let mut last = *up.first()?;
    let (mut climbed, mut other_since) = (0.0, None);
    for w in up.windows(2) {
        climbed += t.point(w[0]).distance(t.point(w[1]));
        if climbed > MAX_CLIMB * height {
            return None;
        }
        match colour(w[1]) {
            None => {}
            Some(c) if is_leg(c) => {
                last = w[1];
                other_since = None;
            }
            Some(_) => {
                let since = *other_since.get_or_insert(climbed);
                if climbed - since >= MIN_RUN * height {
                    return Some(last);
                }
            }
        }
    }
    None
}
