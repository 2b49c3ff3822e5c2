//! What each cross-validation fold needs, built once and shared by every candidate model:
//! its own PCA (fitted on the fold's training frames only, so the test block shapes nothing
//! its model sees), its training and held-out matrices in that PCA, and the pose scorer's
//! data (the held-out poses and style values, the training poses indexed in a
//! [`PoseTree`], a style curve through the training styles).

use super::eval::{CURVE_POINTS, Mixture, TestSet, score, style_curve};
use super::pca::Pca;
use super::pgmm::{Pgmm, Synthesis};
use super::prepared::{Prepared, fit_pca, training_matrices};
use super::select::{Fold, FoldData, PoseScores};
use super::vptree::{Joints, PoseTree};

/// The pose side of one fold: scores a model fitted on the fold by the poses it synthesises.
pub struct FoldPoses<'a> {
    prep: &'a Prepared,
    pca: Pca,
    mode: Synthesis,
    held_out: TestSet,
    training: PoseTree,
    curve: Vec<f64>,
}

impl FoldPoses<'_> {
    /// The pose scores of a model fitted on this fold (in its PCA).
    pub fn score(&self, pgmm: &Pgmm) -> PoseScores {
        let skeleton = &self.prep.motion.skeleton;
        let mut method = Mixture::new(pgmm, &self.pca, &self.prep.codec, skeleton, self.mode);
        let s = self.prep.kinds.len();
        let scores = score(
            &mut method,
            &self.held_out,
            s,
            &self.training,
            &self.curve,
            skeleton.joints.len(),
        );
        let n = self.held_out.poses.len() as f64;
        PoseScores {
            error_sum: scores.error * n,
            plausibility_sum: scores.plausibility * n,
            jump_ratio: scores.jump_ratio,
        }
    }
}

/// Style values of the given frames, frame-major.
pub fn styles_of(prep: &Prepared, frames: &[usize]) -> Vec<f64> {
    let s = prep.kinds.len();
    frames
        .iter()
        .flat_map(|&n| prep.styles[n * s..(n + 1) * s].iter().copied())
        .collect()
}

/// The matrices and pose scorers of `folds` (positions into `frames`, whose canonical poses
/// are `poses`), each fold with a PCA of `dims` dimensions, synthesising in `mode`.
pub fn prepare<'a>(
    prep: &'a Prepared,
    frames: &[usize],
    poses: &[Joints],
    folds: &[Fold],
    dims: Option<usize>,
    mode: Synthesis,
) -> (Vec<FoldData>, Vec<FoldPoses<'a>>) {
    let mut data = Vec::with_capacity(folds.len());
    let mut scorers = Vec::with_capacity(folds.len());
    for fold in folds {
        let pick = |rows: &[usize]| rows.iter().map(|&i| frames[i]).collect::<Vec<_>>();
        let (train, test) = (pick(&fold.train), pick(&fold.test));
        let pca = fit_pca(prep, &train, dims);
        let (x, theta) = training_matrices(prep, &pca, &train);
        let (test_x, test_theta) = training_matrices(prep, &pca, &test);
        let s = prep.kinds.len();
        scorers.push(FoldPoses {
            prep,
            mode,
            held_out: TestSet {
                styles: styles_of(prep, &test),
                poses: fold.test.iter().map(|&i| poses[i].clone()).collect(),
                x: test_x.clone(),
            },
            training: PoseTree::new(fold.train.iter().map(|&i| poses[i].clone()).collect()),
            curve: style_curve(&styles_of(prep, &train), s, CURVE_POINTS),
            pca,
        });
        data.push(FoldData {
            x,
            theta,
            test_x,
            test_theta,
        });
    }
    (data, scorers)
}
