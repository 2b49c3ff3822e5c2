//! Fitting: EM with seeded restarts over pose coordinates and style values, the covariance
//! floors that keep every component proper, and the k-means-like start.

use nalgebra::{Cholesky, DMatrix, DVector};
use rand::RngExt;

use crate::seeded_rng::seeded_rng;

use super::gaussian::{Gaussian, log_sum_exp};
use super::{Component, CovarianceForm, EmOptions, FitKind, GATE_BANDWIDTH, MAX_COMPONENTS, Pgmm};

/// Training data for EM: pose coordinates `x` (`n x d`) and style values `theta` (`n x s`).
pub struct Data<'a> {
    /// Pose coordinates, one row per sample.
    pub x: &'a DMatrix<f64>,
    /// Style values, one row per sample.
    pub theta: &'a DMatrix<f64>,
}

/// EM working state for one restart.
struct Em<'a> {
    data: &'a Data<'a>,
    kind: FitKind,
    form: CovarianceForm,
    /// `[theta, 1]`, `n x (s+1)`.
    omega: DMatrix<f64>,
    resp: DMatrix<f64>,
    components: Vec<Component>,
    /// Residuals `X - Omega Z_l^T` of each component after the last M-step.
    residuals: Vec<DMatrix<f64>>,
    /// Per-dimension variance floor of the pose covariances.
    floor: DVector<f64>,
    theta_floor: f64,
    history: Vec<f64>,
    /// `X^T` and `Omega^T`, so the M-step's products run as matrix multiplications.
    xt: DMatrix<f64>,
    omega_t: DMatrix<f64>,
    /// Reused `n x (s+1)` buffer: `Omega` weighted by one component's responsibilities.
    weighted: DMatrix<f64>,
    /// Reused `d x n` buffer: the transpose of `scaled`.
    scaled_t: DMatrix<f64>,
    /// Reused `n x d` buffer: weighted or whitened residuals.
    scaled: DMatrix<f64>,
    /// Reused `n x M` buffer: log joint densities of the E-step.
    log_r: DMatrix<f64>,
}

fn column_variances(m: &DMatrix<f64>) -> DVector<f64> {
    let n = m.nrows().max(1) as f64;
    DVector::from_iterator(
        m.ncols(),
        m.column_iter().map(|c| {
            let mean = c.sum() / n;
            (c.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).max(1e-12)
        }),
    )
}

fn min_column_variance(m: &DMatrix<f64>) -> f64 {
    column_variances(m).min()
}

/// Floor of the style covariances, relative to the smallest style variance.
const THETA_FLOOR: f64 = 1e-3;

/// [`floor_covariance`] with a floor per dimension: the covariance nearest `s` (in
/// likelihood) that is at least `diag(floor)`, found in the coordinates scaled by
/// `floor^-1/2`, where the constraint becomes "no eigenvalue below 1".
fn floor_covariance_per_dimension(s: DMatrix<f64>, floor: &DVector<f64>) -> DMatrix<f64> {
    let root = floor.map(f64::sqrt);
    let scaled = DMatrix::from_fn(s.nrows(), s.ncols(), |i, j| s[(i, j)] / (root[i] * root[j]));
    let clipped = floor_covariance(scaled, 1.0);
    DMatrix::from_fn(s.nrows(), s.ncols(), |i, j| {
        clipped[(i, j)] * root[i] * root[j]
    })
}

/// The covariance nearest `s` (in likelihood) whose eigenvalues are all at least `floor`:
/// the exact maximiser of the M-step under that constraint, so EM stays monotone.
fn floor_covariance(s: DMatrix<f64>, floor: f64) -> DMatrix<f64> {
    let d = s.nrows();
    let s = (&s + s.transpose()) * 0.5;
    if Cholesky::new(&s - DMatrix::identity(d, d) * floor).is_some() {
        return s;
    }
    // The eigen solver never converges on non-finite input: fall back to the floor.
    if !s.iter().all(|v| v.is_finite()) {
        return DMatrix::identity(d, d) * floor;
    }
    let eig = s.symmetric_eigen();
    let clipped = eig.eigenvalues.map(|v| v.max(floor));
    &eig.eigenvectors * DMatrix::from_diagonal(&clipped) * eig.eigenvectors.transpose()
}

impl<'a> Em<'a> {
    fn new(data: &'a Data<'a>, kind: FitKind, m: usize, options: &EmOptions, seed: u64) -> Self {
        let n = data.x.nrows();
        let s = data.theta.ncols();
        let omega = DMatrix::from_fn(
            n,
            s + 1,
            |i, j| if j < s { data.theta[(i, j)] } else { 1.0 },
        );
        let resp = initial_responsibilities(data, m, seed);
        Em {
            data,
            kind,
            xt: data.x.transpose(),
            omega_t: omega.transpose(),
            omega,
            resp,
            components: Vec::with_capacity(m),
            residuals: Vec::with_capacity(m),
            form: options.form,
            floor: column_variances(data.x) * options.floor.max(1e-12),
            theta_floor: THETA_FLOOR * min_column_variance(data.theta),
            history: Vec::new(),
            weighted: DMatrix::zeros(n, s + 1),
            scaled: DMatrix::zeros(n, data.x.ncols()),
            scaled_t: DMatrix::zeros(data.x.ncols(), n),
            log_r: DMatrix::zeros(n, m),
        }
    }

    /// Weights, linear maps and covariances from the responsibilities. Works in the
    /// buffers of `self` (no `n x d` matrix is allocated per step).
    fn m_step(&mut self) {
        let n = self.data.x.nrows();
        let m = self.resp.ncols();
        let first = self.components.is_empty();
        let d = self.data.x.ncols();
        // Residual scatter summed over components, for a tied covariance.
        let mut pooled = DMatrix::zeros(d, d);
        for l in 0..m {
            let r = self.resp.column(l);
            let nl: f64 = r.sum();
            if nl < 1e-8 && !first {
                // An empty component keeps its parameters; only its weight follows.
                self.components[l].alpha = nl / n as f64;
                continue;
            }
            let nl = nl.max(1e-300);
            self.weighted.copy_from(&self.omega);
            for mut c in self.weighted.column_iter_mut() {
                c.component_mul_assign(&r);
            }
            let a = &self.xt * &self.weighted;
            let b = &self.omega_t * &self.weighted;
            let z = match b.clone().cholesky() {
                Some(ch) => ch.solve(&a.transpose()).transpose(),
                // The SVD behind the pseudo-inverse never converges on non-finite input.
                None if !(a.iter().chain(b.iter()).all(|v| v.is_finite())) => {
                    DMatrix::zeros(a.nrows(), b.nrows())
                }
                None => {
                    let k = b.nrows();
                    let pinv = b
                        .pseudo_inverse(1e-12)
                        .unwrap_or_else(|_| DMatrix::zeros(k, k));
                    a * pinv
                }
            };
            if first {
                self.residuals.push(DMatrix::zeros(n, d));
            }
            let residual = &mut self.residuals[l];
            residual.copy_from(self.data.x);
            residual.gemm(-1.0, &self.omega, &z.transpose(), 1.0);
            self.scaled.copy_from(residual);
            let root = r.map(f64::sqrt);
            for mut c in self.scaled.column_iter_mut() {
                c.component_mul_assign(&root);
            }
            self.scaled.transpose_to(&mut self.scaled_t);
            let scatter = &self.scaled_t * &self.scaled;
            let cov = match self.form {
                CovarianceForm::Full => floor_covariance_per_dimension(scatter / nl, &self.floor),
                CovarianceForm::Diagonal => DMatrix::from_diagonal(
                    &(scatter.diagonal() / nl).zip_map(&self.floor, f64::max),
                ),
                CovarianceForm::Tied => {
                    pooled += &scatter;
                    scatter / nl
                }
            };
            let (theta_mean, theta_cov) = if self.kind == FitKind::Joint {
                let t = self.data.theta;
                let mean = t.tr_mul(&r) / nl;
                let s = t.ncols();
                let mut c = DMatrix::zeros(s, s);
                for (i, &ri) in r.iter().enumerate() {
                    for a in 0..s {
                        let da = t[(i, a)] - mean[a];
                        for b in 0..=a {
                            c[(a, b)] += ri * da * (t[(i, b)] - mean[b]);
                        }
                    }
                }
                for a in 0..s {
                    for b in 0..a {
                        c[(b, a)] = c[(a, b)];
                    }
                }
                (Some(mean), Some(floor_covariance(c / nl, self.theta_floor)))
            } else {
                (None, None)
            };
            let component = Component {
                alpha: nl / n as f64,
                z,
                cov,
                theta_mean,
                theta_cov,
            };
            if first {
                self.components.push(component);
            } else {
                self.components[l] = component;
            }
        }
        if self.form == CovarianceForm::Tied {
            let shared = floor_covariance_per_dimension(pooled / n as f64, &self.floor);
            for c in &mut self.components {
                c.cov.clone_from(&shared);
            }
        }
    }

    /// Responsibilities from the current parameters; returns the log-likelihood.
    fn e_step(&mut self) -> f64 {
        let n = self.data.x.nrows();
        let m = self.components.len();
        let s = self.data.theta.ncols();
        for l in 0..m {
            let c = &self.components[l];
            let g = Gaussian::new(c.cov.clone());
            self.residuals[l].mul_to(&g.whiten.transpose(), &mut self.scaled);
            let base = c.alpha.max(1e-300).ln() + g.log_norm;
            let mut column = self.log_r.column_mut(l);
            column.fill(base);
            for w in self.scaled.column_iter() {
                for (v, wi) in column.iter_mut().zip(w.iter()) {
                    *v -= 0.5 * wi * wi;
                }
            }
            if let (Some(mean), Some(cov)) = (&c.theta_mean, &c.theta_cov) {
                let tg = Gaussian::new(cov.clone());
                let t = self.data.theta;
                for (i, v) in column.iter_mut().enumerate() {
                    let mut quad = 0.0;
                    for a in 0..s {
                        let mut u = 0.0;
                        for b in 0..=a {
                            u += tg.whiten[(a, b)] * (t[(i, b)] - mean[b]);
                        }
                        quad += u * u;
                    }
                    *v += tg.log_norm - 0.5 * quad;
                }
            }
        }
        let mut total = 0.0;
        let mut row = [0.0; MAX_COMPONENTS];
        let row = &mut row[..m];
        for i in 0..n {
            for (l, v) in row.iter_mut().enumerate() {
                *v = self.log_r[(i, l)];
            }
            let lse = log_sum_exp(row);
            total += lse;
            for (l, v) in row.iter().enumerate() {
                self.resp[(i, l)] = (v - lse).exp();
            }
        }
        self.history.push(total);
        total
    }

    /// Runs up to `steps` EM steps; stops early when converged.
    fn run(&mut self, steps: usize, tolerance: f64) -> f64 {
        let n = self.data.x.nrows() as f64;
        let mut last = self.history.last().copied().unwrap_or(f64::NEG_INFINITY);
        for _ in 0..steps {
            self.m_step();
            let ll = self.e_step();
            let gain = ll - last;
            last = ll;
            if gain.abs() < tolerance * n {
                break;
            }
        }
        last
    }
}

/// Hard initial responsibilities: k-means++ seeds in the standardised joint space of
/// (x, theta), each sample assigned to its nearest seed, refined by a few Lloyd steps.
fn initial_responsibilities(data: &Data, m: usize, seed: u64) -> DMatrix<f64> {
    let n = data.x.nrows();
    let joint = standardised_joint(data);
    let dims = joint.ncols();
    // Row-major copy: distances below read whole rows.
    let points: Vec<f64> = joint.transpose().as_slice().to_vec();
    let point = |i: usize| &points[i * dims..(i + 1) * dims];
    let distance =
        |a: &[f64], b: &[f64]| -> f64 { a.iter().zip(b).map(|(p, q)| (p - q).powi(2)).sum() };
    let mut rng = seeded_rng(seed);
    let mut centres: Vec<f64> = Vec::with_capacity(m * dims);
    centres.extend_from_slice(point(rng.random_range(0..n)));
    let mut nearest = vec![f64::INFINITY; n];
    while centres.len() < m * dims {
        let last = &centres[centres.len() - dims..];
        for (i, d) in nearest.iter_mut().enumerate() {
            *d = d.min(distance(point(i), last));
        }
        let total: f64 = nearest.iter().sum();
        let mut pick = rng.random::<f64>() * total;
        let mut chosen = n - 1;
        for (i, d) in nearest.iter().enumerate() {
            pick -= d;
            if pick <= 0.0 {
                chosen = i;
                break;
            }
        }
        centres.extend_from_slice(point(chosen));
    }
    let mut assign = vec![0usize; n];
    let mut sums = vec![0.0; m * dims];
    let mut counts = vec![0usize; m];
    for _ in 0..5 {
        for (i, a) in assign.iter_mut().enumerate() {
            let p = point(i);
            *a = (0..m)
                .map(|l| (l, distance(p, &centres[l * dims..(l + 1) * dims])))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map_or(0, |(l, _)| l);
        }
        sums.fill(0.0);
        counts.fill(0);
        for (i, &a) in assign.iter().enumerate() {
            counts[a] += 1;
            for (s, v) in sums[a * dims..(a + 1) * dims].iter_mut().zip(point(i)) {
                *s += v;
            }
        }
        for l in 0..m {
            if counts[l] > 0 {
                for (c, s) in centres[l * dims..(l + 1) * dims]
                    .iter_mut()
                    .zip(&sums[l * dims..(l + 1) * dims])
                {
                    *c = s / counts[l] as f64;
                }
            }
        }
    }
    DMatrix::from_fn(n, m, |i, l| if assign[i] == l { 1.0 } else { 0.0 })
}

fn standardised_joint(data: &Data) -> DMatrix<f64> {
    let n = data.x.nrows();
    let (d, s) = (data.x.ncols(), data.theta.ncols());
    let mut joint = DMatrix::zeros(n, d + s);
    joint.columns_mut(0, d).copy_from(data.x);
    joint.columns_mut(d, s).copy_from(data.theta);
    for mut c in joint.column_iter_mut() {
        let mean = c.sum() / n as f64;
        let sd = (c.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        let sd = if sd > 1e-12 { sd } else { 1.0 };
        c.apply(|v| *v = (*v - mean) / sd);
    }
    joint
}

/// Fits an `m`-component mixture by EM with seeded restarts.
pub fn fit(data: &Data, kind: FitKind, m: usize, options: &EmOptions) -> Pgmm {
    let m = m.clamp(1, MAX_COMPONENTS.min(data.x.nrows().max(1)));
    let restarts = if m == 1 { 1 } else { options.restarts.max(1) };
    let mut best: Option<Em> = None;
    for r in 0..restarts {
        let mut em = Em::new(data, kind, m, options, options.seed.wrapping_add(r as u64));
        let ll = em.run(options.probe_iterations.max(1), options.tolerance);
        if best
            .as_ref()
            .is_none_or(|b| ll > *b.history.last().unwrap_or(&f64::NEG_INFINITY))
        {
            best = Some(em);
        }
    }
    let mut em = best.unwrap_or_else(|| Em::new(data, kind, m, options, options.seed));
    let steps = options.max_iterations.saturating_sub(em.history.len());
    let ll = em.run(steps, options.tolerance);
    let mut model = Pgmm::from_components(kind, options.form, em.components, ll, data.x.nrows())
        .with_gate_bandwidth(GATE_BANDWIDTH);
    model.history = em.history;
    model
}
