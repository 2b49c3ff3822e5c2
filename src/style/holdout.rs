//! Held-out figures of model selection: does the chosen mixture beat one Gaussian on motion
//! it never saw? The take is cut into the same hv-block folds selection uses ([`select`]):
//! each test block is held out with [`select::GAP_SECONDS`] left out on either side, the
//! whole fit (PCA, selection by its own hv-block cross-validation, the final EM) runs on the
//! remaining frames, and the chosen model and the reference (M = 1, full covariance, the
//! first floor) are scored on the block: held-out `log P(x | theta)`, pose error,
//! plausibility (distance to the nearest training pose), smoothness along a style ellipse.
//! The figures are pooled over the blocks (frame-weighted; jumps: the largest).

use super::eval::{
    CURVE_POINTS, Row, Scores, evaluate_mode, mode_name, nearest_row, style_curve, test_set,
};
use super::fit::{FitOptions, fit_frames, fit_on};
use super::folds::styles_of;
use super::model::StyleModel;
use super::pgmm::{CovarianceForm, FitKind, Synthesis};
use super::prepared::{Prepared, canonical_frames};
use super::select::{self, Progress, SelectionRow};
use super::vptree::PoseTree;

/// Name of the row of the models selection chose (one per block, perhaps different).
pub const CHOSEN: &str = "chosen by selection";

/// One test block's figures.
pub struct BlockFigures {
    /// First and last frame of the block.
    pub test: (usize, usize),
    /// Training frames (the take less the block and its gaps).
    pub train: usize,
    /// The candidate selection chose on the training frames.
    pub chosen: SelectionRow,
    /// The rows it chose among (those scored on every fold of its cross-validation).
    pub table: Vec<SelectionRow>,
    /// The chosen model, the reference, every other candidate when asked, and the
    /// nearest-training-frame baseline last.
    pub rows: Vec<Row>,
}

/// The held-out figures of a take.
pub struct Holdout {
    /// How poses were synthesised.
    pub mode: Synthesis,
    /// Per test block.
    pub blocks: Vec<BlockFigures>,
    /// Pooled over the blocks, in the blocks' row order.
    pub rows: Vec<Row>,
}

impl Holdout {
    /// The pooled row of the chosen models.
    pub fn chosen(&self) -> &Row {
        &self.rows[0]
    }

    /// The pooled row of one Gaussian.
    pub fn reference(&self) -> &Row {
        &self.rows[1]
    }

    /// The pooled row of the nearest-training-frame baseline.
    pub fn nearest(&self) -> &Row {
        &self.rows[self.rows.len() - 1]
    }
}

/// The name of a candidate's row, e.g. `gated M=3 full floor 0.03`.
pub fn candidate_name(mode: Synthesis, (m, form, floor): (usize, CovarianceForm, f64)) -> String {
    format!("{} M={m} {} floor {floor}", mode_name(mode), form.name())
}

/// Runs the held-out evaluation of a `kind` fit on a prepared take; with `every_candidate`
/// every row of each block's selection table is also fitted and scored. Fails, saying why,
/// when the take or a block's training frames cannot be fitted.
pub fn holdout(
    prep: &Prepared,
    options: &FitOptions,
    kind: FitKind,
    every_candidate: bool,
    progress: &dyn Progress,
) -> Result<Holdout, String> {
    let mode = match kind {
        FitKind::Conditional => Synthesis::Paper,
        FitKind::Joint => Synthesis::Gated,
    };
    let frames: Vec<usize> = (0..prep.frames()).collect();
    let reference = (
        1,
        CovarianceForm::Full,
        options.floors.first().copied().unwrap_or(options.em.floor),
    );
    let mut blocks = Vec::new();
    for fold in select::hv_block_folds(&frames, prep.motion.fps())? {
        let (train, test) = (fold.train, fold.test);
        let fitted = fit_frames(prep, &train, options, kind, progress)
            .map_err(|e| format!("frames {}-{}: {e}", train[0], train[train.len() - 1]))?;
        let chosen = fitted.selection.best().clone();
        let used: Vec<usize> = train.iter().copied().step_by(fitted.stride).collect();
        let key = (chosen.m, chosen.form, chosen.floor);
        let mut candidates = vec![reference];
        if every_candidate {
            for r in &fitted.selection.rows {
                if !candidates.contains(&(r.m, r.form, r.floor)) {
                    candidates.push((r.m, r.form, r.floor));
                }
            }
        }
        let mut models = vec![(CHOSEN.to_string(), fitted.pgmm.clone())];
        progress.planned(candidates.iter().filter(|&&c| c != key).count());
        for c in candidates {
            let pgmm = if c == key {
                fitted.pgmm.clone()
            } else {
                let pgmm = fit_on(prep, &used, &fitted.pca, options, kind, c);
                progress.finished();
                pgmm
            };
            models.push((candidate_name(mode, c), pgmm));
        }
        let poses = canonical_frames(prep, &train);
        let tree = PoseTree::new(poses.clone());
        let curve = style_curve(&styles_of(prep, &train), prep.kinds.len(), CURVE_POINTS);
        let mut rows = Vec::with_capacity(models.len() + 1);
        let mut last = None;
        for (name, pgmm) in models {
            let model = StyleModel::new(prep, &train, fitted.pca.clone(), pgmm, Vec::new());
            let test = test_set(prep, &model, &test);
            let mut row = evaluate_mode(&model, mode, &test, &tree, &curve);
            row.method = name;
            rows.push(row);
            last = Some((model, test));
        }
        if let Some((model, test)) = last {
            rows.push(nearest_row(&model, &poses, &tree, &test, &curve));
        }
        blocks.push(BlockFigures {
            test: (test[0], test[test.len() - 1]),
            train: train.len(),
            table: fitted
                .selection
                .rows
                .iter()
                .filter(|r| r.folds == fitted.selection.folds)
                .cloned()
                .collect(),
            chosen,
            rows,
        });
    }
    let rows = pooled(&blocks);
    Ok(Holdout { mode, blocks, rows })
}

/// Rows of the same name pooled over the blocks: frame-weighted means of error,
/// plausibility and held-out likelihood, the largest jumps.
fn pooled(blocks: &[BlockFigures]) -> Vec<Row> {
    let Some(first) = blocks.first() else {
        return Vec::new();
    };
    first
        .rows
        .iter()
        .map(|template| {
            let mut n = 0.0;
            let mut total = Scores {
                error: 0.0,
                plausibility: 0.0,
                max_jump: 0.0,
                jump_ratio: 0.0,
                heldout_log_likelihood: template.scores.heldout_log_likelihood.map(|_| 0.0),
            };
            for block in blocks {
                let Some(r) = block.rows.iter().find(|r| r.method == template.method) else {
                    continue;
                };
                let w = (block.test.1 + 1 - block.test.0) as f64;
                n += w;
                total.error += w * r.scores.error;
                total.plausibility += w * r.scores.plausibility;
                total.max_jump = total.max_jump.max(r.scores.max_jump);
                total.jump_ratio = total.jump_ratio.max(r.scores.jump_ratio);
                if let (Some(t), Some(v)) = (
                    total.heldout_log_likelihood.as_mut(),
                    r.scores.heldout_log_likelihood,
                ) {
                    *t += w * v;
                }
            }
            let n = if n > 0.0 { n } else { 1.0 };
            total.error /= n;
            total.plausibility /= n;
            total.heldout_log_likelihood = total.heldout_log_likelihood.map(|v| v / n);
            Row {
                method: template.method.clone(),
                m: template.m,
                form: template.form,
                scores: total,
            }
        })
        .collect()
}
