//! Principal component analysis of feature rows: the PGMM works in a d-dimensional pose
//! space (d of 15-20 instead of ~100 features), which needs less data per covariance and keeps
//! the covariances from going singular.

use nalgebra::{DMatrix, DVector};

/// Largest number of PCA dimensions chosen automatically.
pub const MAX_AUTO_DIMS: usize = 20;

/// A fitted PCA: the mean feature row and the leading principal directions.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Pca {
    /// Mean of the training rows (length `features`).
    pub mean: Vec<f64>,
    /// Principal directions, direction-major (`dims * features`), unit length.
    pub basis: Vec<f64>,
    /// Variance along each kept direction.
    pub variances: Vec<f64>,
    /// Fraction of the total variance the kept directions explain.
    pub explained: f64,
}

impl Pca {
    /// Fits rows (`rows.len() == n * features`). `dims: None` keeps the smallest number of
    /// directions explaining `variance_kept` of the variance, at most [`MAX_AUTO_DIMS`].
    pub fn fit(rows: &[f64], features: usize, dims: Option<usize>, variance_kept: f64) -> Self {
        let n = rows.len() / features.max(1);
        let mut mean = vec![0.0; features];
        for row in rows.chunks_exact(features) {
            for (m, v) in mean.iter_mut().zip(row) {
                *m += v / n as f64;
            }
        }
        let centred = DMatrix::from_fn(n, features, |i, j| rows[i * features + j] - mean[j]);
        let cov = centred.tr_mul(&centred) / (n.max(2) - 1) as f64;
        let eigen = cov.symmetric_eigen();
        let mut order: Vec<usize> = (0..features).collect();
        order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
        let total: f64 = eigen.eigenvalues.iter().map(|v| v.max(0.0)).sum();
        let dims = dims.unwrap_or_else(|| {
            let mut sum = 0.0;
            let mut d = 0;
            for &k in &order {
                if d >= MAX_AUTO_DIMS || (total > 0.0 && sum >= variance_kept * total) {
                    break;
                }
                sum += eigen.eigenvalues[k].max(0.0);
                d += 1;
            }
            d.max(1)
        });
        let dims = dims.clamp(1, features);
        let mut basis = Vec::with_capacity(dims * features);
        let mut variances = Vec::with_capacity(dims);
        for &k in &order[..dims] {
            basis.extend(eigen.eigenvectors.column(k).iter());
            variances.push(eigen.eigenvalues[k].max(0.0));
        }
        let kept: f64 = variances.iter().sum();
        Pca {
            mean,
            basis,
            variances,
            explained: if total > 0.0 { kept / total } else { 1.0 },
        }
    }

    /// Number of kept directions.
    pub fn dims(&self) -> usize {
        self.variances.len()
    }

    /// Length of a feature row.
    pub fn features(&self) -> usize {
        self.mean.len()
    }

    /// The coordinates of one feature row, written to `out` (length `dims`).
    pub fn project(&self, row: &[f64], out: &mut [f64]) {
        let f = self.features();
        for (o, dir) in out.iter_mut().zip(self.basis.chunks_exact(f)) {
            *o = dir
                .iter()
                .zip(row)
                .zip(&self.mean)
                .map(|((d, v), m)| d * (v - m))
                .sum();
        }
    }

    /// Coordinates of many rows as an `n x dims` matrix.
    pub fn project_all(&self, rows: &[f64]) -> DMatrix<f64> {
        let f = self.features();
        let n = rows.len() / f;
        let mut out = DMatrix::zeros(n, self.dims());
        let mut x = DVector::zeros(self.dims());
        for (i, row) in rows.chunks_exact(f).enumerate() {
            self.project(row, x.as_mut_slice());
            out.row_mut(i).copy_from(&x.transpose());
        }
        out
    }

    /// The feature row of coordinates `x`, written to `out` (length `features`). Allocates
    /// nothing.
    pub fn reconstruct(&self, x: &[f64], out: &mut [f64]) {
        out.copy_from_slice(&self.mean);
        let f = self.features();
        for (c, dir) in x.iter().zip(self.basis.chunks_exact(f)) {
            for (o, d) in out.iter_mut().zip(dir) {
                *o += c * d;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_on_a_line_need_one_dimension_and_reconstruct_exactly() {
        let rows: Vec<f64> = (0..50)
            .flat_map(|i| {
                let t = f64::from(i) * 0.1;
                [1.0 + 2.0 * t, -3.0 + t, 0.5 - t]
            })
            .collect();
        let pca = Pca::fit(&rows, 3, None, 0.95);
        assert_eq!(pca.dims(), 1);
        let mut x = [0.0];
        let mut back = [0.0; 3];
        pca.project(&rows[30..33], &mut x);
        pca.reconstruct(&x, &mut back);
        for (a, b) in back.iter().zip(&rows[30..33]) {
            assert!((a - b).abs() < 1e-9);
        }
    }
}
