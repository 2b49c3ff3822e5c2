//! Morphological skeletons by Zhang-Suen thinning.
//!
//! In: a binary mask (one moving component). Out: its one-pixel-wide, 8-connected skeleton,
//! which keeps the component's topology and runs along its middle: the bones a predefined
//! skeleton template is aligned to.

/// Thins `mask` (`w x h`, row-major) to its skeleton by Zhang and Suen's two-subiteration
/// parallel thinning, repeated until nothing changes.
pub fn thin(mask: &[bool], w: usize, h: usize) -> Vec<bool> {
    let mut img = mask.to_vec();
    let mut remove = Vec::new();
    loop {
        let mut changed = false;
        for pass in 0..2 {
            remove.clear();
            for y in 0..h {
                for x in 0..w {
                    if img[y * w + x] && deletable(&img, w, h, x, y, pass) {
                        remove.push(y * w + x);
                    }
                }
            }
            for &i in &remove {
                img[i] = false;
            }
            changed |= !remove.is_empty();
        }
        if !changed {
            return img;
        }
    }
}

/// Zhang-Suen's deletion test with neighbours P2..P9 clockwise from north.
fn deletable(img: &[bool], w: usize, h: usize, x: usize, y: usize, pass: usize) -> bool {
    let at = |dx: isize, dy: isize| -> bool {
        let (nx, ny) = (x as isize + dx, y as isize + dy);
        nx >= 0
            && ny >= 0
            && (nx as usize) < w
            && (ny as usize) < h
            && img[ny as usize * w + nx as usize]
    };
    let p = [
        at(0, -1),
        at(1, -1),
        at(1, 0),
        at(1, 1),
        at(0, 1),
        at(-1, 1),
        at(-1, 0),
        at(-1, -1),
    ];
    let neighbours = p.iter().filter(|&&b| b).count();
    if !(2..=6).contains(&neighbours) {
        return false;
    }
    let transitions = (0..8).filter(|&i| !p[i] && p[(i + 1) % 8]).count();
    if transitions != 1 {
        return false;
    }
    let (p2, p4, p6, p8) = (p[0], p[2], p[4], p[6]);
    // First pass: P2 P4 P6 = 0 and P4 P6 P8 = 0; second: P2 P4 P8 = 0 and P2 P6 P8 = 0.
    if pass == 0 {
        !(p4 && p6 && (p2 || p8))
    } else {
        !(p2 && p8 && (p4 || p6))
    }
}

/// Skeleton pixels with exactly one skeleton neighbour: the tips of limbs.
pub fn endpoints(skeleton: &[bool], w: usize, h: usize) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for y in 0..h {
        for x in 0..w {
            if !skeleton[y * w + x] {
                continue;
            }
            let mut n = 0;
            for dy in -1isize..=1 {
                for dx in -1isize..=1 {
                    let (nx, ny) = (x as isize + dx, y as isize + dy);
                    if (dx, dy) != (0, 0)
                        && nx >= 0
                        && ny >= 0
                        && (nx as usize) < w
                        && (ny as usize) < h
                        && skeleton[ny as usize * w + nx as usize]
                    {
                        n += 1;
                    }
                }
            }
            if n == 1 {
                out.push((x, y));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_thick_bar_thins_to_its_midline() {
        let (w, h) = (30, 11);
        let mask: Vec<bool> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                (3..27).contains(&x) && (3..8).contains(&y)
            })
            .collect();
        let sk = thin(&mask, w, h);
        let pixels: Vec<(usize, usize)> = (0..w * h)
            .filter(|&i| sk[i])
            .map(|i| (i % w, i / w))
            .collect();
        // One pixel wide along the middle row, nearly as long as the bar.
        assert!(
            pixels.iter().all(|&(_, y)| (4..=6).contains(&y)),
            "{pixels:?}"
        );
        let xs: Vec<usize> = pixels.iter().map(|p| p.0).collect();
        let span = xs.iter().max().unwrap() - xs.iter().min().unwrap();
        assert!(span >= 16, "span {span}");
        for x in 6..24 {
            assert_eq!(pixels.iter().filter(|p| p.0 == x).count(), 1, "column {x}");
        }
        assert_eq!(endpoints(&sk, w, h).len(), 2);
    }

    #[test]
    fn a_plus_keeps_four_arms() {
        let (w, h) = (31, 31);
        let mask: Vec<bool> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                ((13..18).contains(&x) && (2..29).contains(&y))
                    || ((13..18).contains(&y) && (2..29).contains(&x))
            })
            .collect();
        let sk = thin(&mask, w, h);
        assert_eq!(endpoints(&sk, w, h).len(), 4);
    }
}
