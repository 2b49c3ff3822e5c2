//! Neighbours of a pixel by its row-major index, for the region growing and flood fills
//! that mattes, inpainting and automatic parts do on pixel grids.

/// The indices of pixel `i`'s left, right, upper and lower neighbours that lie inside a
/// `width` x `height` grid.
pub fn neighbours4(i: usize, width: usize, height: usize) -> impl Iterator<Item = usize> {
    let (x, y) = (i % width, i / width);
    [
        (x > 0).then(|| i - 1),
        (x + 1 < width).then(|| i + 1),
        (y > 0).then(|| i - width),
        (y + 1 < height).then(|| i + width),
    ]
    .into_iter()
    .flatten()
}

#[cfg(test)]
mod tests {
    use super::neighbours4;

    #[test]
    fn corners_have_two_neighbours_and_inner_pixels_four() {
        let mut corner: Vec<usize> = neighbours4(0, 3, 2).collect();
        corner.sort();
        assert_eq!(corner, vec![1, 3]);
        let mut inner: Vec<usize> = neighbours4(4, 3, 3).collect();
        inner.sort();
        assert_eq!(inner, vec![1, 3, 5, 7]);
    }
}
