//! How much of a cycle each step of a key-pose sequence takes: in proportion to how much
//! of the picture changes from its first pose to its second, so the in-between moves at an
//! even pace and no step rushes. A walk's drawings are not evenly far apart (the shared
//! toon walks' first step changes half as much again as their others), and an even share
//! of time per step makes its frame-to-frame change jump by as much at the step's ends.

use std::sync::Arc;

use glam::Vec2;

use crate::raster::Pixmap;

/// The least share of the mean step a step's change counts as, so two equal poses in a row
/// still take a moment, not none.
const MIN_STEP_SHARE: f64 = 0.1;

/// The sum of absolute differences of the premultiplied channels of `a` and `b`, each
/// placed with its origin at `at_a` / `at_b` (whole pixels) in one frame, over the union of
/// both rectangles (where only one reaches, the other counts as transparent).
pub fn pose_change(a: &Pixmap, at_a: Vec2, b: &Pixmap, at_b: Vec2) -> f64 {
    let rect = |p: &Pixmap, at: Vec2| {
        let (x, y) = (at.x as i64, at.y as i64);
        [x, y, x + p.width() as i64, y + p.height() as i64]
    };
    let (ra, rb) = (rect(a, at_a), rect(b, at_b));
    let texel = |p: &Pixmap, r: [i64; 4], x: i64, y: i64| -> [u8; 4] {
        if x < r[0] || y < r[1] || x >= r[2] || y >= r[3] {
            return [0; 4];
        }
        p.pixel((x - r[0]) as u32, (y - r[1]) as u32)
    };
    let mut sum = 0u64;
    for y in ra[1].min(rb[1])..ra[3].max(rb[3]) {
        for x in ra[0].min(rb[0])..ra[2].max(rb[2]) {
            let (pa, pb) = (texel(a, ra, x, y), texel(b, rb, x, y));
            sum += pa
                .iter()
                .zip(&pb)
                .map(|(u, v)| u.abs_diff(*v) as u64)
                .sum::<u64>();
        }
    }
    sum as f64
}

/// Where each step starts and the last one ends, as shares of the sequence (0, ..., 1),
/// from each step's change: step k takes `changes[k]` of the whole (at least
/// [`MIN_STEP_SHARE`] of the mean step). Equal changes give an even pace.
pub fn step_pace(changes: &[f64]) -> Arc<[f64]> {
    let mean = changes.iter().sum::<f64>() / changes.len().max(1) as f64;
    let floor = (mean * MIN_STEP_SHARE).max(f64::MIN_POSITIVE);
    let weights: Vec<f64> = changes.iter().map(|c| c.max(floor)).collect();
    let total: f64 = weights.iter().sum();
    let mut at = 0.0;
    let mut out = Vec::with_capacity(changes.len() + 1);
    out.push(0.0);
    for w in &weights {
        at += w / total;
        out.push(at);
    }
    if let Some(last) = out.last_mut() {
        *last = 1.0;
    }
    out.into()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(size: u32, at: [u32; 2], side: u32) -> Pixmap {
        let mut p = Pixmap::new(size, size);
        p.fill_rect([at[0], at[1], at[0] + side, at[1] + side], [255; 4]);
        p
    }

    #[test]
    fn the_change_counts_what_moved_in_one_frame() {
        let a = square(10, [2, 2], 3);
        assert_eq!(pose_change(&a, Vec2::ZERO, &a, Vec2::ZERO), 0.0);
        // Moved by one column: one column of 3 pixels appears and one goes, 4 channels.
        let moved = square(10, [3, 2], 3);
        assert_eq!(
            pose_change(&a, Vec2::ZERO, &moved, Vec2::ZERO),
            6.0 * 4.0 * 255.0
        );
        // The same picture placed one column over is the same change.
        assert_eq!(
            pose_change(&a, Vec2::ZERO, &a, Vec2::new(1.0, 0.0)),
            6.0 * 4.0 * 255.0
        );
    }

    #[test]
    fn steps_take_time_in_proportion_to_their_change() {
        assert_eq!(&*step_pace(&[1.0, 1.0, 2.0]), &[0.0, 0.25, 0.5, 1.0]);
        let still = step_pace(&[0.0, 10.0]);
        assert!(still[1] > 0.0 && still[1] < 0.1, "{still:?}");
        assert_eq!(&*step_pace(&[0.0, 0.0]), &[0.0, 0.5, 1.0]);
    }
}
