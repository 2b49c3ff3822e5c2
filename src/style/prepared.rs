//! A motion-capture take prepared for fitting and scoring: every frame's feature row and
//! style values, and what fits and scores take from them (canonical joint positions of
//! chosen frames, their PCA and PCA coordinates).

use nalgebra::{DMatrix, Vector3};

use super::bvh::Motion;
use super::features::{FeatureCodec, canonical_positions};
use super::fk::{Figure, Pose};
use super::pca::Pca;
use super::values::{BodyJoints, StyleKind, style_values};
use super::vptree::Joints;

/// A motion file prepared for fitting: feature rows and style values of every frame.
pub struct Prepared {
    /// The parsed file.
    pub motion: Motion,
    /// Encodes and decodes feature rows.
    pub codec: FeatureCodec,
    /// Feature rows, frame-major.
    pub features: Vec<f64>,
    /// Style values, frame-major.
    pub styles: Vec<f64>,
    /// The style dimensions.
    pub kinds: Vec<StyleKind>,
}

impl Prepared {
    /// Computes features and style values; fails when the skeleton lacks a joint a style
    /// value needs.
    pub fn new(motion: Motion, kinds: &[StyleKind]) -> Result<Self, String> {
        let body = BodyJoints::find(&motion.skeleton)?;
        let codec = FeatureCodec::new(&motion.skeleton);
        let features = codec.encode_motion(&motion);
        let styles = style_values(&motion, kinds, &body);
        // The BVH parser bounds every value, so this only catches what arithmetic makes of
        // them; a non-finite value would stall the eigen solvers of PCA and EM.
        let frame_of = |values: &[f64], per_frame: usize| {
            values
                .iter()
                .position(|v| !v.is_finite())
                .map(|i| i / per_frame.max(1) + 1)
        };
        if let Some(n) = frame_of(&features, codec.dims()) {
            return Err(format!(
                "frame {n}: its pose features are not finite numbers"
            ));
        }
        if let Some(n) = frame_of(&styles, kinds.len()) {
            return Err(format!(
                "frame {n}: its style values are not finite numbers"
            ));
        }
        Ok(Prepared {
            motion,
            codec,
            features,
            styles,
            kinds: kinds.to_vec(),
        })
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.motion.frame_count()
    }
}

/// Canonical poses of selected frames of a prepared file.
pub fn canonical_frames(prep: &Prepared, frames: &[usize]) -> Vec<Joints> {
    let sk = &prep.motion.skeleton;
    let mut pose = Pose::rest(sk);
    let mut figure = Figure::new(sk);
    frames
        .iter()
        .map(|&n| {
            pose.set_frame(sk, prep.motion.frame(n));
            let mut out = vec![Vector3::zeros(); sk.joints.len()];
            canonical_positions(sk, &pose, &mut figure, &mut out);
            out
        })
        .collect()
}

/// PCA coordinates of the given frames (`n x d`) and their style values (`n x s`).
pub fn training_matrices(
    prep: &Prepared,
    pca: &Pca,
    frames: &[usize],
) -> (DMatrix<f64>, DMatrix<f64>) {
    let dims = prep.codec.dims();
    let s = prep.kinds.len();
    let rows: Vec<f64> = frames
        .iter()
        .flat_map(|&n| prep.features[n * dims..(n + 1) * dims].iter().copied())
        .collect();
    let x = pca.project_all(&rows);
    let theta = DMatrix::from_fn(frames.len(), s, |i, k| prep.styles[frames[i] * s + k]);
    (x, theta)
}

/// The PCA of `frames` of a prepared file with `dims` dimensions (`None`: those that keep
/// 95% of the variance, at most 20).
pub fn fit_pca(prep: &Prepared, frames: &[usize], dims: Option<usize>) -> Pca {
    let width = prep.codec.dims();
    let rows: Vec<f64> = frames
        .iter()
        .flat_map(|&n| prep.features[n * width..(n + 1) * width].iter().copied())
        .collect();
    Pca::fit(&rows, width, dims, 0.95)
}
