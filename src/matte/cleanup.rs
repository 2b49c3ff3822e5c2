//! Tidying a hard cut: small islands away from the subject are dropped.
//!
//! In: a rectangle-local foreground mask. Out: the same mask with every 4-connected
//! foreground piece other than the largest of at most `share` of the foreground's area made
//! background.
//!
//! Why: a graph cut leaves islands the subject never has, a bright star next to a sprite or
//! specks of fur below a cat's chin, each of a pixel or two; they become components of
//! their own and clutter the outline traced from the matte. The subject is one piece.

use super::levelset::flood_labels;

/// Drops foreground pieces (other than the largest) of at most `share` of the foreground's
/// area. `fg` is `w * h`, row-major.
pub fn drop_islands(fg: &mut [bool], w: usize, h: usize, share: f32) {
    let area = fg.iter().filter(|&&f| f).count();
    if area == 0 || share <= 0.0 {
        return;
    }
    let labels = flood_labels(w, h, |a, b| fg[a] == fg[b]);
    let n = labels.iter().max().map_or(0, |&m| m as usize + 1);
    let mut size = vec![0usize; n];
    let mut piece_fg = vec![false; n];
    for (&l, &f) in labels.iter().zip(fg.iter()) {
        size[l as usize] += 1;
        piece_fg[l as usize] = f;
    }
    let Some(largest) = (0..n).filter(|&l| piece_fg[l]).max_by_key(|&l| size[l]) else {
        return;
    };
    let limit = share * area as f32;
    let drop: Vec<bool> = (0..n)
        .map(|l| piece_fg[l] && l != largest && size[l] as f32 <= limit)
        .collect();
    for (f, &l) in fg.iter_mut().zip(&labels) {
        if drop[l as usize] {
            *f = false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 20 x 20 picture: a 12 x 12 ring (with a 4 x 4 hole), a 2-pixel island and a
    /// 6-pixel one.
    fn ring_and_islands() -> Vec<bool> {
        let (w, h) = (20, 20);
        (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                let ring = (4..16).contains(&x) && (4..16).contains(&y);
                let hole = (8..12).contains(&x) && (8..12).contains(&y);
                let small = y == 1 && (1..3).contains(&x);
                let larger = y == 18 && (10..16).contains(&x);
                (ring && !hole) || small || larger
            })
            .collect()
    }

    #[test]
    fn drops_islands_under_the_share_and_keeps_the_rest() {
        let mut fg = ring_and_islands();
        // 136 px of foreground: the 2-pixel island is under 0.02 of it, the 6-pixel one not.
        drop_islands(&mut fg, 20, 20, 0.02);
        assert!(!fg[20 + 1] && !fg[20 + 2], "small island dropped");
        assert!(fg[18 * 20 + 12], "larger island kept");
        assert!(!fg[10 * 20 + 10], "the ring's hole stays a hole");
        assert_eq!(fg.iter().filter(|&&f| f).count(), 134);
    }

    #[test]
    fn the_largest_piece_stays_whatever_the_share() {
        let mut fg = ring_and_islands();
        drop_islands(&mut fg, 20, 20, 1.0);
        assert_eq!(fg.iter().filter(|&&f| f).count(), 128, "the ring alone");
    }
}
