//! The deformation between two poses of one component: a smooth 2-D displacement field
//! `r(u) = u' - u` fitted to anchor pairs by ERBF regression with RJMCMC (paper A, 4.2).
//!
//! Anchor positions and their correspondences in, a [`DisplacementField`] out: it predicts
//! the Rao-Blackwellised posterior mean displacement and its posterior standard deviation at
//! any points, and carries the chain's diagnostics.

use nalgebra::{DMatrix, Point2, Vector2};

use super::Erbf;
use super::basis::InputPoints;
use super::erbf::{AxisPrior, ErbfFamily, kmeans_kernels};
use super::error::RegressError;
use super::sampler::{Posterior, RegressionData, SamplerDiagnostics, SamplerSettings, sample};

/// Fewest anchors a component may have.
pub const MIN_ANCHORS: usize = 8;

/// Everything the field fit can be told.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FieldSettings {
    /// The chain: lengths, `k_max`, priors, seed.
    pub sampler: SamplerSettings,
    /// The ERBF shape prior.
    pub axes: AxisPrior,
    /// Kernels placed by k-means before the chain starts (paper A, 7.2).
    pub initial_kernels: usize,
}

impl Default for FieldSettings {
    fn default() -> Self {
        FieldSettings {
            sampler: SamplerSettings::default(),
            axes: AxisPrior::default(),
            initial_kernels: 3,
        }
    }
}

/// What the fit did, for the `fit` summary.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldDiagnostics {
    /// The chain's own numbers (mean k, acceptance per move type, noise, time).
    pub sampler: SamplerDiagnostics,
    /// RMS over anchors of `|r_i - mean(u_i)|` (the residual vector's length), pixels.
    pub residual_rms: f64,
    /// Number of anchors fitted.
    pub anchors: usize,
}

/// A fitted displacement field over one component.
#[derive(Debug, Clone)]
pub struct DisplacementField {
    family: ErbfFamily,
    posterior: Posterior<Erbf>,
    /// Affine columns are `[1, (x - origin.x) / scale, (y - origin.y) / scale]`.
    origin: [f64; 2],
    scale: f64,
    diagnostics: FieldDiagnostics,
}

/// Fit the displacement `targets[i] - anchors[i]` as a function of `anchors[i]`.
///
/// Errors (never panics) on fewer than [`MIN_ANCHORS`] anchors, mismatched lengths,
/// non-finite coordinates, collinear anchors and bad settings.
pub fn fit_displacement_field(
    anchors: &[Point2<f64>],
    targets: &[Point2<f64>],
    settings: &FieldSettings,
) -> Result<DisplacementField, RegressError> {
    if anchors.len() != targets.len() {
        return Err(RegressError::Shape(format!(
            "{} anchors but {} targets",
            anchors.len(),
            targets.len()
        )));
    }
    if anchors.len() < MIN_ANCHORS {
        return Err(RegressError::TooFewPoints {
            found: anchors.len(),
            needed: MIN_ANCHORS,
        });
    }
    for (what, points) in [("anchor", anchors), ("target", targets)] {
        if let Some(index) = points
            .iter()
            .position(|p| !(p.x.is_finite() && p.y.is_finite()))
        {
            return Err(RegressError::NonFinite { what, index });
        }
    }
    let (origin, scale) = frame(anchors)?;
    let inputs = to_inputs(anchors);
    let outputs = DMatrix::from_fn(anchors.len(), 2, |i, c| targets[i][c] - anchors[i][c]);
    let data = RegressionData::new(
        inputs.clone(),
        affine_columns(anchors, origin, scale),
        outputs,
    )?;
    let family = ErbfFamily::new(&inputs, scale, settings.axes);
    let mut init_rng = crate::seeded_rng::seeded_rng(settings.sampler.seed ^ 0x6b6d_6561_6e73);
    let initial = kmeans_kernels(&inputs, settings.initial_kernels, &family, &mut init_rng);
    let posterior = sample(&family, &data, &initial, &settings.sampler)?;
    let fitted = posterior.mean(&family, data.inputs(), data.linear())?;
    let sum_sq: f64 = (0..anchors.len())
        .map(|i| {
            (0..2)
                .map(|c| (data.outputs()[(i, c)] - fitted[(i, c)]).powi(2))
                .sum::<f64>()
        })
        .sum();
    let diagnostics = FieldDiagnostics {
        sampler: posterior.diagnostics.clone(),
        residual_rms: (sum_sq / anchors.len() as f64).sqrt(),
        anchors: anchors.len(),
    };
    Ok(DisplacementField {
        family,
        posterior,
        origin,
        scale,
        diagnostics,
    })
}

impl DisplacementField {
    /// Posterior mean displacement at each point.
    pub fn mean(&self, points: &[Point2<f64>]) -> Result<Vec<Vector2<f64>>, RegressError> {
        let values = self.posterior.mean(
            &self.family,
            &to_inputs(points),
            &affine_columns(points, self.origin, self.scale),
        )?;
        Ok(rows_to_vectors(&values))
    }

    /// Posterior standard deviation of each displacement component at each point.
    pub fn std(&self, points: &[Point2<f64>]) -> Result<Vec<Vector2<f64>>, RegressError> {
        let values = self.posterior.std(
            &self.family,
            &to_inputs(points),
            &affine_columns(points, self.origin, self.scale),
        )?;
        Ok(rows_to_vectors(&values))
    }

    /// What the fit did.
    pub fn diagnostics(&self) -> &FieldDiagnostics {
        &self.diagnostics
    }

    /// The distinct kernels visited after burn-in (for debug drawings).
    pub fn kernels(&self) -> &[Erbf] {
        self.posterior.kernels()
    }
}

/// Bounding-box centre and diagonal of the anchors; refuses collinear anchors.
fn frame(anchors: &[Point2<f64>]) -> Result<([f64; 2], f64), RegressError> {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in anchors {
        for c in 0..2 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    let diagonal = (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
    let count = anchors.len() as f64;
    let mean = anchors.iter().fold(Vector2::zeros(), |s, p| s + p.coords) / count;
    let cov = anchors.iter().fold(nalgebra::Matrix2::zeros(), |s, p| {
        let d = p.coords - mean;
        s + d * d.transpose()
    }) / count;
    let eigen = cov.symmetric_eigenvalues();
    let (minor, major) = (eigen.min().max(0.0), eigen.max().max(0.0));
    if diagonal <= 0.0 || minor.sqrt() <= 1e-6 * major.sqrt().max(1e-300) {
        return Err(RegressError::Collinear {
            count: anchors.len(),
            spread: minor.sqrt(),
        });
    }
    Ok(([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])], diagonal))
}

fn to_inputs(points: &[Point2<f64>]) -> InputPoints {
    let values = points.iter().flat_map(|p| [p.x, p.y]).collect();
    InputPoints::from_rows(2, values).expect("two coordinates per point")
}

fn affine_columns(points: &[Point2<f64>], origin: [f64; 2], scale: f64) -> DMatrix<f64> {
    DMatrix::from_fn(points.len(), 3, |i, j| match j {
        0 => 1.0,
        1 => (points[i].x - origin[0]) / scale,
        _ => (points[i].y - origin[1]) / scale,
    })
}

fn rows_to_vectors(values: &DMatrix<f64>) -> Vec<Vector2<f64>> {
    (0..values.nrows())
        .map(|i| Vector2::new(values[(i, 0)], values[(i, 1)]))
        .collect()
}
