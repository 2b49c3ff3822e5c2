//! How well style values steer poses: error against the true pose, plausibility (distance to
//! the nearest pose anyone performed) and smoothness along a style curve, for the paper's and
//! the gated synthesis and for the nearest-training-frame baseline. Poses are compared as
//! joint positions after FK, root-relative and heading removed, in the file's units.

use nalgebra::{DMatrix, Vector3};

use super::bvh::Skeleton;
use super::features::{FeatureCodec, canonical_positions};
use super::fk::{Figure, Pose};
use super::model::StyleModel;
use super::pca::Pca;
use super::pgmm::{CovarianceForm, Pgmm, Synthesis};
use super::prepared::{Prepared, canonical_frames, training_matrices};
use super::vptree::{Joints, PoseTree, pose_distance};

/// Scores of one synthesis method.
#[derive(Clone, Debug)]
pub struct Scores {
    /// Mean joint distance between synthesised and true poses.
    pub error: f64,
    /// Mean distance from each synthesised pose to its nearest training pose.
    pub plausibility: f64,
    /// Largest pose change between consecutive points of the style curve.
    pub max_jump: f64,
    /// Largest over median pose change along the curve (1 for an even sweep).
    pub jump_ratio: f64,
    /// Mean held-out `log P(x | theta)` per frame (mixtures only).
    pub heldout_log_likelihood: Option<f64>,
}

/// One row of an evaluation table.
#[derive(Clone, Debug)]
pub struct Row {
    /// What was evaluated, e.g. `gated M=3 diagonal`.
    pub method: String,
    /// Components, or `None` for the baseline.
    pub m: Option<usize>,
    /// Covariance form, or `None` for the baseline.
    pub form: Option<CovarianceForm>,
    /// The scores.
    pub scores: Scores,
}

/// The test side of an evaluation: true style values and canonical poses, plus the PCA
/// coordinates of the poses (for held-out likelihood).
pub struct TestSet {
    /// Style values, frame-major.
    pub styles: Vec<f64>,
    /// Canonical true poses.
    pub poses: Vec<Joints>,
    /// PCA coordinates of the true poses (`n x d`).
    pub x: DMatrix<f64>,
}

/// A closed smooth curve through the training style values: an ellipse about their mean
/// with one standard deviation as radii (for one style dimension, a sweep there and back).
pub fn style_curve(training_styles: &[f64], s: usize, points: usize) -> Vec<f64> {
    let n = (training_styles.len() / s.max(1)).max(1) as f64;
    let mut mean = vec![0.0; s];
    let mut sd = vec![0.0; s];
    for row in training_styles.chunks_exact(s) {
        for k in 0..s {
            mean[k] += row[k] / n;
        }
    }
    for row in training_styles.chunks_exact(s) {
        for k in 0..s {
            sd[k] += (row[k] - mean[k]).powi(2) / n;
        }
    }
    let mut out = Vec::with_capacity(points * s);
    for i in 0..points {
        let a = std::f64::consts::TAU * i as f64 / points as f64;
        for k in 0..s {
            let phase = if k % 2 == 0 { a.cos() } else { a.sin() };
            out.push(mean[k] + sd[k].sqrt() * phase);
        }
    }
    out
}

/// Something that maps a style value to canonical joint positions.
pub(crate) trait Method {
    fn pose(&mut self, theta: &[f64], out: &mut [Vector3<f64>]);
}

/// A mixture's synthesis decoded to joint positions.
pub(crate) struct Mixture<'a> {
    pgmm: &'a Pgmm,
    pca: &'a Pca,
    codec: &'a FeatureCodec,
    skeleton: &'a Skeleton,
    mode: Synthesis,
    x: Vec<f64>,
    row: Vec<f64>,
    pose: Pose,
    figure: Figure,
}

impl<'a> Mixture<'a> {
    pub(crate) fn new(
        pgmm: &'a Pgmm,
        pca: &'a Pca,
        codec: &'a FeatureCodec,
        skeleton: &'a Skeleton,
        mode: Synthesis,
    ) -> Self {
        Mixture {
            pgmm,
            pca,
            codec,
            skeleton,
            mode,
            x: vec![0.0; pca.dims()],
            row: vec![0.0; codec.dims()],
            pose: Pose::rest(skeleton),
            figure: Figure::new(skeleton),
        }
    }
}

impl Method for Mixture<'_> {
    fn pose(&mut self, theta: &[f64], out: &mut [Vector3<f64>]) {
        self.pgmm.synthesise(theta, self.mode, &mut self.x);
        self.pca.reconstruct(&self.x, &mut self.row);
        self.codec.decode(self.skeleton, &self.row, &mut self.pose);
        canonical_positions(self.skeleton, &self.pose, &mut self.figure, out);
    }
}

/// The baseline: the training frame whose style value is nearest (each dimension scaled by
/// its training standard deviation).
struct NearestStyle<'a> {
    styles: &'a [f64],
    scale: Vec<f64>,
    poses: &'a [Joints],
}

impl Method for NearestStyle<'_> {
    fn pose(&mut self, theta: &[f64], out: &mut [Vector3<f64>]) {
        let s = theta.len();
        let best = self
            .styles
            .chunks_exact(s)
            .enumerate()
            .map(|(i, row)| {
                let d: f64 = row
                    .iter()
                    .zip(theta)
                    .zip(&self.scale)
                    .map(|((a, b), c)| ((a - b) / c).powi(2))
                    .sum();
                (i, d)
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(0, |(i, _)| i);
        out.copy_from_slice(&self.poses[best]);
    }
}

/// Scores a method on a test set: error and plausibility (against `training_poses`) over
/// its frames, jumps along `curve`.
pub(crate) fn score(
    method: &mut dyn Method,
    test: &TestSet,
    s: usize,
    training_poses: &PoseTree,
    curve: &[f64],
    joints: usize,
) -> Scores {
    let mut pose = vec![Vector3::zeros(); joints];
    let (mut error, mut plausibility) = (0.0, 0.0);
    for (theta, truth) in test.styles.chunks_exact(s).zip(&test.poses) {
        method.pose(theta, &mut pose);
        error += pose_distance(&pose, truth);
        plausibility += training_poses.nearest_distance(&pose);
    }
    let n = test.poses.len().max(1) as f64;
    let mut previous = vec![Vector3::zeros(); joints];
    let mut jumps = Vec::with_capacity(curve.len() / s.max(1));
    for (i, theta) in curve.chunks_exact(s).enumerate() {
        method.pose(theta, &mut pose);
        if i > 0 {
            jumps.push(pose_distance(&pose, &previous));
        }
        previous.copy_from_slice(&pose);
    }
    let max_jump = jumps.iter().copied().fold(0.0, f64::max);
    jumps.sort_by(f64::total_cmp);
    let median = jumps.get(jumps.len() / 2).copied().unwrap_or(0.0);
    Scores {
        error: error / n,
        plausibility: plausibility / n,
        max_jump,
        jump_ratio: if median > 0.0 {
            max_jump / median
        } else {
            f64::INFINITY
        },
        heldout_log_likelihood: None,
    }
}

fn heldout_log_likelihood(pgmm: &Pgmm, test: &TestSet, s: usize) -> f64 {
    let n = test.x.nrows();
    let mut total = 0.0;
    for i in 0..n {
        let x: Vec<f64> = test.x.row(i).iter().copied().collect();
        total += pgmm.log_conditional(&x, &test.styles[i * s..(i + 1) * s]);
    }
    total / n.max(1) as f64
}

/// Number of points on the smoothness curve.
pub const CURVE_POINTS: usize = 400;

/// Scores one synthesis mode of a fitted model on a test set.
pub fn evaluate_mode(
    model: &StyleModel,
    mode: Synthesis,
    test: &TestSet,
    training: &PoseTree,
    curve: &[f64],
) -> Row {
    let m = model.pgmm.components.len();
    let mut method = Mixture::new(&model.pgmm, &model.pca, &model.codec, &model.skeleton, mode);
    let s = model.style_dims();
    let mut scores = score(
        &mut method,
        test,
        s,
        training,
        curve,
        model.skeleton.joints.len(),
    );
    scores.heldout_log_likelihood = Some(heldout_log_likelihood(&model.pgmm, test, s));
    let form = model.pgmm.form;
    Row {
        method: format!("{} M={m} {}", mode_name(mode), form.name()),
        m: Some(m),
        form: Some(form),
        scores,
    }
}

/// Scores a fitted model on a test set: both synthesis modes it supports and the
/// nearest-style baseline.
pub fn evaluate_model(model: &StyleModel, test: &TestSet) -> Vec<Row> {
    let poses = model.training_positions();
    let training = PoseTree::new(poses.clone());
    let curve = style_curve(&model.training_styles, model.style_dims(), CURVE_POINTS);
    let mut rows: Vec<Row> = [Synthesis::Paper, Synthesis::Gated]
        .into_iter()
        .filter(|&mode| model.pgmm.supports(mode))
        .map(|mode| evaluate_mode(model, mode, test, &training, &curve))
        .collect();
    rows.push(nearest_row(model, &poses, &training, test, &curve));
    rows
}

/// Scores the nearest-training-frame baseline (`poses` are the training poses `training`
/// indexes) on a test set.
pub(crate) fn nearest_row(
    model: &StyleModel,
    poses: &[Joints],
    training: &PoseTree,
    test: &TestSet,
    curve: &[f64],
) -> Row {
    let s = model.style_dims();
    let scale = model
        .style_ranges()
        .iter()
        .map(|(a, b)| (b - a).max(1e-9))
        .collect();
    let mut method = NearestStyle {
        styles: &model.training_styles,
        scale,
        poses,
    };
    Row {
        method: "nearest training frame".into(),
        m: None,
        form: None,
        scores: score(
            &mut method,
            test,
            s,
            training,
            curve,
            model.skeleton.joints.len(),
        ),
    }
}

/// The name of a synthesis mode in tables and on the command line.
pub fn mode_name(mode: Synthesis) -> &'static str {
    match mode {
        Synthesis::Paper => "paper",
        Synthesis::Gated => "gated",
    }
}

/// The test set of `frames` of a prepared file in a model's pose space.
pub fn test_set(prep: &Prepared, model: &StyleModel, frames: &[usize]) -> TestSet {
    let (x, _) = training_matrices(prep, &model.pca, frames);
    let s = prep.kinds.len();
    TestSet {
        styles: frames
            .iter()
            .flat_map(|&n| prep.styles[n * s..(n + 1) * s].iter().copied())
            .collect(),
        poses: canonical_frames(prep, frames),
        x,
    }
}
