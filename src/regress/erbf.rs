//! Elliptic radial basis functions over 2-D positions (paper A, eqs. 2-4; DESIGN 4.1).
//!
//! `eta(u) = exp(-0.5 (u - v)^T R^T diag(1/a^2, 1/b^2) R (u - v))`: an elliptic Gaussian
//! with centre `v`, major axis at angle `theta` (along the contour) and semi-axes `a >= b`.
//! The prior used by the sampler ([`ErbfFamily`]): centre at a uniformly chosen anchor,
//! orientation the contour tangent there, major axis log-uniform between two fractions of
//! the component's bounding-box diagonal, minor/major ratio uniform in `[ratio_min, 1]`.
//! [`kmeans_kernels`] gives the chain a data-driven start (paper A, 7.2).

use rand::{Rng, RngExt};

use super::basis::{BasisFamily, InputPoints};

/// One elliptic Gaussian, with its quadratic form precomputed for fast evaluation.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Erbf {
    /// Centre `v` in pixels.
    pub centre: [f64; 2],
    /// Angle of the major axis from the x axis, radians.
    pub angle: f64,
    /// Major semi-axis `a` (standard deviation along the major axis), pixels.
    pub major: f64,
    /// Minor semi-axis `b <= a`, pixels.
    pub minor: f64,
    /// `(q_xx, q_xy, q_yy)`: `eta = exp(-0.5 (q_xx dx^2 + 2 q_xy dx dy + q_yy dy^2))`.
    quadratic: [f64; 3],
}

impl Erbf {
    /// An ERBF from its centre, major-axis angle and semi-axes (swapped if `minor > major`).
    pub fn new(centre: [f64; 2], angle: f64, major: f64, minor: f64) -> Self {
        let (major, minor) = if minor > major {
            (minor, major)
        } else {
            (major, minor)
        };
        let (sin, cos) = angle.sin_cos();
        let ia = 1.0 / (major * major);
        let ib = 1.0 / (minor * minor);
        let quadratic = [
            cos * cos * ia + sin * sin * ib,
            cos * sin * (ia - ib),
            sin * sin * ia + cos * cos * ib,
        ];
        Erbf {
            centre,
            angle,
            major,
            minor,
            quadratic,
        }
    }

    /// The kernel's value at `(x, y)`.
    #[inline]
    pub fn value(&self, x: f64, y: f64) -> f64 {
        let dx = x - self.centre[0];
        let dy = y - self.centre[1];
        let [qxx, qxy, qyy] = self.quadratic;
        (-0.5 * (qxx * dx * dx + 2.0 * qxy * dx * dy + qyy * dy * dy)).exp()
    }
}

/// The ERBF prior's shape bounds, as fractions of the component's bounding-box diagonal.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AxisPrior {
    /// Smallest major semi-axis, as a fraction of the diagonal (DESIGN: 0.02).
    pub min_fraction: f64,
    /// Largest major semi-axis, as a fraction of the diagonal (DESIGN: 0.5).
    pub max_fraction: f64,
    /// Smallest minor/major ratio (DESIGN: 0.2); the ratio is uniform in `[ratio_min, 1]`.
    pub ratio_min: f64,
}

impl Default for AxisPrior {
    fn default() -> Self {
        AxisPrior {
            min_fraction: 0.02,
            max_fraction: 0.5,
            ratio_min: 0.2,
        }
    }
}

/// The ERBF family over a component's anchors: the prior the sampler draws kernels from.
#[derive(Debug, Clone, PartialEq)]
pub struct ErbfFamily {
    /// Contour tangent angle at each anchor (radians).
    tangents: Vec<f64>,
    log_major_range: (f64, f64),
    ratio_min: f64,
}

/// Anchors used to estimate the contour tangent at each anchor (including itself).
const TANGENT_NEIGHBOURS: usize = 7;

impl ErbfFamily {
    /// The prior for a component with these anchors; `diagonal` is its bounding-box
    /// diagonal in pixels (> 0). Tangents come from the principal direction of each
    /// anchor's nearest neighbours, so anchors need not be ordered along the contour.
    pub fn new(anchors: &InputPoints, diagonal: f64, prior: AxisPrior) -> Self {
        let lo = (prior.min_fraction * diagonal).ln();
        let hi = (prior.max_fraction * diagonal).ln();
        ErbfFamily {
            tangents: tangent_angles(anchors),
            log_major_range: (lo.min(hi), lo.max(hi)),
            ratio_min: prior.ratio_min.clamp(f64::MIN_POSITIVE, 1.0),
        }
    }

    /// Smallest and largest major semi-axis the prior allows, pixels.
    pub fn major_range(&self) -> (f64, f64) {
        (self.log_major_range.0.exp(), self.log_major_range.1.exp())
    }

    /// Smallest minor/major ratio the prior allows.
    pub fn ratio_min(&self) -> f64 {
        self.ratio_min
    }

    /// Contour tangent angle at anchor `i`, radians.
    pub fn tangent(&self, i: usize) -> f64 {
        self.tangents[i]
    }
}

impl BasisFamily for ErbfFamily {
    type Kernel = Erbf;

    fn input_dim(&self) -> usize {
        2
    }

    fn draw(&self, anchor: usize, point: &[f64], rng: &mut dyn Rng) -> Erbf {
        let (lo, hi) = self.log_major_range;
        let major = if hi > lo {
            rng.random_range(lo..hi).exp()
        } else {
            lo.exp()
        };
        let ratio = if self.ratio_min < 1.0 {
            rng.random_range(self.ratio_min..1.0)
        } else {
            1.0
        };
        Erbf::new(
            [point[0], point[1]],
            self.tangents[anchor],
            major,
            major * ratio,
        )
    }

    #[inline]
    fn eval(&self, kernel: &Erbf, x: &[f64]) -> f64 {
        kernel.value(x[0], x[1])
    }

    fn eval_column(&self, kernel: &Erbf, points: &InputPoints, out: &mut [f64]) {
        for (value, p) in out.iter_mut().zip(points.as_slice().chunks_exact(2)) {
            *value = kernel.value(p[0], p[1]);
        }
    }
}

/// Principal direction of each point's nearest neighbours, as an angle in `(-pi/2, pi/2]`.
fn tangent_angles(points: &InputPoints) -> Vec<f64> {
    let n = points.len();
    let neighbours = TANGENT_NEIGHBOURS.min(n);
    let mut distances: Vec<(f64, usize)> = Vec::with_capacity(n);
    (0..n)
        .map(|i| {
            let p = points.row(i);
            distances.clear();
            distances.extend((0..n).map(|j| {
                let q = points.row(j);
                ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2), j)
            }));
            if neighbours < n {
                distances.select_nth_unstable_by(neighbours - 1, |a, b| a.0.total_cmp(&b.0));
            }
            let near: Vec<[f64; 2]> = distances[..neighbours]
                .iter()
                .map(|&(_, j)| [points.row(j)[0], points.row(j)[1]])
                .collect();
            principal_axes(&near).angle
        })
        .collect()
}

/// Mean, principal angle and standard deviations along and across it of 2-D points.
struct Axes {
    mean: [f64; 2],
    angle: f64,
    major_sd: f64,
    minor_sd: f64,
}

fn principal_axes(points: &[[f64; 2]]) -> Axes {
    let count = points.len().max(1) as f64;
    let mean = [
        points.iter().map(|p| p[0]).sum::<f64>() / count,
        points.iter().map(|p| p[1]).sum::<f64>() / count,
    ];
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in points {
        let dx = p[0] - mean[0];
        let dy = p[1] - mean[1];
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    sxx /= count;
    sxy /= count;
    syy /= count;
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let half_trace = 0.5 * (sxx + syy);
    let spread = (0.25 * (sxx - syy).powi(2) + sxy * sxy).sqrt();
    Axes {
        mean,
        angle,
        major_sd: (half_trace + spread).max(0.0).sqrt(),
        minor_sd: (half_trace - spread).max(0.0).sqrt(),
    }
}

/// Starting kernels: `k` k-means clusters of the anchors (k-means++ seeding, seeded by
/// `rng`), each an ERBF at the cluster mean with its orientation and semi-axes from the
/// cluster's covariance, clamped into the prior's support (the minor axis floored at
/// `ratio_min` times the major).
pub fn kmeans_kernels(
    anchors: &InputPoints,
    k: usize,
    family: &ErbfFamily,
    rng: &mut dyn Rng,
) -> Vec<Erbf> {
    let n = anchors.len();
    let k = k.min(n);
    if k == 0 {
        return Vec::new();
    }
    let point = |i: usize| [anchors.row(i)[0], anchors.row(i)[1]];
    let dist2 = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2);
    let mut centres = vec![point(rng.random_range(0..n))];
    let mut nearest: Vec<f64> = (0..n).map(|i| dist2(point(i), centres[0])).collect();
    while centres.len() < k {
        let total: f64 = nearest.iter().sum();
        let next = if total > 0.0 {
            let mut target = rng.random_range(0.0..total);
            nearest
                .iter()
                .position(|&d| {
                    target -= d;
                    target < 0.0
                })
                .unwrap_or(n - 1)
        } else {
            rng.random_range(0..n)
        };
        centres.push(point(next));
        for (i, d) in nearest.iter_mut().enumerate() {
            *d = d.min(dist2(point(i), point(next)));
        }
    }
    let mut labels = vec![0usize; n];
    for _ in 0..50 {
        let mut changed = false;
        for (i, label) in labels.iter_mut().enumerate() {
            let best = (0..k)
                .min_by(|&a, &b| {
                    dist2(point(i), centres[a]).total_cmp(&dist2(point(i), centres[b]))
                })
                .unwrap_or(0);
            if best != *label {
                *label = best;
                changed = true;
            }
        }
        for (c, centre) in centres.iter_mut().enumerate() {
            let members: Vec<[f64; 2]> = (0..n).filter(|&i| labels[i] == c).map(point).collect();
            if !members.is_empty() {
                *centre = principal_axes(&members).mean;
            }
        }
        if !changed {
            break;
        }
    }
    let (lo, hi) = family.major_range();
    (0..k)
        .filter_map(|c| {
            let members: Vec<[f64; 2]> = (0..n).filter(|&i| labels[i] == c).map(point).collect();
            if members.is_empty() {
                return None;
            }
            let axes = principal_axes(&members);
            let major = axes.major_sd.clamp(lo, hi);
            let minor = axes.minor_sd.clamp(family.ratio_min() * major, major);
            Some(Erbf::new(axes.mean, axes.angle, major, minor))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_follows_the_semi_axes() {
        let angle = 0.7f64;
        let e = Erbf::new([10.0, 20.0], angle, 8.0, 2.0);
        assert_eq!(e.value(10.0, 20.0), 1.0);
        // One major semi-axis along the major direction, one minor across: both exp(-0.5).
        let along = e.value(10.0 + 8.0 * angle.cos(), 20.0 + 8.0 * angle.sin());
        let across = e.value(10.0 - 2.0 * angle.sin(), 20.0 + 2.0 * angle.cos());
        assert!((along - (-0.5f64).exp()).abs() < 1e-12);
        assert!((across - (-0.5f64).exp()).abs() < 1e-12);
    }

    #[test]
    fn tangents_follow_a_circle() {
        let n = 100;
        let values: Vec<f64> = (0..n)
            .flat_map(|i| {
                let t = i as f64 / n as f64 * std::f64::consts::TAU;
                [50.0 + 30.0 * t.cos(), 50.0 + 30.0 * t.sin()]
            })
            .collect();
        let anchors = InputPoints::from_rows(2, values).unwrap();
        let family = ErbfFamily::new(&anchors, 60.0, AxisPrior::default());
        for i in 0..n {
            let t = i as f64 / n as f64 * std::f64::consts::TAU;
            let tangent = family.tangent(i);
            // The tangent is perpendicular to the radius (angles modulo pi).
            let cross = (tangent.cos() * t.cos() + tangent.sin() * t.sin()).abs();
            assert!(
                cross < 1e-6,
                "anchor {i}: tangent {tangent}, radius angle {t}"
            );
        }
    }

    #[test]
    fn draws_stay_in_the_prior_support() {
        let values: Vec<f64> = (0..40).flat_map(|i| [i as f64, (i % 7) as f64]).collect();
        let anchors = InputPoints::from_rows(2, values).unwrap();
        let family = ErbfFamily::new(&anchors, 100.0, AxisPrior::default());
        let mut rng = crate::seeded_rng::seeded_rng(3);
        for i in 0..1000 {
            let a = i % 40;
            let e = family.draw(a, anchors.row(a), &mut rng);
            assert!(e.major >= 2.0 - 1e-9 && e.major <= 50.0 + 1e-9);
            assert!(e.minor >= 0.2 * e.major - 1e-9 && e.minor <= e.major);
            assert_eq!(e.centre, [anchors.row(a)[0], anchors.row(a)[1]]);
        }
    }

    #[test]
    fn kmeans_orients_kernels_along_straight_segments() {
        // Two horizontal and two vertical segments far apart: clusters are the segments.
        let mut values = Vec::new();
        for i in 0..30 {
            let t = i as f64;
            values.extend([t, 0.0, t, 100.0, 200.0, t, 300.0, t]);
        }
        let anchors = InputPoints::from_rows(2, values).unwrap();
        let family = ErbfFamily::new(&anchors, 300.0, AxisPrior::default());
        let mut rng = crate::seeded_rng::seeded_rng(1);
        let kernels = kmeans_kernels(&anchors, 4, &family, &mut rng);
        assert_eq!(kernels.len(), 4);
        for e in &kernels {
            let horizontal = e.centre[1] == 0.0 || e.centre[1] == 100.0;
            let expected = if horizontal {
                0.0
            } else {
                std::f64::consts::FRAC_PI_2
            };
            assert!(
                (e.angle.abs() - expected).abs() < 1e-9,
                "kernel at {:?} has angle {}",
                e.centre,
                e.angle
            );
            assert!(e.minor >= 0.2 * e.major - 1e-12);
        }
    }
}
