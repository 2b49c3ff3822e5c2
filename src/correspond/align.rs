use glam::Vec2;

use super::descriptor::{TURNING_SCALES, Turning, turning_angles};
use super::similarity::{best_cyclic_rotation, centre_and_radius};

/// Tuning of the automatic contour alignment. Costs are per matched point, in units where
/// a contour's RMS radius about its centroid is 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlignOptions {
    /// Weight of the squared distance between matched points once the global similarity is
    /// removed: keeps parts that did not move matched in place.
    pub position_weight: f32,
    /// Weight of the squared difference of turning angles (mean over the scales): matches a
    /// toe with a toe and a knee with a knee even when the limb has moved.
    pub shape_weight: f32,
    /// Extra cost of letting one point of either contour stay while the other advances: a
    /// part that grew or shrank. Zero makes the warping path too free.
    pub stretch_penalty: f32,
    /// The most a point may cost: beyond it the point is left out of the matching (a part
    /// that appears or disappears between the poses, a leg hidden behind the other) and
    /// collapses onto where the matched outline resumes.
    pub skip_cost: f32,
    /// Whether the global similarity may include a rotation (poses of a character usually
    /// stand upright; a falling one does not).
    pub allow_rotation: bool,
}

/// Tuned on real drawn walk cycles (`tests/correspond_quality.rs`): a light position term
/// (limbs move a good part of the body's radius between key poses), shape as important as
/// position, a skip as dear as a badly placed point, and no rotation (characters stay
/// upright; a free rotation turns a stride into a tilt of the whole body). The stretch
/// penalty, 0.1 since outlines are sampled at one spacing, was chosen by leave-one-
/// sequence-out over 0.02, 0.05, 0.1 and 0.2 on the five shared cycles (`tools/
/// drawn_cycles.py`): four folds pick 0.1, the robot's ties 0.1 and 0.2.
impl Default for AlignOptions {
    fn default() -> Self {
        AlignOptions {
            position_weight: 1.0,
            shape_weight: 1.0,
            stretch_penalty: 0.1,
            skip_cost: 1.0,
            allow_rotation: false,
        }
    }
}

/// One point of a cyclic alignment: A's sample `a` matches B at fractional sample `b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct AlignedPoint {
    pub a: usize,
    pub b: f32,
}

const DIAGONAL: u8 = 0;
const A_ADVANCES: u8 = 1;
const B_ADVANCES: u8 = 2;

/// Cyclic dynamic-programming alignment of two closed contours sampled at uniform arc
/// length with the same spacing (so a longer outline has more samples), both clockwise.
///
/// The global similarity (translation, scale, rotation and the cyclic offset) is removed
/// first by Procrustes over every offset, then refitted twice to the best-matching share of
/// the previous alignment's matches (trimmed least squares), so a swinging limb does not
/// pull the body out of register. The cost of matching point i with point j is the weighted
/// squared distance after alignment plus the squared turning-angle difference.
/// The warping path is monotone and wraps around once: A's point 0 is matched to every
/// candidate start on B (coarse to fine) and the cheapest closed path wins. Steps where one
/// side stays pay [`AlignOptions::stretch_penalty`]; no step pays more than
/// [`AlignOptions::skip_cost`]. Matches come back ordered along A, every A sample at least
/// once; diagonal matches are refined to a fraction of a sample.
///
/// Sampling both outlines at one spacing matters where one pose has outline the other lacks
/// (a bar only B has): with one count for both, B's shared outline would be sampled more
/// sparsely than A's and every match along it slide toward the extra outline.
///
/// Turning angles are measured over each outline's own share of its perimeter, unless
/// `same_windows`: then over the same arc length on both (A's shares), which is what
/// compares corners when one pose has a long stretch of outline the other lacks.
pub(crate) fn align_closed(
    a: &[Vec2],
    b: &[Vec2],
    opts: &AlignOptions,
    same_windows: bool,
) -> Vec<AlignedPoint> {
    let (n, m) = (a.len(), b.len());
    if n < 3 || m < 3 {
        let last = m.saturating_sub(1) as f32;
        return (0..n)
            .map(|i| AlignedPoint {
                a: i,
                b: (i as f32).min(last),
            })
            .collect();
    }
    let (ta, tb) = (
        turning_angles(a, n),
        turning_angles(b, if same_windows { n } else { m }),
    );
    let mut dp = Dp::new(n, m);
    let mut similarity = Similarity::initial(a, b, opts.allow_rotation);
    let mut path = Vec::new();
    for round in 0..=REFITS {
        let cost = CostMatrix::new(a, b, &ta, &tb, &similarity, opts);
        let start = best_start(&mut dp, &cost);
        path = dp.path(&cost, start);
        if round < REFITS {
            similarity = Similarity::fit_trimmed(a, b, &path, &similarity, opts.allow_rotation);
        }
    }
    path
}

/// How often the similarity is refitted to the matches of the previous alignment.
const REFITS: usize = 2;

/// The share of matches, best first, a refit of the similarity trusts: the rest are limbs
/// that moved, which must not drag the body's alignment along.
const TRUSTED_SHARE: f32 = 0.6;

/// The cheapest start on B for A's point 0, coarse to fine; leaves its path in `dp`.
fn best_start(dp: &mut Dp, cost: &CostMatrix) -> usize {
    let n = cost.m;
    let coarse = (n / 48).max(1);
    let mut ranked: Vec<(f32, usize)> = (0..n)
        .step_by(coarse)
        .map(|j0| (dp.run(cost, j0), j0))
        .collect();
    ranked.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut best = ranked[0];
    for &(_, centre) in ranked.iter().take(3) {
        for d in 1..coarse {
            for j0 in [(centre + d) % n, (centre + n - d) % n] {
                let total = dp.run(cost, j0);
                if total < best.0 {
                    best = (total, j0);
                }
            }
        }
    }
    dp.run(cost, best.1);
    best.1
}

/// The similarity that carries B's points into A's frame: `to + scale * R(angle) (p - from)`.
#[derive(Clone, Copy, Debug)]
struct Similarity {
    from: Vec2,
    to: Vec2,
    scale: f32,
    angle: f32,
}

impl Similarity {
    fn apply(&self, p: Vec2) -> Vec2 {
        self.to + self.scale * Vec2::from_angle(self.angle).rotate(p - self.from)
    }

    /// Centroids, RMS radii and the best rotation over every cyclic offset (Procrustes
    /// without correspondences).
    fn initial(a: &[Vec2], b: &[Vec2], allow_rotation: bool) -> Self {
        let (ca, ra) = centre_and_radius(a);
        let (cb, rb) = centre_and_radius(b);
        let scale = if ra > 0.0 && rb > 0.0 { ra / rb } else { 1.0 };
        let an: Vec<Vec2> = a.iter().map(|p| *p - ca).collect();
        // The offset search pairs A's sample i with B's at i + k: B at A's count.
        let (n, m) = (a.len(), b.len());
        let bn: Vec<Vec2> = (0..n).map(|i| (b[i * m / n] - cb) * scale).collect();
        let (_, angle) = best_cyclic_rotation(&an, &bn, allow_rotation);
        Similarity {
            from: cb,
            to: ca,
            scale,
            angle,
        }
    }

    /// Least-squares similarity over the best-matching [`TRUSTED_SHARE`] of an alignment's
    /// matches (residuals measured with the current similarity).
    fn fit_trimmed(
        a: &[Vec2],
        b: &[Vec2],
        path: &[AlignedPoint],
        current: &Similarity,
        allow_rotation: bool,
    ) -> Self {
        let n = b.len();
        let at_b = |f: f32| {
            let j = f.floor() as usize % n;
            b[j].lerp(b[(j + 1) % n], f - f.floor())
        };
        let mut pairs: Vec<(f32, Vec2, Vec2)> = path
            .iter()
            .map(|m| {
                let (p, q) = (a[m.a], at_b(m.b));
                (p.distance_squared(current.apply(q)), p, q)
            })
            .collect();
        pairs.sort_by(|x, y| x.0.total_cmp(&y.0));
        pairs.truncate(((pairs.len() as f32 * TRUSTED_SHARE) as usize).max(3));
        let k = pairs.len() as f32;
        let ca = pairs.iter().map(|x| x.1).sum::<Vec2>() / k;
        let cb = pairs.iter().map(|x| x.2).sum::<Vec2>() / k;
        let (mut dot, mut cross, mut norm) = (0.0f32, 0.0f32, 0.0f32);
        for &(_, p, q) in &pairs {
            let (p, q) = (p - ca, q - cb);
            dot += p.dot(q);
            cross += q.perp_dot(p);
            norm += q.length_squared();
        }
        let angle = if allow_rotation {
            cross.atan2(dot)
        } else {
            0.0
        };
        let along = dot * angle.cos() + cross * angle.sin();
        let scale = if norm > 0.0 && along > 0.0 {
            along / norm
        } else {
            current.scale
        };
        Similarity {
            from: cb,
            to: ca,
            scale,
            angle,
        }
    }
}

/// Matching costs of every pair (i, j), row-major, and both contours in the aligned frame.
struct CostMatrix {
    /// B's sample count (A's is `cost.len() / m`).
    m: usize,
    cost: Vec<f32>,
    a: Vec<Vec2>,
    b: Vec<Vec2>,
    stretch: f32,
    skip: f32,
}

impl CostMatrix {
    /// Costs with B carried into A's frame by `similarity`, positions in units of A's RMS
    /// radius.
    fn new(
        a: &[Vec2],
        b: &[Vec2],
        ta: &[Turning],
        tb: &[Turning],
        similarity: &Similarity,
        opts: &AlignOptions,
    ) -> Self {
        let (n, m) = (a.len(), b.len());
        let (ca, ra) = centre_and_radius(a);
        let ra = if ra > 0.0 { ra } else { 1.0 };
        let an: Vec<Vec2> = a.iter().map(|p| (*p - ca) / ra).collect();
        let bn: Vec<Vec2> = b.iter().map(|p| (similarity.apply(*p) - ca) / ra).collect();
        let scales = TURNING_SCALES.len() as f32;
        let mut cost = Vec::with_capacity(n * m);
        for i in 0..n {
            for j in 0..m {
                let shape: f32 = ta[i]
                    .iter()
                    .zip(&tb[j])
                    .map(|(x, y)| (x - y) * (x - y))
                    .sum::<f32>()
                    / scales;
                cost.push(
                    opts.position_weight * an[i].distance_squared(bn[j])
                        + opts.shape_weight * shape,
                );
            }
        }
        CostMatrix {
            m,
            cost,
            a: an,
            b: bn,
            stretch: opts.stretch_penalty,
            skip: opts.skip_cost,
        }
    }

    fn at(&self, i: usize, j: usize) -> f32 {
        self.cost[i * self.m + j % self.m]
    }

    /// Fractional offset in (-0.5, 0.5) from B's sample j toward the point of B's polyline
    /// nearest to A's point i, in the aligned frame: sub-sample accuracy for diagonal runs.
    fn refine(&self, i: usize, j: usize) -> f32 {
        let n = self.m;
        let (p, here) = (self.a[i], self.b[j % n]);
        let mut best = (p.distance_squared(here), 0.0f32);
        for (next, sign) in [
            (self.b[(j + 1) % n], 1.0f32),
            (self.b[(j + n - 1) % n], -1.0),
        ] {
            let d = next - here;
            let len2 = d.length_squared();
            if len2 > 0.0 {
                let t = ((p - here).dot(d) / len2).clamp(0.0, 0.5);
                let dist = p.distance_squared(here + t * d);
                if dist < best.0 {
                    best = (dist, sign * t);
                }
            }
        }
        best.1
    }
}

/// Dynamic-programming tables (A's count by B's), reused across start offsets.
struct Dp {
    n: usize,
    m: usize,
    total: Vec<f32>,
    step: Vec<u8>,
}

impl Dp {
    fn new(n: usize, m: usize) -> Self {
        Dp {
            n,
            m,
            total: vec![0.0; n * m],
            step: vec![0; n * m],
        }
    }

    /// Cheapest monotone path from (0, j0) to (n-1, j0+m-1) (B indices unrolled); returns
    /// its total cost and leaves the steps for [`Dp::path`].
    fn run(&mut self, cost: &CostMatrix, j0: usize) -> f32 {
        let (n, m) = (self.n, self.m);
        let capped = |c: f32| (c + cost.stretch).min(cost.skip);
        for i in 0..n {
            for jj in 0..m {
                let c = cost.at(i, j0 + jj);
                let k = i * m + jj;
                if i == 0 && jj == 0 {
                    self.total[k] = c.min(cost.skip);
                    self.step[k] = DIAGONAL;
                    continue;
                }
                let mut best = (f32::INFINITY, DIAGONAL);
                if i > 0 && jj > 0 {
                    best = (self.total[k - m - 1] + c.min(cost.skip), DIAGONAL);
                }
                if i > 0 {
                    let t = self.total[k - m] + capped(c);
                    if t < best.0 {
                        best = (t, A_ADVANCES);
                    }
                }
                if jj > 0 {
                    let t = self.total[k - 1] + capped(c);
                    if t < best.0 {
                        best = (t, B_ADVANCES);
                    }
                }
                self.total[k] = best.0;
                self.step[k] = best.1;
            }
        }
        self.total[n * m - 1]
    }

    /// The path of the last [`Dp::run`], ordered along A, with diagonal matches refined to
    /// the nearest point of B's polyline.
    fn path(&self, cost: &CostMatrix, j0: usize) -> Vec<AlignedPoint> {
        let (n, m) = (self.n, self.m);
        let (mut i, mut jj) = (n - 1, m - 1);
        let mut out = Vec::with_capacity(n + m);
        loop {
            let step = self.step[i * m + jj];
            let j = j0 + jj;
            let mut b = j as f32;
            if step == DIAGONAL {
                b += cost.refine(i, j);
            }
            out.push(AlignedPoint {
                a: i,
                b: b.rem_euclid(m as f32),
            });
            if i == 0 && jj == 0 {
                break;
            }
            match step {
                A_ADVANCES => i -= 1,
                B_ADVANCES => jj -= 1,
                _ => {
                    i -= 1;
                    jj -= 1;
                }
            }
        }
        out.reverse();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn blob(n: usize, start: f32) -> Vec<Vec2> {
        (0..n)
            .map(|i| {
                let t = start + i as f32 / n as f32 * std::f32::consts::TAU;
                (30.0 + 8.0 * (3.0 * t).cos() + 5.0 * (5.0 * t).sin()) * Vec2::new(t.cos(), t.sin())
            })
            .collect()
    }

    #[test]
    fn identical_contours_align_on_the_diagonal() {
        let a = blob(60, 0.0);
        let m = align_closed(&a, &a, &AlignOptions::default(), false);
        assert_eq!(m.len(), 60);
        for (i, p) in m.iter().enumerate() {
            assert_eq!(p.a, i);
            assert!((p.b - i as f32).abs() < 1e-3, "{i}: {}", p.b);
        }
    }

    #[test]
    fn shifted_start_is_found() {
        let a = blob(60, 0.0);
        let b: Vec<Vec2> = (0..60).map(|i| a[(i + 17) % 60]).collect();
        let m = align_closed(&a, &b, &AlignOptions::default(), false);
        for p in &m {
            let want = (p.a + 60 - 17) % 60;
            assert!((p.b - want as f32).abs() < 1e-3, "{} -> {}", p.a, p.b);
        }
    }
}
