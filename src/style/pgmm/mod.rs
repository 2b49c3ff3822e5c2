//! The parametric Gaussian mixture `P(x|theta) = sum_l alpha_l N(x; W_l theta + b_l, Sigma_l)`
//! (paper B, eq. 1), fitted by EM, with full, diagonal or tied (shared) covariances.
//!
//! Two fits: [`FitKind::Conditional`] maximises the paper's `log P(X | Theta)`;
//! [`FitKind::Joint`] also gives each component a Gaussian over theta, `N(theta; m_l, C_l)`,
//! and maximises `log P(X, Theta)`, so that synthesis can blend components by the gate
//! `p(l | theta)` ([`Synthesis::Gated`]) instead of always using the heaviest component
//! ([`Synthesis::Paper`]). Matrices in (PCA coordinates and style values), a [`Pgmm`] out;
//! synthesis allocates nothing.
//!
//! - `gaussian`: one factored Gaussian, its log density, log-sum-exp.
//! - `em`: fitting by EM with seeded restarts ([`fit`]).

use nalgebra::{DMatrix, DVector};

mod em;
mod gaussian;
#[cfg(test)]
mod tests;

pub use em::{Data, fit};
use gaussian::{Gaussian, log_density_at, log_sum_exp};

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
