use glam::Vec2;

use crate::shape::{Anchor, Component, Contour};

use super::AnchorPair;
use super::align::{AlignOptions, align_closed};
use super::excess::{MOST_MATCHES_PER_SAMPLE, collapse_excess};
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
/// lacks, successive anchors share the point of B where the match resumes. A piece with
/// more than [`MAX_ALIGN_SAMPLES`] anchors is aligned on that many samples and each anchor
/// carried along by arc length (exactly one pair per anchor then), so cost stays bounded.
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
            Some(pb) if run.len() <= MAX_ALIGN_SAMPLES => {
                let contour = &b.contours[pb];
                let walker = contour.arc_walker();
                let a_pts: Vec<Vec2> = run.iter().map(|x| x.position).collect();
                let (path, count) = align_at_one_spacing(&a_pts, &a.contours[piece], contour, opts);
                let step = walker.length() / count as f32;
                for m in path {
                    out.push(AnchorPair {
                        anchor: start + m.a,
                        a: run[m.a].position,
                        b: walker.point_at(m.b * step),
                    });
                }
            }
            Some(pb) => out.extend(align_subsampled(
                run,
                start,
                &a.contours[piece],
                &b.contours[pb],
                opts,
            )),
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

/// The most samples per piece the alignment works on: its time and memory grow with the
/// square of the count (400 samples: 160 k cells, a few milliseconds per start offset).
pub const MAX_ALIGN_SAMPLES: usize = 400;

/// Aligns a densely anchored piece on [`MAX_ALIGN_SAMPLES`] uniform samples of each outline
/// and carries every anchor along by its arc length: one pair per anchor.
fn align_subsampled(
    run: &[Anchor],
    start: usize,
    a: &Contour,
    b: &Contour,
    opts: &AlignOptions,
) -> Vec<AnchorPair> {
    let m = MAX_ALIGN_SAMPLES;
    let (a_step, b_walker) = (a.perimeter() / m as f32, b.arc_walker());
    let (path, mb) = align_at_one_spacing(&a.resample(m), a, b, opts);
    let b_step = b_walker.length() / mb as f32;
    // B's position (in samples, unwrapped so it only grows) matched to each sample of A.
    let mut sum = vec![0.0f32; m];
    let mut count = vec![0u32; m];
    let mut last: Option<f32> = None;
    for hit in path {
        let mut pos = hit.b;
        if let Some(prev) = last {
            pos += ((prev - pos) / mb as f32).round().max(0.0) * mb as f32;
        }
        last = Some(pos);
        sum[hit.a] += pos;
        count[hit.a] += 1;
    }
    let at: Vec<f32> = sum
        .iter()
        .zip(&count)
        .map(|(s, &c)| s / c.max(1) as f32)
        .collect();
    run.iter()
        .enumerate()
        .map(|(k, anchor)| {
            let x = anchor.arc / a_step;
            let i = (x.floor() as usize).min(m - 1);
            let next = if i + 1 < m {
                at[i + 1]
            } else {
                at[0] + mb as f32
            };
            let pos = at[i] + (x - i as f32).clamp(0.0, 1.0) * (next - at[i]);
            AnchorPair {
                anchor: start + k,
                a: anchor.position,
                b: b_walker.point_at(pos * b_step),
            }
        })
        .collect()
}

/// Aligns A's samples `a` (on outline `a_outline`) with B's outline resampled at A's
/// spacing once the two poses' difference in size is removed (the square root of their
/// areas' ratio: extra outline in one pose, a bar it alone has, is not a change of size).
/// Where one outline is [`EXTRA_OUTLINE`] times the other's or more after that, one pose
/// has a long stretch the other lacks: turning angles are compared over equal arc lengths
/// and stretches only B has are collapsed ([`collapse_excess`]), so A's outline is not
/// dragged along them. Returns the matches and how many samples of B they index.
fn align_at_one_spacing(
    a: &[Vec2],
    a_outline: &Contour,
    b: &Contour,
    opts: &AlignOptions,
) -> (Vec<super::align::AlignedPoint>, usize) {
    let size = (a_outline.area() / b.area()).sqrt();
    let ratio = b.perimeter() * size / a_outline.perimeter();
    let ratio = if ratio.is_finite() && ratio > 0.0 {
        ratio
    } else {
        1.0
    };
    let count = ((a.len() as f32 * ratio).round() as usize).clamp(3, 2 * MAX_ALIGN_SAMPLES);
    let extra = ratio >= EXTRA_OUTLINE || ratio * EXTRA_OUTLINE <= 1.0;
    let path = align_closed(a, &b.resample(count), opts, extra);
    if extra {
        (collapse_excess(&path, MOST_MATCHES_PER_SAMPLE), count)
    } else {
        (path, count)
    }
}

/// How much longer (size removed) one pose's outline must be than the other's for the
/// difference to be outline only that pose has rather than a limb drawn another way. The
/// shared walk cycles' pairs (i, i+2) reach 1.38 (legs apart against legs together), the
/// B-only bar of `tests/phase_continuity.rs` 1.53; within the cycles' range the plain
/// alignment scores higher (leave-one-sequence-out, in the commit that set this).
const EXTRA_OUTLINE: f32 = 1.45;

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
