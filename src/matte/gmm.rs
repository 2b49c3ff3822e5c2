//! Gaussian mixture colour models with full covariances: the foreground and background
//! likelihoods of GrabCut.
//!
//! A model is initialised by Orchard-Bouman splitting (the cluster with the largest spread
//! is cut in two along its principal axis until there are `k`), which is deterministic and
//! needs no random seed, and re-learnt from hard component assignments on every GrabCut
//! iteration, as Rother et al. do.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// Variance (in squared 0..=255 colour levels) added to every covariance diagonal, so a flat
/// cartoon colour does not make a singular Gaussian; about the noise of an 8-bit JPEG.
const COVARIANCE_FLOOR: f64 = 4.0;

/// One weighted Gaussian, stored ready for evaluation.
#[derive(Clone, Debug)]
struct Component {
    mean: [f32; 3],
    /// Upper triangle of the inverse covariance: xx, xy, xz, yy, yz, zz.
    inv: [f32; 6],
    /// `ln(weight) - ln(det) / 2 - 3 ln(2 pi) / 2`.
    log_scale: f32,
}

impl Component {
    fn log_density(&self, z: [f32; 3]) -> f32 {
        let d0 = z[0] - self.mean[0];
        let d1 = z[1] - self.mean[1];
        let d2 = z[2] - self.mean[2];
        let m = &self.inv;
        let q = m[0] * d0 * d0
            + m[3] * d1 * d1
            + m[5] * d2 * d2
            + 2.0 * (m[1] * d0 * d1 + m[2] * d0 * d2 + m[4] * d1 * d2);
        self.log_scale - 0.5 * q
    }
}

/// Running sums for a component's weight, mean and covariance.
#[derive(Clone, Copy, Debug, Default)]
struct Moments {
    n: f64,
    sum: [f64; 3],
    outer: [f64; 6],
}

impl Moments {
    fn add(&mut self, z: [f32; 3]) {
        let z = [z[0] as f64, z[1] as f64, z[2] as f64];
        self.n += 1.0;
        for (s, v) in self.sum.iter_mut().zip(z) {
            *s += v;
        }
        self.outer[0] += z[0] * z[0];
        self.outer[1] += z[0] * z[1];
        self.outer[2] += z[0] * z[2];
        self.outer[3] += z[1] * z[1];
        self.outer[4] += z[1] * z[2];
        self.outer[5] += z[2] * z[2];
    }

    fn mean(&self) -> Vector3<f64> {
        Vector3::new(self.sum[0], self.sum[1], self.sum[2]) / self.n
    }

    /// The covariance, floored on the diagonal.
    fn covariance(&self) -> Matrix3<f64> {
        let m = self.mean();
        let o = &self.outer;
        let n = self.n;
        let mut c = Matrix3::new(
            o[0] / n - m[0] * m[0],
            o[1] / n - m[0] * m[1],
            o[2] / n - m[0] * m[2],
            o[1] / n - m[0] * m[1],
            o[3] / n - m[1] * m[1],
            o[4] / n - m[1] * m[2],
            o[2] / n - m[0] * m[2],
            o[4] / n - m[1] * m[2],
            o[5] / n - m[2] * m[2],
        );
        for i in 0..3 {
            c[(i, i)] += COVARIANCE_FLOOR;
        }
        c
    }
}

/// A mixture of full-covariance Gaussians over RGB colours (0..=255).
#[derive(Clone, Debug)]
pub struct Gmm {
    components: Vec<Component>,
}

impl Gmm {
    /// Fits up to `k` components to `samples` by Orchard-Bouman splitting; `None` when there
    /// are no samples.
    pub fn fit(samples: &[[f32; 3]], k: usize) -> Option<Gmm> {
        let labels = split_clusters(samples, k.max(1));
        Gmm::learn(samples, &labels, k.max(1))
    }

    /// Learns the mixture from hard assignments: `labels[i]` is the component of
    /// `samples[i]`. Empty components are dropped; `None` when there are no samples.
    pub fn learn(samples: &[[f32; 3]], labels: &[u8], k: usize) -> Option<Gmm> {
        let mut moments = vec![Moments::default(); k];
        for (z, &l) in samples.iter().zip(labels) {
            moments[l as usize].add(*z);
        }
        Gmm::from_moments(&moments)
    }

    fn from_moments(moments: &[Moments]) -> Option<Gmm> {
        let total: f64 = moments.iter().map(|m| m.n).sum();
        if total == 0.0 {
            return None;
        }
        let components = moments
            .iter()
            .filter(|m| m.n > 0.0)
            .map(|m| {
                let cov = m.covariance();
                let det = cov.determinant().max(1e-12);
                let inv = cov.try_inverse().unwrap_or_else(Matrix3::identity);
                let mean = m.mean();
                Component {
                    mean: [mean[0] as f32, mean[1] as f32, mean[2] as f32],
                    inv: [
                        inv[(0, 0)] as f32,
                        inv[(0, 1)] as f32,
                        inv[(0, 2)] as f32,
                        inv[(1, 1)] as f32,
                        inv[(1, 2)] as f32,
                        inv[(2, 2)] as f32,
                    ],
                    log_scale: ((m.n / total).ln()
                        - 0.5 * det.ln()
                        - 1.5 * (2.0 * std::f64::consts::PI).ln())
                        as f32,
                }
            })
            .collect();
        Some(Gmm { components })
    }

    /// Number of components.
    pub fn len(&self) -> usize {
        self.components.len()
    }

    /// Whether the model has no component (never true for a fitted model).
    pub fn is_empty(&self) -> bool {
        self.components.is_empty()
    }

    /// The component that explains `z` best (weight times density): the assignment step.
    pub fn best_component(&self, z: [f32; 3]) -> u8 {
        let mut best = 0;
        let mut best_v = f32::NEG_INFINITY;
        for (i, c) in self.components.iter().enumerate() {
            let v = c.log_density(z);
            if v > best_v {
                best_v = v;
                best = i;
            }
        }
        best as u8
    }

    /// `-ln p(z)` under the whole mixture (log-sum-exp, so far-off colours stay finite).
    pub fn neg_log_likelihood(&self, z: [f32; 3]) -> f32 {
        let mut logs = [0.0f32; 16];
        let mut max = f32::NEG_INFINITY;
        for (slot, c) in logs.iter_mut().zip(&self.components) {
            *slot = c.log_density(z);
            max = max.max(*slot);
        }
        let sum: f32 = logs[..self.components.len()]
            .iter()
            .map(|l| (l - max).exp())
            .sum();
        -(max + sum.ln())
    }
}

/// Orchard-Bouman: repeatedly split the cluster with the largest principal variance along its
/// principal axis through its mean. Returns a cluster label per sample.
fn split_clusters(samples: &[[f32; 3]], k: usize) -> Vec<u8> {
    let mut labels = vec![0u8; samples.len()];
    let mut clusters = 1usize;
    while clusters < k.min(16) {
        let mut moments = vec![Moments::default(); clusters];
        for (z, &l) in samples.iter().zip(&labels) {
            moments[l as usize].add(*z);
        }
        // The cluster with the largest principal eigenvalue, and its axis.
        let mut best: Option<(usize, f64, Vector3<f64>, Vector3<f64>)> = None;
        for (i, m) in moments.iter().enumerate() {
            if m.n < 2.0 {
                continue;
            }
            let eig = SymmetricEigen::new(m.covariance());
            let j = eig.eigenvalues.imax();
            let lambda = eig.eigenvalues[j];
            if best.as_ref().is_none_or(|b| lambda > b.1) {
                best = Some((i, lambda, eig.eigenvectors.column(j).into(), m.mean()));
            }
        }
        let Some((target, lambda, axis, mean)) = best else {
            break;
        };
        if lambda <= COVARIANCE_FLOOR * 1.01 {
            break; // Nothing left to split: every cluster is a single colour.
        }
        let new_label = clusters as u8;
        let threshold = axis.dot(&mean);
        let mut moved = 0usize;
        for (z, l) in samples.iter().zip(labels.iter_mut()) {
            if *l as usize == target {
                let v = axis.x * z[0] as f64 + axis.y * z[1] as f64 + axis.z * z[2] as f64;
                if v > threshold {
                    *l = new_label;
                    moved += 1;
                }
            }
        }
        if moved == 0 {
            break;
        }
        clusters += 1;
    }
    labels
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitting_separates_distinct_colours() {
        let mut samples = Vec::new();
        for i in 0..300 {
            let jitter = (i % 7) as f32 - 3.0;
            samples.push([200.0 + jitter, 20.0, 20.0]);
            samples.push([20.0, 200.0 + jitter, 20.0]);
            samples.push([20.0, 20.0, 200.0 + jitter]);
        }
        let gmm = Gmm::fit(&samples, 3).unwrap();
        assert_eq!(gmm.len(), 3);
        let a = gmm.best_component([200.0, 20.0, 20.0]);
        let b = gmm.best_component([20.0, 200.0, 20.0]);
        let c = gmm.best_component([20.0, 20.0, 200.0]);
        assert!(a != b && b != c && a != c);
        // A colour of the model is far likelier than one it never saw.
        assert!(
            gmm.neg_log_likelihood([200.0, 20.0, 20.0]) + 20.0
                < gmm.neg_log_likelihood([128.0, 128.0, 128.0])
        );
    }

    #[test]
    fn single_gaussian_matches_closed_form_density() {
        // Samples with known variance 1 per axis (+ floor) and mean 10.
        let samples: Vec<[f32; 3]> = [-1.0f32, 1.0]
            .iter()
            .flat_map(|&a| {
                [-1.0f32, 1.0].iter().flat_map(move |&b| {
                    [-1.0f32, 1.0]
                        .iter()
                        .map(move |&c| [10.0 + a, 10.0 + b, 10.0 + c])
                })
            })
            .collect();
        let gmm = Gmm::fit(&samples, 1).unwrap();
        let var = 1.0 + COVARIANCE_FLOOR;
        let want = 1.5 * (2.0 * std::f64::consts::PI * var).ln();
        let got = gmm.neg_log_likelihood([10.0, 10.0, 10.0]) as f64;
        assert!((got - want).abs() < 1e-4, "{got} vs {want}");
    }
}
