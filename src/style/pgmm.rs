//! The parametric Gaussian mixture `P(x|theta) = sum_l alpha_l N(x; W_l theta + b_l, Sigma_l)`
//! (paper B, eq. 1), fitted by EM, with full, diagonal or tied (shared) covariances.
//!
//! Two fits: [`FitKind::Conditional`] maximises the paper's `log P(X | Theta)`;
//! [`FitKind::Joint`] also gives each component a Gaussian over theta, `N(theta; m_l, C_l)`,
//! and maximises `log P(X, Theta)`, so that synthesis can blend components by the gate
//! `p(l | theta)` ([`Synthesis::Gated`]) instead of always using the heaviest component
//! ([`Synthesis::Paper`]). Matrices in (PCA coordinates and style values), a [`Pgmm`] out;
//! synthesis allocates nothing.

use nalgebra::{Cholesky, DMatrix, DVector};
use rand::RngExt;

use crate::seeded_rng::seeded_rng;

/// Largest number of components a model may have (synthesis keeps gates on the stack).
pub const MAX_COMPONENTS: usize = 64;

/// Largest number of style dimensions whose extrapolation gated synthesis limits.
pub const MAX_STYLE_DIMS: usize = 8;

/// How far (in standard deviations of a component's Gaussian over theta) gated synthesis
/// lets a component's linear map extrapolate.
pub const EXTRAPOLATION_LIMIT: f64 = 2.5;

/// Gate bandwidth of fitted models (see [`Pgmm::with_gate_bandwidth`]). Measured with
/// `inbetween style eval --holdout --every-candidate` on both shared takes (every fourth
/// one-second block held out): with the fitted posterior as the gate (0) the largest jump
/// along the smooth style ellipse was 2.4-23 times the median jump for M >= 2; at 0.3 it was
/// still 3.3-9 on the boxer; at 0.6 at most 3.35 on all 46 mixtures (2 above 3), while the
/// held-out plausibility of the mixtures stayed within a few percent.
pub const GATE_BANDWIDTH: f64 = 0.6;

/// Which likelihood EM maximises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FitKind {
    /// The paper's conditional likelihood `P(X | Theta)`; only [`Synthesis::Paper`] applies.
    Conditional,
    /// The joint likelihood `P(X, Theta)` with a Gaussian over theta per component.
    Joint,
}

/// The shape of the pose covariances `Sigma_l`: a full matrix per component overfits
/// strongly autocorrelated motion capture, so model selection also chooses among simpler
/// forms.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CovarianceForm {
    /// A full `d x d` covariance per component.
    Full,
    /// A diagonal covariance per component.
    Diagonal,
    /// One full covariance shared by all components.
    Tied,
}

impl CovarianceForm {
    /// Every form, in the order tables list them.
    pub const ALL: [CovarianceForm; 3] = [
        CovarianceForm::Full,
        CovarianceForm::Diagonal,
        CovarianceForm::Tied,
    ];

    /// The name in tables and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            CovarianceForm::Full => "full",
            CovarianceForm::Diagonal => "diagonal",
            CovarianceForm::Tied => "tied",
        }
    }

    /// Parses a name written by [`CovarianceForm::name`].
    pub fn parse(name: &str) -> Option<Self> {
        CovarianceForm::ALL
            .into_iter()
            .find(|f| f.name() == name.trim())
    }

    /// Free parameters of the pose covariances of `m` components in `d` dimensions.
    pub fn parameters(self, m: usize, d: usize) -> usize {
        match self {
            CovarianceForm::Full => m * d * (d + 1) / 2,
            CovarianceForm::Diagonal => m * d,
            CovarianceForm::Tied => d * (d + 1) / 2,
        }
    }
}

/// How a pose is synthesised from a style value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Synthesis {
    /// Paper eq. 15: `x = W_l* theta + b_l*`, `l* = argmax_l alpha_l` (ignores theta when
    /// choosing the component).
    Paper,
    /// `x = sum_l p(l | theta) (W_l theta + b_l)`: smooth along any style curve.
    Gated,
}

/// EM settings.
#[derive(Clone, Copy, Debug)]
pub struct EmOptions {
    /// Number of seeded initialisations; each runs [`EmOptions::probe_iterations`] steps and
    /// the best is run to convergence.
    pub restarts: usize,
    /// EM steps given to each restart before the best is chosen.
    pub probe_iterations: usize,
    /// Most EM steps of the chosen restart.
    pub max_iterations: usize,
    /// Stop when the log-likelihood gains less than this per sample in one step.
    pub tolerance: f64,
    /// Covariance floor per pose dimension, relative to that dimension's variance in the
    /// training data: every pose covariance is kept at or above `floor` times the diagonal
    /// of those variances (in coordinates scaled by the data's standard deviations, no
    /// eigenvalue below `floor`). A large floor keeps a component from shrinking onto a few
    /// nearly identical frames; model selection chooses it ([`crate::style::select`]).
    pub floor: f64,
    /// Seed of the first restart (restart `r` uses `seed + r`).
    pub seed: u64,
    /// The shape of the pose covariances.
    pub form: CovarianceForm,
}

impl Default for EmOptions {
    fn default() -> Self {
        EmOptions {
            restarts: 4,
            probe_iterations: 8,
            max_iterations: 200,
            tolerance: 1e-5,
            floor: 1e-3,
            seed: 1,
            form: CovarianceForm::Full,
        }
    }
}

/// A Gaussian's normalising constant and whitening factor `L^-1` (`cov = L L^T`).
#[derive(Clone, Debug)]
struct Gaussian {
    whiten: DMatrix<f64>,
    log_norm: f64,
}

impl Gaussian {
    /// From a positive definite covariance (it has been floored, so Cholesky succeeds; a
    /// jitter is added if rounding makes it fail).
    fn new(cov: DMatrix<f64>) -> Self {
        let d = cov.nrows();
        let mut jitter = 0.0;
        let chol = loop {
            let c = &cov + DMatrix::identity(d, d) * jitter;
            if let Some(ch) = Cholesky::new(c) {
                break ch;
            }
            jitter = if jitter == 0.0 {
                1e-12 * (cov.trace() / d as f64).abs().max(1e-300)
            } else {
                jitter * 10.0
            };
        };
        let l = chol.l();
        let log_det: f64 = 2.0 * l.diagonal().iter().map(|v| v.ln()).sum::<f64>();
        let whiten = l
            .solve_lower_triangular(&DMatrix::identity(d, d))
            .unwrap_or_else(|| DMatrix::identity(d, d));
        Gaussian {
            whiten,
            log_norm: -0.5 * (d as f64 * (2.0 * std::f64::consts::PI).ln() + log_det),
        }
    }
}

/// One mixture component.
#[derive(Clone, Debug)]
pub struct Component {
    /// Mixing weight `alpha_l`.
    pub alpha: f64,
    /// `Z_l = [W_l, b_l]`, `d x (s + 1)`.
    pub z: DMatrix<f64>,
    /// `Sigma_l`.
    pub cov: DMatrix<f64>,
    /// Mean of the Gaussian over theta (joint fits only).
    pub theta_mean: Option<DVector<f64>>,
    /// Covariance of the Gaussian over theta (joint fits only).
    pub theta_cov: Option<DMatrix<f64>>,
}

/// A fitted mixture, ready to synthesise.
#[derive(Clone, Debug)]
pub struct Pgmm {
    /// What EM maximised.
    pub kind: FitKind,
    /// The shape of the pose covariances.
    pub form: CovarianceForm,
    /// The components.
    pub components: Vec<Component>,
    /// Log-likelihood of the training data at the end of EM.
    pub log_likelihood: f64,
    /// Number of training samples.
    pub samples: usize,
    /// Log-likelihood after each EM step of the chosen restart.
    pub history: Vec<f64>,
    pose: Vec<Gaussian>,
    theta: Vec<Option<Gaussian>>,
    /// The Gaussians over theta the gate uses: `theta`'s widened by the gate bandwidth.
    gate: Vec<Option<Gaussian>>,
    /// Gate bandwidth, in standard deviations of all the training style values.
    pub gate_bandwidth: f64,
    /// `Z_l` row-major, for synthesis without allocation.
    z_rows: Vec<Vec<f64>>,
    heaviest: usize,
}

impl Pgmm {
    /// Builds a model from components (as fitted or loaded from a model file).
    pub fn from_components(
        kind: FitKind,
        form: CovarianceForm,
        components: Vec<Component>,
        log_likelihood: f64,
        samples: usize,
    ) -> Self {
        let pose = components
            .iter()
            .map(|c| Gaussian::new(c.cov.clone()))
            .collect();
        let theta: Vec<Option<Gaussian>> = components
            .iter()
            .map(|c| c.theta_cov.clone().map(Gaussian::new))
            .collect();
        let z_rows = components
            .iter()
            .map(|c| c.z.transpose().as_slice().to_vec())
            .collect();
        let heaviest = components
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.alpha.total_cmp(&b.1.alpha))
            .map_or(0, |(i, _)| i);
        Pgmm {
            kind,
            form,
            components,
            log_likelihood,
            samples,
            history: Vec::new(),
            pose,
            gate: theta.clone(),
            theta,
            gate_bandwidth: 0.0,
            z_rows,
            heaviest,
        }
    }

    /// The same model with gates whose Gaussians over theta are widened by `h^2` times the
    /// covariance of all the training style values: each gate then changes over at least
    /// about `h` standard deviations of the style, so synthesis stays smooth along any style
    /// curve and a held-out style value between components is not given to one of them
    /// alone. `h = 0` is the fitted mixture's own posterior `p(l | theta)`.
    pub fn with_gate_bandwidth(mut self, h: f64) -> Self {
        let h = if h.is_finite() { h.max(0.0) } else { 0.0 };
        self.gate_bandwidth = h;
        let Some(spread) = self.style_covariance() else {
            return self;
        };
        self.gate = self
            .components
            .iter()
            .map(|c| {
                c.theta_cov
                    .as_ref()
                    .map(|cov| Gaussian::new(cov + &spread * (h * h)))
            })
            .collect();
        self
    }

    /// Covariance of the mixture's distribution over theta (joint fits only).
    fn style_covariance(&self) -> Option<DMatrix<f64>> {
        let s = self.style_dims();
        let mut mean = DVector::zeros(s);
        let mut second = DMatrix::zeros(s, s);
        for c in &self.components {
            let (m, cov) = (c.theta_mean.as_ref()?, c.theta_cov.as_ref()?);
            mean += m * c.alpha;
            second += (cov + m * m.transpose()) * c.alpha;
        }
        let total: f64 = self.components.iter().map(|c| c.alpha).sum();
        if total <= 0.0 {
            return None;
        }
        let mean = mean / total;
        Some(second / total - &mean * mean.transpose())
    }

    /// Pose dimensions `d`.
    pub fn pose_dims(&self) -> usize {
        self.components[0].z.nrows()
    }

    /// Style dimensions `s`.
    pub fn style_dims(&self) -> usize {
        self.components[0].z.ncols() - 1
    }

    /// Free parameters (DESIGN 4.7): `M d (s+1) + M - 1` plus the pose covariances'
    /// ([`CovarianceForm::parameters`]: `M d (d+1)/2` when full), plus `M [s + s (s+1)/2]`
    /// for a joint fit.
    pub fn free_parameters(
        kind: FitKind,
        form: CovarianceForm,
        m: usize,
        d: usize,
        s: usize,
    ) -> usize {
        let mut k = m * d * (s + 1) + form.parameters(m, d) + m - 1;
        if kind == FitKind::Joint {
            k += m * (s + s * (s + 1) / 2);
        }
        k
    }

    /// Whether `mode` can be used with this fit (gating needs Gaussians over theta).
    pub fn supports(&self, mode: Synthesis) -> bool {
        mode == Synthesis::Paper || self.kind == FitKind::Joint
    }

    /// The gate `p(l | theta)` written into `gates` (length `components`).
    fn gates(&self, theta: &[f64], gates: &mut [f64]) {
        let mut best = f64::NEG_INFINITY;
        for (l, g) in gates.iter_mut().enumerate() {
            let c = &self.components[l];
            *g = c.alpha.ln()
                + match (&self.gate[l], &c.theta_mean) {
                    (Some(gauss), Some(mean)) => log_density_at(gauss, mean.as_slice(), theta),
                    _ => 0.0,
                };
            best = best.max(*g);
        }
        let mut sum = 0.0;
        for g in gates.iter_mut() {
            *g = (*g - best).exp();
            sum += *g;
        }
        for g in gates.iter_mut() {
            *g /= sum;
        }
    }

    /// The pose coordinates for style value `theta`, written to `x` (length `d`).
    /// Allocates nothing. [`Synthesis::Gated`] on a conditional fit falls back to the paper's
    /// rule (check [`Pgmm::supports`] first to avoid that).
    ///
    /// Gated synthesis also keeps each component's linear map from extrapolating: the style
    /// value a component sees is pulled back radially to [`EXTRAPOLATION_LIMIT`] standard
    /// deviations of its Gaussian over theta (continuous, so curves stay smooth). Far from
    /// the training data a linear map of exponential maps otherwise twists joints into
    /// poses no body can make.
    pub fn synthesise(&self, theta: &[f64], mode: Synthesis, x: &mut [f64]) {
        let s = self.style_dims();
        let add = |l: usize, weight: f64, theta: &[f64], x: &mut [f64]| {
            for (xi, row) in x.iter_mut().zip(self.z_rows[l].chunks_exact(s + 1)) {
                let mut v = row[s];
                for (w, t) in row[..s].iter().zip(theta) {
                    v += w * t;
                }
                *xi += weight * v;
            }
        };
        x.fill(0.0);
        if mode == Synthesis::Paper || self.kind == FitKind::Conditional {
            add(self.heaviest, 1.0, theta, x);
            return;
        }
        let mut gates = [0.0; MAX_COMPONENTS];
        let gates = &mut gates[..self.components.len()];
        self.gates(theta, gates);
        let mut pulled = [0.0; MAX_STYLE_DIMS];
        for (l, &g) in gates.iter().enumerate() {
            if g <= 1e-12 {
                continue;
            }
            match (&self.theta[l], &self.components[l].theta_mean) {
                (Some(gauss), Some(mean)) if s <= MAX_STYLE_DIMS => {
                    let mut r2 = 0.0;
                    for i in 0..s {
                        let mut u = 0.0;
                        for j in 0..=i {
                            u += gauss.whiten[(i, j)] * (theta[j] - mean[j]);
                        }
                        r2 += u * u;
                    }
                    let r = r2.sqrt();
                    let shrink = if r > EXTRAPOLATION_LIMIT {
                        EXTRAPOLATION_LIMIT / r
                    } else {
                        1.0
                    };
                    for k in 0..s {
                        pulled[k] = mean[k] + shrink * (theta[k] - mean[k]);
                    }
                    add(l, g, &pulled[..s], x);
                }
                _ => add(l, g, theta, x),
            }
        }
    }

    /// `log P(x | theta)`: the mixture with weights `alpha_l` (conditional fit) or
    /// `p(l | theta)` (joint fit). Used for held-out likelihood.
    pub fn log_conditional(&self, x: &[f64], theta: &[f64]) -> f64 {
        let m = self.components.len();
        let mut weights = [0.0; MAX_COMPONENTS];
        let weights = &mut weights[..m];
        if self.kind == FitKind::Joint {
            self.gates(theta, weights);
        } else {
            for (w, c) in weights.iter_mut().zip(&self.components) {
                *w = c.alpha;
            }
        }
        let mut mean = vec![0.0; self.pose_dims()];
        let terms: Vec<f64> = (0..m)
            .map(|l| {
                mean.fill(0.0);
                let s = self.style_dims();
                for (mi, row) in mean.iter_mut().zip(self.z_rows[l].chunks_exact(s + 1)) {
                    *mi = row[s] + row[..s].iter().zip(theta).map(|(w, t)| w * t).sum::<f64>();
                }
                weights[l].ln() + log_density_at(&self.pose[l], &mean, x)
            })
            .collect();
        log_sum_exp(&terms)
    }
}

fn log_density_at(g: &Gaussian, mean: &[f64], at: &[f64]) -> f64 {
    let d = mean.len();
    let mut quad = 0.0;
    for i in 0..d {
        let mut v = 0.0;
        for j in 0..=i {
            v += g.whiten[(i, j)] * (at[j] - mean[j]);
        }
        quad += v * v;
    }
    g.log_norm - 0.5 * quad
}

fn log_sum_exp(v: &[f64]) -> f64 {
    let m = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !m.is_finite() {
        return m;
    }
    m + v.iter().map(|x| (x - m).exp()).sum::<f64>().ln()
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use rand_distr::{Distribution, StandardNormal};

    struct Truth {
        alpha: [f64; 3],
        w: [[f64; 3]; 3],
        b: [[f64; 3]; 3],
        theta_mean: [f64; 3],
        sd: f64,
    }

    const TRUTH: Truth = Truth {
        alpha: [0.5, 0.3, 0.2],
        w: [[1.0, -0.5, 0.0], [0.0, 2.0, 1.0], [-1.0, 0.0, 0.5]],
        b: [[0.0, 0.0, 0.0], [3.0, 0.0, -1.0], [0.0, 3.0, 2.0]],
        theta_mean: [-1.5, 0.0, 1.5],
        sd: 0.1,
    };

    /// Samples (x, theta) from the known 3-component PGMM (d = 3, s = 1); theta of each
    /// component is N(theta_mean_l, 0.7^2).
    fn sample(n: usize, seed: u64) -> (DMatrix<f64>, DMatrix<f64>) {
        let mut rng = seeded_rng(seed);
        let mut x = DMatrix::zeros(n, 3);
        let mut theta = DMatrix::zeros(n, 1);
        for i in 0..n {
            let u: f64 = rng.random();
            let l = if u < TRUTH.alpha[0] {
                0
            } else if u < TRUTH.alpha[0] + TRUTH.alpha[1] {
                1
            } else {
                2
            };
            let z: f64 = StandardNormal.sample(&mut rng);
            let t = TRUTH.theta_mean[l] + 0.7 * z;
            theta[(i, 0)] = t;
            for k in 0..3 {
                let e: f64 = StandardNormal.sample(&mut rng);
                x[(i, k)] = TRUTH.w[l][k] * t + TRUTH.b[l][k] + TRUTH.sd * e;
            }
        }
        (x, theta)
    }

    fn check_recovery(model: &Pgmm) {
        for l in 0..3 {
            // Match by the intercept, which separates the components.
            let c = model
                .components
                .iter()
                .min_by(|a, b| {
                    let da: f64 = (0..3).map(|k| (a.z[(k, 1)] - TRUTH.b[l][k]).powi(2)).sum();
                    let db: f64 = (0..3).map(|k| (b.z[(k, 1)] - TRUTH.b[l][k]).powi(2)).sum();
                    da.total_cmp(&db)
                })
                .unwrap();
            assert!(
                (c.alpha - TRUTH.alpha[l]).abs() < 0.04,
                "alpha {l}: {}",
                c.alpha
            );
            for k in 0..3 {
                assert!(
                    (c.z[(k, 0)] - TRUTH.w[l][k]).abs() < 0.05,
                    "W {l},{k}: {}",
                    c.z
                );
                assert!(
                    (c.z[(k, 1)] - TRUTH.b[l][k]).abs() < 0.08,
                    "b {l},{k}: {}",
                    c.z
                );
                let sd = c.cov[(k, k)].sqrt();
                assert!((sd - TRUTH.sd).abs() < 0.02, "sd {l},{k}: {sd}");
            }
            if let Some(m) = &c.theta_mean {
                assert!(
                    (m[0] - TRUTH.theta_mean[l]).abs() < 0.15,
                    "theta mean {l}: {m}"
                );
            }
        }
    }

    #[test]
    fn block_cross_validation_picks_three_components_and_recovers_them() {
        let (x, theta) = sample(1500, 7);
        let data = Data {
            x: &x,
            theta: &theta,
        };
        // Independent samples: 50 a "second".
        let frames: Vec<usize> = (0..1500).collect();
        let folds = crate::style::select::hv_block_folds(&frames, 50).unwrap();
        let rows = |m: &DMatrix<f64>, rows: &[usize]| {
            DMatrix::from_fn(rows.len(), m.ncols(), |i, j| m[(rows[i], j)])
        };
        let fold_data: Vec<_> = folds
            .iter()
            .map(|f| crate::style::select::FoldData {
                x: rows(&x, &f.train),
                theta: rows(&theta, &f.train),
                test_x: rows(&x, &f.test),
                test_theta: rows(&theta, &f.test),
            })
            .collect();
        for kind in [FitKind::Conditional, FitKind::Joint] {
            let options = EmOptions::default();
            let search = crate::style::select::Search {
                kind,
                max_m: 5,
                forms: &[CovarianceForm::Full],
                floors: &[options.floor],
                em: options,
                threads: 2,
            };
            let sel = crate::style::select::cross_validate(
                &fold_data,
                3,
                &search,
                None,
                &crate::style::select::Quiet,
            );
            let lls: Vec<f64> = sel.rows.iter().map(|r| r.heldout_log_likelihood).collect();
            assert_eq!(sel.best().m, 3, "{kind:?}: held-out {lls:?}");
            check_recovery(&fit(&data, kind, 3, &options));
        }
    }

    #[test]
    fn diagonal_and_tied_forms_fit_their_shapes() {
        let (x, theta) = sample(900, 5);
        let data = Data {
            x: &x,
            theta: &theta,
        };
        for form in [CovarianceForm::Diagonal, CovarianceForm::Tied] {
            let options = EmOptions {
                form,
                ..EmOptions::default()
            };
            let model = fit(&data, FitKind::Joint, 3, &options);
            assert_eq!(model.form, form);
            for c in &model.components {
                if form == CovarianceForm::Diagonal {
                    assert_eq!(c.cov[(0, 1)], 0.0);
                } else {
                    assert_eq!(c.cov, model.components[0].cov);
                }
            }
            // The truth has isotropic noise shared by all components: both forms recover it.
            check_recovery(&model);
        }
    }

    #[test]
    fn log_likelihood_never_decreases() {
        let (x, theta) = sample(600, 11);
        let data = Data {
            x: &x,
            theta: &theta,
        };
        for kind in [FitKind::Conditional, FitKind::Joint] {
            for m in [2, 3, 5] {
                let options = EmOptions {
                    tolerance: 0.0,
                    max_iterations: 60,
                    restarts: 2,
                    ..EmOptions::default()
                };
                let model = fit(&data, kind, m, &options);
                assert!(
                    model.history.len() >= 30,
                    "{kind:?} M={m}: ran {}",
                    model.history.len()
                );
                for w in model.history.windows(2) {
                    assert!(
                        w[1] >= w[0] - 1e-9 * w[0].abs(),
                        "{kind:?} M={m}: {} -> {}",
                        w[0],
                        w[1]
                    );
                }
            }
        }
    }

    #[test]
    fn gated_synthesis_follows_the_component_of_the_style_value() {
        let (x, theta) = sample(1500, 3);
        let data = Data {
            x: &x,
            theta: &theta,
        };
        let model = fit(&data, FitKind::Joint, 3, &EmOptions::default()).with_gate_bandwidth(0.0);
        let mut out = [0.0; 3];
        // theta = -2.5 lies in component 0's range only: x ~ W_0 theta + b_0.
        model.synthesise(&[-2.5], Synthesis::Gated, &mut out);
        for k in 0..3 {
            let want = TRUTH.w[0][k] * -2.5 + TRUTH.b[0][k];
            assert!((out[k] - want).abs() < 0.1, "{out:?}");
        }
        // The paper's rule always uses the heaviest component (0 here).
        model.synthesise(&[2.5], Synthesis::Paper, &mut out);
        assert!(
            (out[0] - (TRUTH.w[0][0] * 2.5 + TRUTH.b[0][0])).abs() < 0.1,
            "{out:?}"
        );
    }

    #[test]
    fn gate_bandwidth_spreads_the_switch_between_components() {
        let (x, theta) = sample(1500, 3);
        let data = Data {
            x: &x,
            theta: &theta,
        };
        let fitted = fit(&data, FitKind::Joint, 3, &EmOptions::default());
        let largest_step = |model: &Pgmm| {
            let (mut prev, mut out, mut largest) = ([0.0; 3], [0.0; 3], 0.0f64);
            for i in 0..=600 {
                model.synthesise(&[-3.0 + 0.01 * i as f64], Synthesis::Gated, &mut out);
                if i > 0 {
                    let step: f64 = (0..3).map(|k| (out[k] - prev[k]).powi(2)).sum();
                    largest = largest.max(step.sqrt());
                }
                prev = out;
            }
            largest
        };
        let sharp = largest_step(&fitted.clone().with_gate_bandwidth(0.0));
        let smooth = largest_step(&fitted.with_gate_bandwidth(GATE_BANDWIDTH));
        assert!(smooth < 0.7 * sharp, "largest step {smooth} vs {sharp}");
    }

    #[test]
    fn free_parameters_follow_the_design_formula() {
        use CovarianceForm::{Diagonal, Full, Tied};
        let k = Pgmm::free_parameters;
        assert_eq!(k(FitKind::Conditional, Full, 1, 2, 1), 2 * 2 + 3);
        assert_eq!(k(FitKind::Conditional, Full, 3, 20, 2), 3 * (60 + 210) + 2);
        assert_eq!(
            k(FitKind::Joint, Full, 3, 20, 2),
            3 * (60 + 210) + 2 + 3 * 5
        );
        assert_eq!(
            k(FitKind::Conditional, Diagonal, 3, 20, 2),
            3 * (60 + 20) + 2
        );
        assert_eq!(k(FitKind::Conditional, Tied, 3, 20, 2), 3 * 60 + 210 + 2);
    }
}
