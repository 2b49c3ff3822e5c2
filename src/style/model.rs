//! The fitted style model: everything needed to turn a style value into joint positions,
//! plus the training frames (for the style pad's dots and for plausibility scores). Written
//! by `inbetween style fit` as versioned JSON, read by `style eval` and `style play`.

use std::path::Path;

use nalgebra::{DMatrix, DVector, Vector3};

use super::bvh::{Joint, Skeleton};
use super::features::{FeatureCodec, canonical_positions};
use super::fk::{Figure, Pose};
use super::pca::Pca;
use super::pgmm::{self, Component, CovarianceForm, FitKind, Pgmm, Synthesis};
use super::prepared::Prepared;
use super::select::{FLOORS, PoseCv, SelectionRow};
use super::values::StyleKind;
use crate::error::InputError;

/// Model file format version; bumped on any incompatible change.
pub const MODEL_VERSION: u32 = 2;

/// A fitted style model, loaded or freshly fitted (immutable; share it behind an `Arc`).
pub struct StyleModel {
    /// The joint tree (offsets and parents; channels are not needed after fitting).
    pub skeleton: Skeleton,
    /// Feature encoding.
    pub codec: FeatureCodec,
    /// Pose space.
    pub pca: Pca,
    /// Style dimensions, in order.
    pub kinds: Vec<StyleKind>,
    /// The mixture.
    pub pgmm: Pgmm,
    /// The table model selection chose from.
    pub selection: Vec<SelectionRow>,
    /// Style values of the training frames, frame-major.
    pub training_styles: Vec<f64>,
    /// Feature rows of the training frames, frame-major.
    pub training_features: Vec<f64>,
    /// Frames per second of the training file.
    pub fps: usize,
}

impl StyleModel {
    /// Builds the model of `frames` of a prepared file from its PCA and a fitted mixture.
    pub fn new(
        prep: &Prepared,
        frames: &[usize],
        pca: Pca,
        pgmm: Pgmm,
        selection: Vec<SelectionRow>,
    ) -> Self {
        let dims = prep.codec.dims();
        let s = prep.kinds.len();
        let mut skeleton = prep.motion.skeleton.clone();
        for j in &mut skeleton.joints {
            j.channels.clear();
        }
        StyleModel {
            skeleton,
            codec: prep.codec.clone(),
            pca,
            kinds: prep.kinds.clone(),
            pgmm,
            selection,
            training_styles: frames
                .iter()
                .flat_map(|&n| prep.styles[n * s..(n + 1) * s].iter().copied())
                .collect(),
            training_features: frames
                .iter()
                .flat_map(|&n| prep.features[n * dims..(n + 1) * dims].iter().copied())
                .collect(),
            fps: prep.motion.fps(),
        }
    }

    /// Style dimensions.
    pub fn style_dims(&self) -> usize {
        self.kinds.len()
    }

    /// Number of training frames.
    pub fn training_frames(&self) -> usize {
        self.training_styles.len() / self.style_dims().max(1)
    }

    /// The smallest and largest training value of each style dimension.
    pub fn style_ranges(&self) -> Vec<(f64, f64)> {
        let s = self.style_dims();
        (0..s)
            .map(|k| {
                self.training_styles
                    .iter()
                    .skip(k)
                    .step_by(s)
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                        (a.min(v), b.max(v))
                    })
            })
            .collect()
    }

    /// Canonical joint positions (root-relative, heading removed) of every training frame.
    pub fn training_positions(&self) -> Vec<Vec<Vector3<f64>>> {
        let dims = self.codec.dims();
        let mut pose = Pose::rest(&self.skeleton);
        let mut figure = Figure::new(&self.skeleton);
        self.training_features
            .chunks_exact(dims)
            .map(|row| {
                self.codec.decode(&self.skeleton, row, &mut pose);
                let mut out = vec![Vector3::zeros(); self.skeleton.joints.len()];
                canonical_positions(&self.skeleton, &pose, &mut figure, &mut out);
                out
            })
            .collect()
    }

    /// Writes the model as JSON over `path` atomically, through the one safe path for
    /// replacing a user's file ([`crate::atomic_file::write_atomically`]), so a reader
    /// never sees half a file.
    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        let file = ModelFile::from_model(self);
        let text = serde_json::to_string(&file)?;
        crate::atomic_file::write_atomically(path, text.as_bytes())
            .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
        Ok(())
    }

    /// Reads a model file; a malformed or inconsistent file is an [`InputError`].
    pub fn load(path: &Path) -> Result<Self, InputError> {
        let text = crate::input_file::read_text(path)?;
        let file: ModelFile = serde_json::from_str(&text)
            .map_err(|e| InputError::file(path, format!("not a style model file: {e}")))?;
        file.into_model()
            .map_err(|what| InputError::file(path, format!("inconsistent style model: {what}")))
    }
}

/// Per-playback synthesis state: buffers reused every frame, so a synthesis allocates
/// nothing.
pub struct Synthesiser {
    x: Vec<f64>,
    row: Vec<f64>,
    pose: Pose,
    /// World positions of the last synthesised pose.
    pub figure: Figure,
}

impl Synthesiser {
    /// Buffers sized for `model`.
    pub fn new(model: &StyleModel) -> Self {
        Synthesiser {
            x: vec![0.0; model.pca.dims()],
            row: vec![0.0; model.codec.dims()],
            pose: Pose::rest(&model.skeleton),
            figure: Figure::new(&model.skeleton),
        }
    }

    /// Synthesises the pose of style value `theta`; read it from [`Synthesiser::figure`]
    /// (root above the origin, facing +z) or [`Synthesiser::pose`].
    pub fn synthesise(&mut self, model: &StyleModel, theta: &[f64], mode: Synthesis) {
        model.pgmm.synthesise(theta, mode, &mut self.x);
        model.pca.reconstruct(&self.x, &mut self.row);
        model
            .codec
            .decode(&model.skeleton, &self.row, &mut self.pose);
        self.figure.solve(&model.skeleton, &self.pose);
    }

    /// The last synthesised pose.
    pub fn pose(&self) -> &Pose {
        &self.pose
    }
}

#[derive(serde::Serialize, serde::Deserialize)]
struct JointFile {
    name: String,
    parent: Option<usize>,
    offset: [f64; 3],
    end_sites: Vec<[f64; 3]>,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct ComponentFile {
    alpha: f64,
    /// `[W, b]` row-major, `d x (s+1)`.
    z: Vec<f64>,
    /// `Sigma` row-major, `d x d`.
    cov: Vec<f64>,
    theta_mean: Option<Vec<f64>>,
    theta_cov: Option<Vec<f64>>,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct SelectionFile {
    m: usize,
    covariance: CovarianceForm,
    /// Absent in files written before selection tried floors.
    #[serde(default = "default_floor")]
    floor: f64,
    parameters: usize,
    heldout_log_likelihood: f64,
    /// Absent in files written before selection scored poses.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    poses: Option<PoseCvFile>,
    /// Folds the row was scored on; absent (0) in files written before screening.
    #[serde(default)]
    folds: usize,
}

fn default_floor() -> f64 {
    FLOORS[0]
}

#[derive(serde::Serialize, serde::Deserialize)]
struct PoseCvFile {
    error: f64,
    plausibility: f64,
    jump_ratio: f64,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct ModelFile {
    version: u32,
    fps: usize,
    styles: Vec<StyleKind>,
    joints: Vec<JointFile>,
    codec: FeatureCodec,
    pca: Pca,
    fit: FitKind,
    covariance: CovarianceForm,
    gate_bandwidth: f64,
    log_likelihood: f64,
    samples: usize,
    components: Vec<ComponentFile>,
    selection: Vec<SelectionFile>,
    training_styles: Vec<f64>,
    training_features: Vec<f64>,
}

fn v3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

impl ModelFile {
    fn from_model(m: &StyleModel) -> Self {
        ModelFile {
            version: MODEL_VERSION,
            fps: m.fps,
            styles: m.kinds.clone(),
            joints: m
                .skeleton
                .joints
                .iter()
                .map(|j| JointFile {
                    name: j.name.clone(),
                    parent: j.parent,
                    offset: v3(&j.offset),
                    end_sites: j.end_sites.iter().map(v3).collect(),
                })
                .collect(),
            codec: m.codec.clone(),
            pca: m.pca.clone(),
            fit: m.pgmm.kind,
            covariance: m.pgmm.form,
            gate_bandwidth: m.pgmm.gate_bandwidth,
            log_likelihood: m.pgmm.log_likelihood,
            samples: m.pgmm.samples,
            components: m
                .pgmm
                .components
                .iter()
                .map(|c| ComponentFile {
                    alpha: c.alpha,
                    z: c.z.transpose().as_slice().to_vec(),
                    cov: c.cov.as_slice().to_vec(),
                    theta_mean: c.theta_mean.as_ref().map(|v| v.as_slice().to_vec()),
                    theta_cov: c.theta_cov.as_ref().map(|v| v.as_slice().to_vec()),
                })
                .collect(),
            selection: m
                .selection
                .iter()
                .map(|r| SelectionFile {
                    m: r.m,
                    covariance: r.form,
                    floor: r.floor,
                    parameters: r.parameters,
                    heldout_log_likelihood: r.heldout_log_likelihood,
                    poses: r.poses.map(|p| PoseCvFile {
                        error: p.error,
                        plausibility: p.plausibility,
                        jump_ratio: p.jump_ratio,
                    }),
                    folds: r.folds,
                })
                .collect(),
            training_styles: m.training_styles.clone(),
            training_features: m.training_features.clone(),
        }
    }

    fn into_model(self) -> Result<StyleModel, String> {
        if self.version != MODEL_VERSION {
            return Err(format!(
                "version {} (this program reads version {MODEL_VERSION}); fit it again",
                self.version
            ));
        }
        let s = self.styles.len();
        let d = self.pca.dims();
        let features = self.pca.features();
        let n_joints = self.joints.len();
        if s == 0 || d == 0 || n_joints == 0 || self.components.is_empty() {
            return Err("empty styles, joints, PCA or components".into());
        }
        if self.components.len() > pgmm::MAX_COMPONENTS {
            return Err(format!("more than {} components", pgmm::MAX_COMPONENTS));
        }
        if self.codec.joints != n_joints || self.codec.dims() != features {
            return Err("feature size does not match the skeleton".into());
        }
        if self.pca.basis.len() != d * features {
            return Err("PCA basis has the wrong size".into());
        }
        for (i, j) in self.joints.iter().enumerate() {
            if i == 0 && j.parent.is_some() || i > 0 && j.parent.is_none_or(|p| p >= i) {
                return Err(format!("joint {i} `{}` has a bad parent", j.name));
            }
        }
        let mut components = Vec::with_capacity(self.components.len());
        for (l, c) in self.components.into_iter().enumerate() {
            let bad = |what: &str| format!("component {l}: {what}");
            if c.z.len() != d * (s + 1)
                || c.cov.len() != d * d
                || c.alpha.is_nan()
                || c.alpha <= 0.0
            {
                return Err(bad("wrong sizes or weight"));
            }
            let theta = match (c.theta_mean, c.theta_cov) {
                (Some(m), Some(v)) if m.len() == s && v.len() == s * s => {
                    (Some(DVector::from_vec(m)), Some(DMatrix::from_vec(s, s, v)))
                }
                (None, None) if self.fit == FitKind::Conditional => (None, None),
                _ => return Err(bad("Gaussian over style values missing or mis-sized")),
            };
            let cov = DMatrix::from_vec(d, d, c.cov);
            if cov.clone().cholesky().is_none() {
                return Err(bad("covariance is not positive definite"));
            }
            if let Some(tc) = &theta.1
                && tc.clone().cholesky().is_none()
            {
                return Err(bad("style covariance is not positive definite"));
            }
            components.push(Component {
                alpha: c.alpha,
                z: DMatrix::from_row_slice(d, s + 1, &c.z),
                cov,
                theta_mean: theta.0,
                theta_cov: theta.1,
            });
        }
        let frames = self.training_styles.len() / s;
        if frames == 0
            || self.training_styles.len() != frames * s
            || self.training_features.len() != frames * features
        {
            return Err("training frames have the wrong size".into());
        }
        let skeleton = Skeleton {
            joints: self
                .joints
                .into_iter()
                .map(|j| Joint {
                    name: j.name,
                    parent: j.parent,
                    offset: Vector3::from(j.offset),
                    channels: Vec::new(),
                    first_value: 0,
                    end_sites: j.end_sites.into_iter().map(Vector3::from).collect(),
                })
                .collect(),
            values_per_frame: 0,
        };
        Ok(StyleModel {
            skeleton,
            codec: self.codec,
            pca: self.pca,
            kinds: self.styles,
            pgmm: Pgmm::from_components(
                self.fit,
                self.covariance,
                components,
                self.log_likelihood,
                self.samples,
            )
            .with_gate_bandwidth(self.gate_bandwidth),
            selection: self
                .selection
                .into_iter()
                .map(|r| SelectionRow {
                    m: r.m,
                    form: r.covariance,
                    floor: r.floor,
                    parameters: r.parameters,
                    heldout_log_likelihood: r.heldout_log_likelihood,
                    poses: r.poses.map(|p| PoseCv {
                        error: p.error,
                        plausibility: p.plausibility,
                        jump_ratio: p.jump_ratio,
                    }),
                    folds: r.folds,
                    fold_log_likelihoods: Vec::new(),
                })
                .collect(),
            training_styles: self.training_styles,
            training_features: self.training_features,
            fps: self.fps,
        })
    }
}
