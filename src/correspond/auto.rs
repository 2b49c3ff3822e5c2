use glam::Vec2;

use crate::shape::{Anchor, Component, Contour};

use super::AnchorPair;
use super::align::{AlignOptions, align_closed};
use super::geometry::nearest_on_contours;

/// Automatic correspondences between pose A's anchors and pose B's component, with no
/// skeleton: each of A's pieces is aligned with a piece of B by [`AlignOptions`]' cyclic
/// dynamic programming.
///
/// `anchors` are A's anchors as [`crate::shape::component_anchors`] sampled them (grouped by
/// piece, in contour order). Pieces pair largest with largest; the others go to the unused
/// piece of B whose centroid is nearest (after the largest pieces' offset); a piece left
/// without a partner maps each anchor to the nearest point of B's outline.
///
/// The result is ordered along A and names every anchor at least once. Where B has outline
/// that A lacks, an anchor repeats with successive points of B; where A has outline that B
/// lacks, successive anchors share the point of B where the match resumes.
pub fn auto_correspond(
    anchors: &[Anchor],
    a: &Component,
    b: &Component,
    opts: &AlignOptions,
) -> Vec<AnchorPair> {
    let partners = pair_pieces(&a.contours, &b.contours);
    let mut out = Vec::with_capacity(anchors.len() * 5 / 4);
    let mut start = 0;
    while start < anchors.len() {
        let piece = anchors[start].piece;
        let end = start
            + anchors[start..]
                .iter()
                .take_while(|x| x.piece == piece)
                .count();
        let run = &anchors[start..end];
        match partners.get(piece).copied().flatten() {
            Some(pb) => {
                let contour = &b.contours[pb];
                let walker = contour.arc_walker();
                let step = walker.length() / run.len() as f32;
                let a_pts: Vec<Vec2> = run.iter().map(|x| x.position).collect();
                let b_pts = contour.resample(run.len());
                for m in align_closed(&a_pts, &b_pts, opts) {
                    out.push(AnchorPair {
                        anchor: start + m.a,
                        a: run[m.a].position,
                        b: walker.point_at(m.b * step),
                    });
                }
            }
            None => out.extend(run.iter().enumerate().map(|(k, x)| AnchorPair {
                anchor: start + k,
                a: x.position,
                b: nearest_on_contours(&b.contours, x.position),
            })),
        }
        start = end;
    }
    out
}

/// For each piece of A, the piece of B it is aligned with (`None`: no partner left).
fn pair_pieces(a: &[Contour], b: &[Contour]) -> Vec<Option<usize>> {
    let mut used = vec![false; b.len()];
    let mut out = vec![None; a.len()];
    if a.is_empty() || b.is_empty() {
        return out;
    }
    out[0] = Some(0);
    used[0] = true;
    let shift = b[0].centroid() - a[0].centroid();
    for (pa, slot) in out.iter_mut().enumerate().skip(1) {
        let target = a[pa].centroid() + shift;
        let nearest = (0..b.len()).filter(|&pb| !used[pb]).min_by(|&x, &y| {
            let dx = b[x].centroid().distance_squared(target);
            let dy = b[y].centroid().distance_squared(target);
            dx.total_cmp(&dy)
        });
        if let Some(pb) = nearest {
            used[pb] = true;
            *slot = Some(pb);
        }
    }
    out
}
