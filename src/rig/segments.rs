//! A limb's joints from its skeleton path: the polyline of two or three straight bones
//! that fits the path best.
//!
//! A leg drawn with a foot bends twice (knee and ankle); fitted by two segments its knee
//! lands at the ankle, because the foot is the sharpest turn. So a leg is fitted by two and
//! by three segments, and keeps the third (a foot) only where it fits clearly better and
//! the last segment is short, as a foot is. Every test is a ratio or a fraction of the
//! limb's own size, so the same figure drawn larger gets the same joints.

use glam::Vec2;

use super::trace::segment_distance;

/// The path is fitted on at most this many points, evenly spaced along it (the fit
/// searches every pair of splits, so its cost grows with the cube of this).
const FIT_POINTS: usize = 48;
/// Three segments replace two when their summed squared error is at most this share of
/// two segments' (the fit's RMS error halves).
const THIRD_BONE_GAIN: f32 = 0.25;
/// ... and when the two-segment fit is off by more than this share of the limb's
/// half-width (RMS): a straight drawn limb keeps two bones.
const BENT_RMS: f32 = 0.25;
/// Weight of the prior that a limb's two long bones are about as long as each other
/// (thigh and shin, upper arm and forearm): a lopsided split costs this many times the
/// squared half-width per path point, times the squared relative difference. On a nearly
/// straight limb the fit alone cannot place the knee; the prior puts it mid-way.
const EVEN_BONES: f32 = 1.0;
/// A foot is at most this share of the leg's path, and at least [`MIN_FOOT`].
const MAX_FOOT: f32 = 0.35;
/// The shortest foot, as a share of the leg's path.
const MIN_FOOT: f32 = 0.06;

/// The joints a path is split at: root, middle, end, and for a three-bone fit the tip
/// beyond the end (the end is then the ankle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fit {
    /// The path's first point (hip or shoulder).
    pub root: Vec2,
    /// The first split (knee or elbow).
    pub middle: Vec2,
    /// The second split with a third bone (the ankle), else the path's last point.
    pub end: Vec2,
    /// The path's last point when a third bone was kept (the toe).
    pub tip: Option<Vec2>,
}

/// Fits `path` (root first) by two segments, or, when `allow_third` and the path bends
/// twice, by three; `radius` is the limb's half-width.
pub fn fit(path: &[Vec2], radius: f32, allow_third: bool) -> Fit {
    let (root, last) = (path[0], path[path.len() - 1]);
    let points = resample(path);
    let n = points.len();
    if n < 3 {
        return Fit {
            root,
            middle: root.lerp(last, 0.5),
            end: last,
            tip: None,
        };
    }
    let cost = SegmentCosts::new(&points);
    let uneven = |i: usize, j: usize, k: usize| {
        let (a, b) = (cost.arc(i, j), cost.arc(j, k));
        let d = (a - b) / (a + b).max(f32::EPSILON);
        EVEN_BONES * n as f32 * radius * radius * d * d
    };
    let (_, k) = (1..n - 1)
        .map(|k| (cost.get(0, k) + cost.get(k, n - 1) + uneven(0, k, n - 1), k))
        .min_by(|x, y| x.0.total_cmp(&y.0))
        .unwrap_or((0.0, n / 2));
    let two = cost.get(0, k) + cost.get(k, n - 1);
    let two_bones = Fit {
        root,
        middle: points[k],
        end: last,
        tip: None,
    };
    if !allow_third || n < 4 {
        return two_bones;
    }
    let rms_two = (two / n as f32).sqrt();
    let mut best: Option<(f32, usize, usize)> = None;
    for i in 1..n - 2 {
        for j in i + 1..n - 1 {
            let c = cost.get(0, i) + cost.get(i, j) + cost.get(j, n - 1) + uneven(0, i, j);
            if best.is_none_or(|(b, ..)| c < b) {
                best = Some((c, i, j));
            }
        }
    }
    let Some((_, i, j)) = best else {
        return two_bones;
    };
    let three = cost.get(0, i) + cost.get(i, j) + cost.get(j, n - 1);
    let length = cost.arc(0, n - 1);
    let foot = cost.arc(j, n - 1);
    let is_foot = foot <= MAX_FOOT * length && foot >= MIN_FOOT * length;
    if is_foot && rms_two > BENT_RMS * radius && three <= THIRD_BONE_GAIN * two {
        Fit {
            root,
            middle: points[i],
            end: points[j],
            tip: Some(last),
        }
    } else {
        two_bones
    }
}

/// `path` at most [`FIT_POINTS`] points, evenly spaced by index, both ends kept.
fn resample(path: &[Vec2]) -> Vec<Vec2> {
    if path.len() <= FIT_POINTS {
        return path.to_vec();
    }
    (0..FIT_POINTS)
        .map(|k| path[k * (path.len() - 1) / (FIT_POINTS - 1)])
        .collect()
}

/// Every place a two-bone limb's path can bend at its middle joint, with what each costs:
/// the two straight bones' squared error, and the share of the path's length the upper
/// bone takes. A rig's limbs keep their lengths between poses and its two legs (or arms)
/// are alike, so where one path bends clearly its knee tells a straight path's where to
/// bend ([`super::knees`]).
pub struct Splits {
    /// The (resampled) path's points.
    points: Vec<Vec2>,
    /// Per split `k` (1..n-1): the fit's squared error and the upper bone's share.
    options: Vec<(f32, f32)>,
    /// What a split at the wrong share costs per squared share: [`EVEN_BONES`] times the
    /// squared half-width per path point, times 4 (so that centred on the even share 0.5
    /// it is [`fit`]'s prior).
    weight: f32,
}

impl Splits {
    /// The splits of `path` (root first) of a limb `radius` wide; `None` for a path too
    /// short to bend.
    pub fn new(path: &[Vec2], radius: f32) -> Option<Self> {
        let points = resample(path);
        let n = points.len();
        if n < 3 {
            return None;
        }
        let cost = SegmentCosts::new(&points);
        let length = cost.arc(0, n - 1).max(f32::EPSILON);
        let options = (1..n - 1)
            .map(|k| (cost.get(0, k) + cost.get(k, n - 1), cost.arc(0, k) / length))
            .collect();
        Some(Splits {
            points,
            options,
            weight: 4.0 * EVEN_BONES * n as f32 * radius * radius,
        })
    }

    /// The cheapest split when the upper bone should take `share` of the path: its cost
    /// (fit plus [`fit`]'s prior, centred on `share`) and the point it is at.
    pub fn best(&self, share: f32) -> (f32, Vec2) {
        self.options
            .iter()
            .enumerate()
            .map(|(i, &(c, s))| (c + self.weight * (s - share) * (s - share), i + 1))
            .min_by(|x, y| x.0.total_cmp(&y.0))
            .map_or((0.0, self.points[self.points.len() / 2]), |(c, k)| {
                (c, self.points[k])
            })
    }
}

/// The squared error of every straight segment between two points of a path, and the
/// arc length between them.
struct SegmentCosts {
    n: usize,
    cost: Vec<f32>,
    cumulative: Vec<f32>,
}

impl SegmentCosts {
    fn new(points: &[Vec2]) -> Self {
        let n = points.len();
        let mut cost = vec![0.0; n * n];
        for i in 0..n {
            for j in i + 1..n {
                cost[i * n + j] = points[i..=j]
                    .iter()
                    .map(|&p| segment_distance(p, points[i], points[j]).powi(2))
                    .sum();
            }
        }
        let mut cumulative = vec![0.0; n];
        for k in 1..n {
            cumulative[k] = cumulative[k - 1] + points[k].distance(points[k - 1]);
        }
        SegmentCosts {
            n,
            cost,
            cumulative,
        }
    }

    /// Squared error of the segment from point `i` to point `j` (`i < j`).
    fn get(&self, i: usize, j: usize) -> f32 {
        self.cost[i * self.n + j]
    }

    /// Arc length from point `i` to point `j`.
    fn arc(&self, i: usize, j: usize) -> f32 {
        self.cumulative[j] - self.cumulative[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(a: Vec2, b: Vec2, n: usize) -> Vec<Vec2> {
        (0..n).map(|k| a.lerp(b, k as f32 / n as f32)).collect()
    }

    #[test]
    fn a_leg_with_a_foot_is_split_at_knee_and_ankle() {
        let (hip, knee, ankle, toe) = (
            Vec2::new(0.0, 0.0),
            Vec2::new(6.0, 40.0),
            Vec2::new(0.0, 80.0),
            Vec2::new(18.0, 82.0),
        );
        let mut path = line(hip, knee, 40);
        path.extend(line(knee, ankle, 40));
        path.extend(line(ankle, toe, 18));
        path.push(toe);
        let f = fit(&path, 5.0, true);
        assert!(f.middle.distance(knee) <= 2.0, "{f:?}");
        assert!(f.end.distance(ankle) <= 2.0, "{f:?}");
        assert_eq!(f.tip, Some(toe));
        // Arms keep two bones.
        assert_eq!(fit(&path, 5.0, false).tip, None);
    }

    #[test]
    fn a_straight_two_bone_leg_keeps_two_bones_at_any_size() {
        for scale in [1.0, 4.0] {
            let (hip, knee, foot) = (
                Vec2::new(0.0, 0.0) * scale,
                Vec2::new(10.0, 30.0) * scale,
                Vec2::new(4.0, 62.0) * scale,
            );
            let mut path = line(hip, knee, (30.0 * scale) as usize);
            path.extend(line(knee, foot, (32.0 * scale) as usize));
            path.push(foot);
            let f = fit(&path, 5.0 * scale, true);
            assert_eq!(f.tip, None, "scale {scale}");
            assert!(f.middle.distance(knee) <= 2.0 * scale, "{f:?}");
        }
    }
}
