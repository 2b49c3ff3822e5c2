//! Model selection for the style mixture: the number of components M, the covariance form and
//! floor, by hv-block cross-validated held-out likelihood and pose scores.
//!
//! Motion capture at 100-120 fps is strongly autocorrelated: neighbouring frames are nearly
//! copies, so BIC's sample count overstates the evidence and picks the largest M tried, and
//! any split that trains on a test frame's neighbours leaks it. Here the frames are cut into
//! [`FOLDS`] contiguous test blocks (hv-block cross-validation, Racine 2000); each fold trains
//! on the frames at least [`GAP_SECONDS`] away from its test block, and its PCA is fitted on
//! those training frames alone (see [`super::model`]), so nothing of a test block reaches its
//! fold's model.
//!
//! Candidates are (covariance form, covariance floor, M): the floor (a lower bound on each
//! component's variance per pose dimension, relative to the data's) keeps a component from
//! shrinking onto a few nearly identical frames, which the held-out frames then find
//! extremely unlikely. Every candidate is first screened on one fold (the one with the most
//! training frames); every single Gaussian (the reference among them) and the
//! [`SCREEN_KEEP`] best mixtures by the rule below then run on the other folds, and only
//! those can be chosen. The table keeps the screened-out rows
//! with their one-fold figures.
//!
//! Likelihood alone picks the broadest model, one Gaussian, whose synthesised poses average
//! everything the performer did at a style value. When a [`PoseScorer`] is given, every
//! fold's model also synthesises the poses of its held-out frames from their style values.
//! A candidate is *sound* when its pose error is at most [`ERROR_TOLERANCE`] times the
//! reference's (M = 1 with a full covariance and the first floor, the paper's single
//! Gaussian) and it is smooth along a style curve on every fold (largest jump at most
//! [`JUMP_LIMIT`] times the median). The most likely sound candidate is the default; a sound
//! candidate whose poses are [`PLAUSIBILITY_GAIN`] nearer to performed ones than the
//! reference's replaces it only when it is not less likely by more than the fold-to-fold
//! spread: the mean over the folds of its held-out likelihood less the default's, fold by
//! fold, is at least minus its standard error (the one-standard-error rule). Without that
//! guard the plausibility gain bought mixtures that the folds themselves found less likely
//! (on Boxing_Toes' last quarter M = 8, floor 0.3: 11 per frame below one Gaussian of the
//! same floor on average, below it on every fold), and on blocks they never saw those
//! mixtures were less likely still. Without a scorer, or when no
//! candidate is sound, the most likely wins.
//!
//! Fits run on worker threads; their results are combined in (candidate, fold) order,
//! whatever order the threads finish in, so the same input gives the same table and model
//! bit for bit with any number of threads.

use nalgebra::DMatrix;

use super::pgmm::{self, CovarianceForm, Data, EmOptions, FitKind, Pgmm};

/// Covariance floors model selection tries, relative to each pose dimension's variance: from
/// a negligible one (the plain maximum-likelihood fit, the reference's) to one that keeps
/// every component at least 0.3 times as wide as the data in each direction.
pub const FLOORS: [f64; 5] = [1e-3, 1e-2, 3e-2, 0.1, 0.3];

/// Folds of the cross-validation (contiguous test blocks).
pub const FOLDS: usize = 4;

/// Least time between any training frame of a fold and its test block.
pub const GAP_SECONDS: f64 = 1.0;

/// Fewest training frames a fold needs to take part (a fold with fewer is left out).
pub const MIN_TRAINING_FRAMES: usize = 40;

/// Mixtures (M > 1) that go on from screening to the other folds.
pub const SCREEN_KEEP: usize = 4;

/// Largest cross-validated pose error a candidate may have, as a multiple of the reference's.
pub const ERROR_TOLERANCE: f64 = 1.05;

/// How much nearer to performed poses (cross-validated plausibility distance, relative to the
/// reference's) a candidate's poses must be for its plausibility to count as a gain.
pub const PLAUSIBILITY_GAIN: f64 = 0.15;

/// Largest jump along a fold's style curve, as a multiple of the median jump, a candidate may
/// show on any fold.
pub const JUMP_LIMIT: f64 = 3.0;

/// One fold of the hv-block cross-validation: positions into the list of frames it was made
/// from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Fold {
    /// Frames at least [`GAP_SECONDS`] from the test block.
    pub train: Vec<usize>,
    /// One contiguous block of the frames.
    pub test: Vec<usize>,
}

/// The hv-block folds of `frames` (frame numbers, ascending) of a take at `fps`: the list cut
/// into [`FOLDS`] contiguous test blocks, each fold training on the frames at least
/// [`GAP_SECONDS`] before or after its block. Folds with fewer than [`MIN_TRAINING_FRAMES`]
/// training frames are left out; fewer than two usable folds is an error saying why.
pub fn hv_block_folds(frames: &[usize], fps: usize) -> Result<Vec<Fold>, String> {
    let n = frames.len();
    let gap = (GAP_SECONDS * fps.max(1) as f64).ceil() as usize;
    let mut folds = Vec::with_capacity(FOLDS);
    for f in 0..FOLDS {
        let (lo, hi) = (f * n / FOLDS, (f + 1) * n / FOLDS);
        if lo >= hi {
            continue;
        }
        let (first, last) = (frames[lo], frames[hi - 1]);
        let train: Vec<usize> = (0..n)
            .filter(|&i| frames[i] + gap <= first || frames[i] >= last + gap)
            .collect();
        if train.len() >= MIN_TRAINING_FRAMES {
            folds.push(Fold {
                train,
                test: (lo..hi).collect(),
            });
        }
    }
    if folds.len() < 2 {
        let seconds = (frames.last().copied().unwrap_or(0) + 1) as f64 / fps.max(1) as f64;
        return Err(format!(
            "too short to choose a model: {n} frames ({seconds:.2} s); hv-block \
             cross-validation ({FOLDS} test blocks, {GAP_SECONDS} s left out on each side) needs \
             at least 2 blocks with {MIN_TRAINING_FRAMES} training frames, about {:.1} s of \
             motion at {fps} fps",
            needed_seconds(fps)
        ));
    }
    Ok(folds)
}

/// About the shortest take [`hv_block_folds`] accepts at `fps`: the outer blocks then train
/// on three quarters of the take less one gap.
fn needed_seconds(fps: usize) -> f64 {
    let fps = fps.max(1) as f64;
    (GAP_SECONDS + MIN_TRAINING_FRAMES as f64 / fps) * FOLDS as f64 / (FOLDS - 1) as f64
}

/// One fold's matrices: its training rows (pose coordinates in the fold's own PCA, style
/// values) and its held-out rows in the same coordinates.
pub struct FoldData {
    /// Training pose coordinates, `n x d`.
    pub x: DMatrix<f64>,
    /// Training style values, `n x s`.
    pub theta: DMatrix<f64>,
    /// Held-out pose coordinates.
    pub test_x: DMatrix<f64>,
    /// Held-out style values.
    pub test_theta: DMatrix<f64>,
}

/// How the synthesised poses of one fold's model score (see [`PoseScorer`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct PoseScores {
    /// Sum over the held-out frames of the mean joint distance to the true pose.
    pub error_sum: f64,
    /// Sum over the held-out frames of the distance to the nearest training pose.
    pub plausibility_sum: f64,
    /// Largest over median pose change along a smooth curve through the training styles.
    pub jump_ratio: f64,
}

/// Scores a fold's model on poses: called with the fold's index and the model fitted on it.
pub type PoseScorer<'a> = dyn Fn(usize, &Pgmm) -> PoseScores + Sync + 'a;

/// Told how many fits are planned and when each finishes (a progress bar).
pub trait Progress: Sync {
    /// `fits` more fits are planned.
    fn planned(&self, fits: usize);
    /// One fit finished.
    fn finished(&self);
}

/// A [`Progress`] that shows nothing.
pub struct Quiet;

impl Progress for Quiet {
    fn planned(&self, _: usize) {}
    fn finished(&self) {}
}

/// What [`cross_validate`] searches over and how.
#[derive(Clone, Copy, Debug)]
pub struct Search<'a> {
    /// What EM maximises.
    pub kind: FitKind,
    /// Largest M tried (from 1).
    pub max_m: usize,
    /// Covariance forms tried.
    pub forms: &'a [CovarianceForm],
    /// Covariance floors tried within a form; empty: the EM options' own.
    pub floors: &'a [f64],
    /// EM settings (form and floor are set per candidate).
    pub em: EmOptions,
    /// Worker threads; the result does not depend on it.
    pub threads: usize,
}

/// Cross-validated pose scores of a candidate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseCv {
    /// Mean joint distance between synthesised and true held-out poses.
    pub error: f64,
    /// Mean distance from each synthesised held-out pose to its nearest training pose.
    pub plausibility: f64,
    /// The largest jump ratio of any fold.
    pub jump_ratio: f64,
}

/// One candidate of the selection table.
#[derive(Clone, Debug)]
pub struct SelectionRow {
    /// Number of components.
    pub m: usize,
    /// Covariance form.
    pub form: CovarianceForm,
    /// Per-dimension covariance floor ([`EmOptions::floor`]).
    pub floor: f64,
    /// Free parameters.
    pub parameters: usize,
    /// Mean held-out `log P(x | theta)` per frame over the folds it was scored on.
    pub heldout_log_likelihood: f64,
    /// Cross-validated pose scores, when selection scored poses.
    pub poses: Option<PoseCv>,
    /// Folds it was scored on: all of them, or 1 when screening left it out.
    pub folds: usize,
    /// Mean held-out `log P(x | theta)` per frame on each fold it was scored on, in fold
    /// order: what the one-standard-error rule compares fold by fold. Empty in a table read
    /// from a model file (only the choice needs it).
    pub fold_log_likelihoods: Vec<f64>,
}

/// The table the model was chosen from.
#[derive(Clone, Debug)]
pub struct Selection {
    /// Every candidate: forms in the order given, floors in the order given within a form, M
    /// ascending within a floor.
    pub rows: Vec<SelectionRow>,
    /// Index of the chosen row.
    pub chosen: usize,
    /// Folds used.
    pub folds: usize,
}

impl Selection {
    /// The chosen row.
    pub fn best(&self) -> &SelectionRow {
        &self.rows[self.chosen]
    }
}

/// Mean `log P(x | theta)` of the given rows under a fitted model.
pub fn mean_log_conditional(model: &Pgmm, x: &DMatrix<f64>, theta: &DMatrix<f64>) -> f64 {
    let mut xi = vec![0.0; x.ncols()];
    let mut ti = vec![0.0; theta.ncols()];
    let mut total = 0.0;
    for i in 0..x.nrows() {
        xi.iter_mut()
            .zip(x.row(i).iter())
            .for_each(|(a, b)| *a = *b);
        ti.iter_mut()
            .zip(theta.row(i).iter())
            .for_each(|(a, b)| *a = *b);
        total += model.log_conditional(&xi, &ti);
    }
    total / x.nrows().max(1) as f64
}

/// Runs `job` on every item on up to `threads` threads, taking items in `dispatch` order,
/// and returns the results in item order (so reductions over them do not depend on which
/// thread finished first). A panic in a job is raised again here.
pub fn map_in_order<T: Send>(
    items: usize,
    dispatch: &[usize],
    threads: usize,
    job: &(dyn Fn(usize) -> T + Sync),
) -> Vec<T> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let threads = threads.clamp(1, items.max(1));
    let done: Vec<Vec<(usize, T)>> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(&item) = dispatch.get(k) else {
                            break done;
                        };
                        done.push((item, job(item)));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .map(|w| w.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    });
    let mut slots: Vec<Option<T>> = (0..items).map(|_| None).collect();
    for (item, result) in done.into_iter().flatten() {
        slots[item] = Some(result);
    }
    slots.into_iter().flatten().collect()
}

/// One fit's held-out figures: log-likelihood sum, frames, pose scores.
type FoldResult = (f64, usize, Option<PoseScores>);

/// Fits candidate `(form, floor, m)` on fold `f` and scores it on the fold's held-out rows.
fn fit_and_score(
    folds: &[FoldData],
    f: usize,
    (form, floor, m): (CovarianceForm, f64, usize),
    search: &Search,
    poses: Option<&PoseScorer>,
) -> FoldResult {
    let fold = &folds[f];
    let data = Data {
        x: &fold.x,
        theta: &fold.theta,
    };
    let em = EmOptions {
        form,
        floor,
        ..search.em
    };
    let model = pgmm::fit(&data, search.kind, m, &em);
    let n = fold.test_x.nrows();
    let ll = mean_log_conditional(&model, &fold.test_x, &fold.test_theta) * n as f64;
    (ll, n, poses.map(|score| score(f, &model)))
}

/// Combines fold results (in the order given) into a row's figures.
fn row_of(
    (form, floor, m): (CovarianceForm, f64, usize),
    results: &[&FoldResult],
    parameters: usize,
    scored: bool,
) -> SelectionRow {
    let (mut ll, mut n) = (0.0, 0usize);
    let (mut error, mut plausibility, mut jump) = (0.0, 0.0, 0.0f64);
    for (l, k, p) in results {
        ll += l;
        n += k;
        if let Some(p) = p {
            error += p.error_sum;
            plausibility += p.plausibility_sum;
            jump = jump.max(p.jump_ratio);
        }
    }
    let per_frame = |v: f64| if n > 0 { v / n as f64 } else { f64::INFINITY };
    SelectionRow {
        m,
        form,
        floor,
        parameters,
        heldout_log_likelihood: -per_frame(-ll),
        poses: scored.then(|| PoseCv {
            error: per_frame(error),
            plausibility: per_frame(plausibility),
            jump_ratio: jump,
        }),
        folds: results.len(),
        fold_log_likelihoods: results
            .iter()
            .map(|(l, k, _)| {
                if *k > 0 {
                    l / *k as f64
                } else {
                    f64::NEG_INFINITY
                }
            })
            .collect(),
    }
}

/// Scores every (form, floor, M = 1..=`max_m`): all on a screening fold, then every M = 1
/// and the [`SCREEN_KEEP`] best mixtures on every fold, and chooses one (see the module
/// documentation). `d` is the pose dimension the table's parameter counts use.
pub fn cross_validate(
    folds: &[FoldData],
    d: usize,
    search: &Search,
    poses: Option<&PoseScorer>,
    progress: &dyn Progress,
) -> Selection {
    let floors = if search.floors.is_empty() {
        &[search.em.floor][..]
    } else {
        search.floors
    };
    let candidates: Vec<(CovarianceForm, f64, usize)> = search
        .forms
        .iter()
        .flat_map(|&f| {
            floors
                .iter()
                .flat_map(move |&floor| (1..=search.max_m.max(1)).map(move |m| (f, floor, m)))
        })
        .collect();
    let s = folds.first().map_or(0, |f| f.theta.ncols());
    let parameters = |&(form, _, m): &(CovarianceForm, f64, usize)| {
        Pgmm::free_parameters(search.kind, form, m, d, s)
    };
    // Largest M first, so the slowest fits start early.
    let by_size = |items: &[(usize, usize)]| {
        let mut order: Vec<usize> = (0..items.len()).collect();
        order.sort_by_key(|&k| std::cmp::Reverse(candidates[items[k].0].2));
        order
    };
    let run = |jobs: &[(usize, usize)]| {
        progress.planned(jobs.len());
        map_in_order(jobs.len(), &by_size(jobs), search.threads, &|k| {
            let (c, f) = jobs[k];
            let result = fit_and_score(folds, f, candidates[c], search, poses);
            progress.finished();
            result
        })
    };
    let screen = (0..folds.len())
        .max_by_key(|&f| (folds[f].x.nrows(), std::cmp::Reverse(f)))
        .unwrap_or(0);
    let screening_jobs: Vec<(usize, usize)> = (0..candidates.len()).map(|c| (c, screen)).collect();
    let screened = run(&screening_jobs);
    let mut rows: Vec<SelectionRow> = candidates
        .iter()
        .zip(&screened)
        .map(|(c, r)| row_of(*c, &[r], parameters(c), poses.is_some()))
        .collect();
    let kept = if folds.len() > 1 {
        keep_after_screening(&rows)
    } else {
        Vec::new()
    };
    let others: Vec<usize> = (0..folds.len()).filter(|&f| f != screen).collect();
    let full_jobs: Vec<(usize, usize)> = kept
        .iter()
        .flat_map(|&c| others.iter().map(move |&f| (c, f)))
        .collect();
    let full = run(&full_jobs);
    for (i, &c) in kept.iter().enumerate() {
        // Fold order: the screening fold's result in its place among the others.
        let mut results: Vec<(usize, &FoldResult)> = others
            .iter()
            .enumerate()
            .map(|(j, &f)| (f, &full[i * others.len() + j]))
            .collect();
        results.push((screen, &screened[c]));
        results.sort_by_key(|&(f, _)| f);
        let results: Vec<&FoldResult> = results.into_iter().map(|(_, r)| r).collect();
        rows[c] = row_of(
            candidates[c],
            &results,
            parameters(&candidates[c]),
            poses.is_some(),
        );
    }
    let complete: Vec<usize> = if folds.len() > 1 {
        kept
    } else {
        (0..rows.len()).collect()
    };
    let chosen = choose(&rows, &complete);
    Selection {
        rows,
        chosen,
        folds: folds.len(),
    }
}

/// How a row ranks against the reference: 0 accurate, smooth and more plausible; 1 accurate
/// and smooth; 2 neither (every row, without pose scores).
fn tier(row: &SelectionRow, reference: Option<&PoseCv>) -> u8 {
    let (Some(p), Some(r)) = (row.poses.as_ref(), reference) else {
        return 2;
    };
    let accurate_and_smooth = p.error <= ERROR_TOLERANCE * r.error && p.jump_ratio <= JUMP_LIMIT;
    let plausible = p.plausibility <= (1.0 - PLAUSIBILITY_GAIN) * r.plausibility;
    match (accurate_and_smooth, plausible) {
        (true, true) => 0,
        (true, false) => 1,
        _ => 2,
    }
}

/// The reference row's pose scores: M = 1 with a full covariance (else any M = 1), the first
/// such; none when any row lacks pose scores.
fn reference_poses(rows: &[SelectionRow]) -> Option<&PoseCv> {
    if rows.iter().any(|r| r.poses.is_none()) {
        return None;
    }
    reference_row(rows).and_then(|i| rows[i].poses.as_ref())
}

fn reference_row(rows: &[SelectionRow]) -> Option<usize> {
    rows.iter()
        .position(|r| (r.m, r.form) == (1, CovarianceForm::Full))
        .or_else(|| rows.iter().position(|r| r.m == 1))
}

/// `among` ordered best first: by tier, then held-out likelihood, then table order.
fn ranked(rows: &[SelectionRow], among: &[usize]) -> Vec<usize> {
    let reference = reference_poses(rows);
    let mut order = among.to_vec();
    order.sort_by(|&a, &b| {
        tier(&rows[a], reference)
            .cmp(&tier(&rows[b], reference))
            .then(
                rows[b]
                    .heldout_log_likelihood
                    .total_cmp(&rows[a].heldout_log_likelihood),
            )
            .then(a.cmp(&b))
    });
    order
}

/// The candidates that go on from screening: every single Gaussian (one per form and floor:
/// one EM run each, cheap, the reference among them) and the [`SCREEN_KEEP`] best mixtures,
/// in table order.
fn keep_after_screening(rows: &[SelectionRow]) -> Vec<usize> {
    let mixtures: Vec<usize> = (0..rows.len()).filter(|&i| rows[i].m > 1).collect();
    let mut kept: Vec<usize> = ranked(rows, &mixtures)
        .into_iter()
        .take(SCREEN_KEEP)
        .chain((0..rows.len()).filter(|&i| rows[i].m == 1))
        .collect();
    kept.sort_unstable();
    kept
}

/// The index of the chosen row among `among` (see the module documentation): the most
/// likely sound candidate (accurate and smooth) is the default; the most likely sound
/// candidate with a plausibility gain replaces it when [`within_spread`] of it; without
/// pose scores, or when no candidate is sound, the most likely.
fn choose(rows: &[SelectionRow], among: &[usize]) -> usize {
    let reference = reference_poses(rows);
    let by_likelihood = |tiers: &[u8]| {
        among
            .iter()
            .copied()
            .filter(|&i| tiers.contains(&tier(&rows[i], reference)))
            .max_by(|&a, &b| {
                rows[a]
                    .heldout_log_likelihood
                    .total_cmp(&rows[b].heldout_log_likelihood)
                    .then(b.cmp(&a))
            })
    };
    let Some(default) = by_likelihood(&[0, 1]).or_else(|| by_likelihood(&[2])) else {
        return 0;
    };
    let mut plausible: Vec<usize> = among
        .iter()
        .copied()
        .filter(|&i| tier(&rows[i], reference) == 0)
        .filter(|&i| within_spread(&rows[i], &rows[default]))
        .collect();
    plausible.sort_by(|&a, &b| {
        rows[b]
            .heldout_log_likelihood
            .total_cmp(&rows[a].heldout_log_likelihood)
            .then(a.cmp(&b))
    });
    plausible.first().copied().unwrap_or(default)
}

/// Whether `row` is not less likely than `default` by more than the fold-to-fold spread:
/// the per-fold differences of held-out likelihood (row less default) have a mean of at
/// least minus their standard error. Rows without the same folds are compared by their
/// pooled likelihood alone.
fn within_spread(row: &SelectionRow, default: &SelectionRow) -> bool {
    let (a, b) = (&row.fold_log_likelihoods, &default.fold_log_likelihoods);
    if a.len() != b.len() || a.len() < 2 {
        return row.heldout_log_likelihood >= default.heldout_log_likelihood;
    }
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let k = d.len() as f64;
    let mean = d.iter().sum::<f64>() / k;
    let variance = d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (k - 1.0);
    mean >= -(variance / k).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folds_are_contiguous_blocks_a_second_away_from_their_training_frames() {
        // 10 s at 10 fps, frames 30..39 missing.
        let frames: Vec<usize> = (0..100).filter(|n| !(30..40).contains(n)).collect();
        let folds = hv_block_folds(&frames, 10).unwrap();
        assert_eq!(folds.len(), FOLDS);
        let mut tested: Vec<usize> = folds.iter().flat_map(|f| f.test.clone()).collect();
        tested.sort_unstable();
        assert_eq!(
            tested,
            (0..frames.len()).collect::<Vec<_>>(),
            "each frame tested once"
        );
        for fold in &folds {
            assert!(fold.test.windows(2).all(|w| w[1] == w[0] + 1), "contiguous");
            for &i in &fold.train {
                for &j in &fold.test {
                    assert!(frames[i].abs_diff(frames[j]) >= 10, "gap of 1 s");
                }
            }
            // Everything a second or more away trains.
            let far = (0..frames.len())
                .filter(|&i| {
                    fold.test
                        .iter()
                        .all(|&j| frames[i].abs_diff(frames[j]) >= 10)
                })
                .count();
            assert_eq!(fold.train.len(), far);
        }
        // Too short: a 2 s take at 30 fps leaves no block 40 training frames.
        let err = hv_block_folds(&(0..60).collect::<Vec<_>>(), 30).unwrap_err();
        assert!(
            err.contains("too short") && err.contains("60 frames"),
            "{err}"
        );
    }

    #[test]
    fn results_come_back_in_item_order_whatever_the_threads() {
        let dispatch: Vec<usize> = (0..50).rev().collect();
        for threads in [1, 2, 7] {
            let out = map_in_order(50, &dispatch, threads, &|i| i * i);
            assert_eq!(out, (0..50).map(|i| i * i).collect::<Vec<_>>());
        }
    }

    /// A row scored on every fold with these per-fold likelihoods (pooled: their mean).
    fn row(
        m: usize,
        floor: f64,
        folds: [f64; FOLDS],
        error: f64,
        plausibility: f64,
        jump: f64,
    ) -> SelectionRow {
        SelectionRow {
            m,
            form: CovarianceForm::Full,
            floor,
            parameters: m,
            heldout_log_likelihood: folds.iter().sum::<f64>() / FOLDS as f64,
            poses: Some(PoseCv {
                error,
                plausibility,
                jump_ratio: jump,
            }),
            folds: FOLDS,
            fold_log_likelihoods: folds.to_vec(),
        }
    }

    #[test]
    fn a_plausibility_gain_wins_only_within_the_fold_to_fold_spread() {
        let rows = vec![
            // The reference: the most likely sound candidate, the default.
            row(1, 1e-3, [-10.0; 4], 2.0, 1.0, 1.2),
            // More plausible, but less likely on every fold: a real loss, never chosen.
            row(2, 1e-3, [-30.0; 4], 2.0, 0.8, 2.0),
            // More plausible and less likely by 2 on average, but by less than the spread
            // of its per-fold differences (6, 4, 2, -20: standard error 6.1).
            row(3, 0.1, [-4.0, -6.0, -8.0, -30.0], 2.05, 0.84, 2.5),
            // More likely still, but each fails one condition: error, gain, smoothness.
            row(4, 0.1, [-8.0; 4], 2.2, 0.7, 2.0),
            row(5, 0.1, [-13.0; 4], 2.0, 0.9, 2.0),
            row(6, 0.1, [-9.0; 4], 2.0, 0.7, 3.5),
        ];
        let all = |rows: &[SelectionRow]| (0..rows.len()).collect::<Vec<_>>();
        assert_eq!(choose(&rows, &all(&rows)), 2, "M = 3");
        // Only rows that ran on every fold can win; a consistent loss keeps the default.
        assert_eq!(choose(&rows, &[0, 1, 3]), 0);
        // The same gain with the loss spread evenly over the folds is a real loss.
        let mut even = rows.clone();
        even[2] = row(3, 0.1, [-12.0; 4], 2.05, 0.84, 2.5);
        assert_eq!(choose(&even, &all(&even)), 0);
        // Screening keeps every single Gaussian and the best four mixtures.
        assert_eq!(keep_after_screening(&rows), vec![0, 1, 2, 3, 4]);
        let mut floors = rows.clone();
        floors[5].m = 1;
        assert_eq!(keep_after_screening(&floors), vec![0, 1, 2, 3, 4, 5]);
        // The default is the most likely sound candidate, a mixture when it is that.
        let mut likely = rows.clone();
        likely[4] = row(5, 0.1, [-9.5; 4], 2.0, 0.9, 2.0);
        assert_eq!(choose(&likely, &[0, 1, 4, 5]), 4, "M = 5");
        // Without any sound candidate the most likely wins.
        assert_eq!(choose(&rows, &[3, 5]), 3);
        let mut without_poses = rows.clone();
        without_poses[2].poses = None;
        assert_eq!(choose(&without_poses, &all(&without_poses)), 3);
    }
}
