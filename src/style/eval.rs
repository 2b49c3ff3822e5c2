//! How well style values steer poses: error against the true pose, plausibility (distance to
//! the nearest pose anyone performed) and smoothness along a style curve, for the paper's and
//! the gated synthesis and for the nearest-training-frame baseline. Poses are compared as
//! joint positions after FK, root-relative and heading removed, in the file's units.

use nalgebra::{DMatrix, Vector3};

use super::bvh::Skeleton;
use super::features::{FeatureCodec, canonical_positions};
use super::fk::{Figure, Pose};
use super::model::{
    FitOptions, Prepared, StyleModel, fit_candidate, fit_frames, training_matrices,
};
use super::pca::Pca;
use super::pgmm::{CovarianceForm, FitKind, Pgmm, Synthesis};
use super::select::{PoseScores, Selection};

/// Canonical joint positions of one pose.
pub type Joints = Vec<Vector3<f64>>;

/// Mean distance between corresponding joints.
pub fn pose_distance(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (p - q).norm()).sum::<f64>() / a.len().max(1) as f64
}

/// Distance from `pose` to the nearest of `poses` (brute force with early exit).
pub fn nearest_distance(pose: &[Vector3<f64>], poses: &[Joints]) -> f64 {
    let n = pose.len().max(1) as f64;
    let mut best = f64::INFINITY;
    for other in poses {
        let mut sum = 0.0;
        for (p, q) in pose.iter().zip(other) {
            sum += (p - q).norm();
            if sum >= best * n {
                break;
            }
        }
        best = best.min(sum / n);
    }
    best
}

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
trait Method {
    fn pose(&mut self, theta: &[f64], out: &mut [Vector3<f64>]);
}

/// A mixture's synthesis decoded to joint positions.
struct Mixture<'a> {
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
    fn new(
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

/// Scores the models of cross-validation folds on poses, for model selection (a
/// [`super::select::PoseScorer`]): each fold's held-out frames are synthesised from their
/// style values and compared with the true poses and with the fold's training poses.
pub struct FoldPoses<'a> {
    prep: &'a Prepared,
    pca: &'a Pca,
    mode: Synthesis,
    /// Style values of the fitted frames, frame-major.
    styles: Vec<f64>,
    /// Canonical poses of the fitted frames.
    poses: Vec<Joints>,
}

impl<'a> FoldPoses<'a> {
    /// For the models of `frames` of a prepared file in the pose space of `pca`, synthesised
    /// in `mode`.
    pub fn new(prep: &'a Prepared, pca: &'a Pca, frames: &[usize], mode: Synthesis) -> Self {
        let s = prep.kinds.len();
        FoldPoses {
            prep,
            pca,
            mode,
            styles: frames
                .iter()
                .flat_map(|&n| prep.styles[n * s..(n + 1) * s].iter().copied())
                .collect(),
            poses: canonical_frames(prep, frames),
        }
    }

    /// The pose scores of a fold's model (`train` and `test` index the fitted frames).
    pub fn score(&self, pgmm: &Pgmm, train: &[usize], test: &[usize]) -> PoseScores {
        let s = self.prep.kinds.len();
        let pick = |rows: &[usize]| -> Vec<f64> {
            rows.iter()
                .flat_map(|&i| self.styles[i * s..(i + 1) * s].iter().copied())
                .collect()
        };
        let training: Vec<Joints> = train.iter().map(|&i| self.poses[i].clone()).collect();
        let held_out = TestSet {
            styles: pick(test),
            poses: test.iter().map(|&i| self.poses[i].clone()).collect(),
            x: DMatrix::zeros(0, 0),
        };
        let curve = style_curve(&pick(train), s, CURVE_POINTS);
        let skeleton = &self.prep.motion.skeleton;
        let mut method = Mixture::new(pgmm, self.pca, &self.prep.codec, skeleton, self.mode);
        let scores = score(
            &mut method,
            &held_out,
            s,
            &training,
            &curve,
            skeleton.joints.len(),
        );
        let n = test.len() as f64;
        PoseScores {
            error_sum: scores.error * n,
            plausibility_sum: scores.plausibility * n,
            jump_ratio: scores.jump_ratio,
        }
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

fn score(
    method: &mut dyn Method,
    test: &TestSet,
    s: usize,
    training_poses: &[Joints],
    curve: &[f64],
    joints: usize,
) -> Scores {
    let mut pose = vec![Vector3::zeros(); joints];
    let (mut error, mut plausibility) = (0.0, 0.0);
    for (theta, truth) in test.styles.chunks_exact(s).zip(&test.poses) {
        method.pose(theta, &mut pose);
        error += pose_distance(&pose, truth);
        plausibility += nearest_distance(&pose, training_poses);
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
    training: &[Joints],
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
    let training = model.training_positions();
    let curve = style_curve(&model.training_styles, model.style_dims(), CURVE_POINTS);
    let mut rows: Vec<Row> = [Synthesis::Paper, Synthesis::Gated]
        .into_iter()
        .filter(|&mode| model.pgmm.supports(mode))
        .map(|mode| evaluate_mode(model, mode, test, &training, &curve))
        .collect();
    rows.push(nearest_row(model, &training, test, &curve));
    rows
}

fn nearest_row(model: &StyleModel, training: &[Joints], test: &TestSet, curve: &[f64]) -> Row {
    let s = model.style_dims();
    let scale = model
        .style_ranges()
        .iter()
        .map(|(a, b)| (b - a).max(1e-9))
        .collect();
    let mut method = NearestStyle {
        styles: &model.training_styles,
        scale,
        poses: training,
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

/// Frames of the held-out split: every 4th one-second block (blocks 3, 7, 11, ...).
pub fn holdout_split(frames: usize, fps: usize) -> (Vec<usize>, Vec<usize>) {
    let fps = fps.max(1);
    (0..frames).partition(|&n| (n / fps) % 4 != 3)
}

/// The holdout evaluation: on the training blocks, choose M, the covariance form and floor
/// by block cross-validation (both fits), then score the chosen models and the reference
/// (M = 1, full, smallest floor) on the held-out blocks, with the nearest-frame baseline.
pub struct Holdout {
    /// Per fit, the reference and the chosen model (once when they coincide), named like
    /// `gated M=4 full floor 0.3`: `paper ...` for the conditional fit, `gated ...` for the
    /// joint fit; the baseline last.
    pub rows: Vec<Row>,
    /// The selection table of the conditional fit (paper mode).
    pub conditional: Selection,
    /// The selection table of the joint fit (gated mode, the default).
    pub joint: Selection,
    /// Training and held-out frame counts.
    pub split: (usize, usize),
    /// PCA dimensions used.
    pub dims: usize,
}

impl Holdout {
    /// The row of a synthesis mode with `m` components of `form` fitted with `floor`.
    pub fn row(&self, mode: Synthesis, m: usize, form: CovarianceForm, floor: f64) -> Option<&Row> {
        let method = holdout_method(mode, m, form, floor);
        self.rows.iter().find(|r| r.method == method)
    }

    /// The reference of a synthesis mode: one Gaussian with a full covariance and the
    /// smallest floor (the paper's single linear Gaussian).
    pub fn reference(&self, mode: Synthesis, options: &FitOptions) -> Option<&Row> {
        let floor = options.floors.first().copied().unwrap_or(options.em.floor);
        self.row(mode, 1, CovarianceForm::Full, floor)
    }

    /// The row of the model cross-validation chose for a synthesis mode.
    pub fn chosen(&self, mode: Synthesis) -> Option<&Row> {
        let best = match mode {
            Synthesis::Paper => self.conditional.best(),
            Synthesis::Gated => self.joint.best(),
        };
        self.row(mode, best.m, best.form, best.floor)
    }
}

/// The name of a holdout row, e.g. `gated M=3 diagonal floor 0.03`.
fn holdout_method(mode: Synthesis, m: usize, form: CovarianceForm, floor: f64) -> String {
    format!("{} M={m} {} floor {floor}", mode_name(mode), form.name())
}

/// Runs the holdout evaluation on a prepared file; `progress` is called once per fit. With
/// `every_candidate`, every row of the selection tables is also fitted on the training
/// blocks and scored (to see what the choice gave up).
pub fn holdout(
    prep: &Prepared,
    options: &FitOptions,
    every_candidate: bool,
    progress: &(dyn Fn(usize) + Sync),
) -> Holdout {
    let (train, test_frames) = holdout_split(prep.frames(), prep.motion.fps());
    let training = canonical_frames(prep, &train);
    let mut rows = Vec::new();
    let mut baseline = None;
    let mut selections = Vec::new();
    let mut dims = 0;
    for (kind, mode) in [
        (FitKind::Conditional, Synthesis::Paper),
        (FitKind::Joint, Synthesis::Gated),
    ] {
        let fitted = fit_frames(prep, &train, options, kind, progress);
        let best = fitted.selection.best().clone();
        dims = fitted.pca.dims();
        let reference_floor = options.floors.first().copied().unwrap_or(options.em.floor);
        let mut others: Vec<(usize, CovarianceForm, f64)> = if every_candidate {
            fitted
                .selection
                .rows
                .iter()
                .map(|r| (r.m, r.form, r.floor))
                .collect()
        } else {
            vec![(1, CovarianceForm::Full, reference_floor)]
        };
        others.retain(|&c| c != (best.m, best.form, best.floor));
        let mut models: Vec<_> = others
            .into_iter()
            .map(|(m, form, floor)| {
                let (pca, pgmm) = fit_candidate(prep, &train, options, kind, m, form, floor);
                (pca, pgmm, floor)
            })
            .collect();
        models.push((fitted.pca, fitted.pgmm, best.floor));
        for (pca, pgmm, floor) in models {
            let model = StyleModel::new(prep, &train, pca, pgmm, fitted.selection.rows.clone());
            let test = test_set(prep, &model, &test_frames);
            let curve = style_curve(&model.training_styles, model.style_dims(), CURVE_POINTS);
            let mut row = evaluate_mode(&model, mode, &test, &training, &curve);
            row.method = holdout_method(mode, model.pgmm.components.len(), model.pgmm.form, floor);
            rows.push(row);
            if baseline.is_none() {
                baseline = Some(nearest_row(&model, &training, &test, &curve));
            }
        }
        selections.push(fitted.selection);
    }
    rows.extend(baseline);
    let joint = selections.pop().expect("two fits");
    let conditional = selections.pop().expect("two fits");
    Holdout {
        rows,
        conditional,
        joint,
        split: (train.len(), test_frames.len()),
        dims,
    }
}
