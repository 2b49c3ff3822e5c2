//! Gaussian mixture colour models with full covariances: the foreground and background
//! likelihoods of GrabCut.
//!
//! A model is initialised by Orchard-Bouman splitting (the cluster with the largest spread
//! is cut in two along its principal axis until there are `k`), which is deterministic and
//! needs no random seed, and re-learnt from hard component assignments on every GrabCut
//! iteration, as Rother et al. do.

use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// Variance (in squared 0..=255 colour levels) added to every covariance diagonal, so a flat
/// cartoon colour does not make a singular Gaussian; about the noise of an 8-bit JPEG.
const COVARIANCE_FLOOR: f64 = 4.0;

/// Most components a model may have.
const MAX_COMPONENTS: usize = 16;

/// One weighted Gaussian over `D`-dimensional features, stored ready for evaluation.
#[derive(Clone, Debug)]
struct Component<const D: usize> {
    mean: [f32; D],
    /// Inverse covariance, row-major.
    inv: [[f32; D]; D],
    /// `ln(weight) - ln(det) / 2 - D ln(2 pi) / 2`.
    log_scale: f32,
}

impl<const D: usize> Component<D> {
    fn log_density(&self, z: [f32; D]) -> f32 {
        let d: [f32; D] = std::array::from_fn(|k| z[k] - self.mean[k]);
        let mut q = 0.0;
        for (r, row) in self.inv.iter().enumerate() {
            q += d[r] * row[r] * d[r];
            for c in r + 1..D {
                q += 2.0 * d[r] * row[c] * d[c];
            }
        }
        self.log_scale - 0.5 * q
    }
}

/// Running sums for a component's weight, mean and covariance.
#[derive(Clone, Copy, Debug)]
struct Moments<const D: usize> {
    n: f64,
    sum: [f64; D],
    outer: [[f64; D]; D],
}

impl<const D: usize> Default for Moments<D> {
    fn default() -> Self {
        Moments {
            n: 0.0,
            sum: [0.0; D],
            outer: [[0.0; D]; D],
        }
    }
}

impl<const D: usize> Moments<D> {
    fn add(&mut self, z: [f32; D]) {
        self.n += 1.0;
        for (r, &zr) in z.iter().enumerate() {
            let zr = zr as f64;
            self.sum[r] += zr;
            for (o, &zc) in self.outer[r][r..].iter_mut().zip(&z[r..]) {
                *o += zr * zc as f64;
            }
        }
    }

    fn mean(&self) -> DVector<f64> {
        DVector::from_fn(D, |r, _| self.sum[r] / self.n)
    }

    /// The covariance, floored on the diagonal.
    fn covariance(&self) -> DMatrix<f64> {
        let m = self.mean();
        let n = self.n;
        DMatrix::from_fn(D, D, |r, c| {
            let (a, b) = (r.min(c), r.max(c));
            let v = self.outer[a][b] / n - m[r] * m[c];
            if r == c { v + COVARIANCE_FLOOR } else { v }
        })
    }
}

/// A mixture of full-covariance Gaussians over `D`-dimensional pixel features (RGB colours
/// in 0..=255, optionally with more features on a comparable scale).
#[derive(Clone, Debug)]
pub struct Gmm<const D: usize> {
    components: Vec<Component<D>>,
}

impl<const D: usize> Gmm<D> {
    /// Fits up to `k` components to `samples` by Orchard-Bouman splitting; `None` when there
    /// are no samples.
    pub fn fit(samples: &[[f32; D]], k: usize) -> Option<Self> {
        let k = k.clamp(1, MAX_COMPONENTS);
        let labels = split_clusters(samples, k);
        Gmm::learn(samples, &labels, k)
    }

    /// Learns the mixture from hard assignments: `labels[i]` is the component of
    /// `samples[i]`. Empty components are dropped; `None` when there are no samples.
    pub fn learn(samples: &[[f32; D]], labels: &[u8], k: usize) -> Option<Self> {
        let mut moments = vec![Moments::default(); k];
        for (z, &l) in samples.iter().zip(labels) {
            moments[l as usize].add(*z);
        }
        Gmm::from_moments(&moments)
    }

    fn from_moments(moments: &[Moments<D>]) -> Option<Self> {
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
                let inv = cov
                    .clone()
                    .try_inverse()
                    .unwrap_or_else(|| DMatrix::identity(D, D));
                let mean = m.mean();
                Component {
                    mean: std::array::from_fn(|k| mean[k] as f32),
                    inv: std::array::from_fn(|r| std::array::from_fn(|c| inv[(r, c)] as f32)),
                    log_scale: ((m.n / total).ln()
                        - 0.5 * det.ln()
                        - 0.5 * D as f64 * (2.0 * std::f64::consts::PI).ln())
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
    pub fn best_component(&self, z: [f32; D]) -> u8 {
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

    /// `-ln p(z)` under the whole mixture (log-sum-exp, so far-off features stay finite).
    pub fn neg_log_likelihood(&self, z: [f32; D]) -> f32 {
        let mut logs = [0.0f32; MAX_COMPONENTS];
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
fn split_clusters<const D: usize>(samples: &[[f32; D]], k: usize) -> Vec<u8> {
    let mut labels = vec![0u8; samples.len()];
    let mut clusters = 1usize;
    while clusters < k {
        let mut moments = vec![Moments::<D>::default(); clusters];
        for (z, &l) in samples.iter().zip(&labels) {
            moments[l as usize].add(*z);
        }
        // The cluster with the largest principal eigenvalue, and its axis.
        let mut best: Option<(usize, f64, DVector<f64>, DVector<f64>)> = None;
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
                let v: f64 = (0..D).map(|r| axis[r] * z[r] as f64).sum();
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
