//! Model selection for the style mixture: the number of components M and the covariance form
//! by block cross-validated held-out likelihood.
//!
//! Motion capture at 100-120 fps is strongly autocorrelated: neighbouring frames are nearly
//! copies, so BIC's sample count overstates the evidence and picks the largest M tried, and a
//! random frame split leaks each test frame's neighbours into training. Here the frames are
//! cut into one-second blocks, the blocks dealt round-robin into [`FOLDS`] folds, and every
//! candidate (M, form) is fitted on all folds but one and scored by the mean
//! `log P(x | theta)` of the frames of the fold left out.
//!
//! Candidates are (covariance form, covariance floor, M): the floor (a lower bound on each
//! component's variance per pose dimension, relative to the data's) keeps a component from
//! shrinking onto a few nearly identical frames, which the held-out frames then find
//! extremely unlikely.
//!
//! Likelihood alone picks the broadest model: on both shared takes it prefers one Gaussian,
//! whose synthesised poses are the average of everything the performer did at a style value
//! and so far from any pose anyone performed. When a [`PoseScorer`] is given, every fold's
//! model also synthesises the poses of its held-out frames from their style values, and the
//! most likely candidate wins among those whose poses are [`PLAUSIBILITY_GAIN`] nearer to
//! performed ones than the reference's (M = 1 with a full covariance and the first floor,
//! the paper's single Gaussian), with at most [`ERROR_TOLERANCE`] times its pose error, and
//! smooth along a style curve on every fold (largest jump at most [`JUMP_LIMIT`] times the
//! median). Without a scorer, or when no candidate qualifies, the most likely candidate wins.
//! Everything is measured on the training blocks given; in: training matrices and each
//! frame's block; out: the [`Selection`] table (what `style fit` prints).

use nalgebra::DMatrix;

use super::pgmm::{self, CovarianceForm, Data, EmOptions, FitKind, Pgmm};

/// Folds of the block cross-validation.
pub const FOLDS: usize = 4;

/// Largest cross-validated pose error a candidate may have, as a multiple of the reference's.
pub const ERROR_TOLERANCE: f64 = 1.05;

/// How much nearer to performed poses (cross-validated plausibility distance, relative to the
/// reference's) a candidate's poses must be for its plausibility to count as a gain.
pub const PLAUSIBILITY_GAIN: f64 = 0.15;

/// Largest jump along a fold's style curve, as a multiple of the median jump, a candidate may
/// show on any fold.
pub const JUMP_LIMIT: f64 = 3.0;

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

/// Scores a fold's model on poses: called with the model, the training rows and the
/// held-out rows (indices into the fitted data's rows).
pub type PoseScorer<'a> = dyn Fn(&Pgmm, &[usize], &[usize]) -> PoseScores + Sync + 'a;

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
    /// Mean held-out `log P(x | theta)` per frame over the folds.
    pub heldout_log_likelihood: f64,
    /// Cross-validated pose scores, when selection scored poses.
    pub poses: Option<PoseCv>,
}

/// The table the model was chosen from.
#[derive(Clone, Debug)]
pub struct Selection {
    /// Every candidate: forms in the order given, floors in the order given within a form, M
    /// ascending within a floor.
    pub rows: Vec<SelectionRow>,
    /// Index of the chosen row.
    pub chosen: usize,
    /// Folds actually used (fewer than [`FOLDS`] for a take of few seconds).
    pub folds: usize,
}

impl Selection {
    /// The chosen row.
    pub fn best(&self) -> &SelectionRow {
        &self.rows[self.chosen]
    }
}

/// The fold of each sample: blocks (in order of first appearance) dealt round-robin. A take
/// shorter than two blocks is cut into quarters instead.
fn folds_of(blocks: &[usize]) -> (Vec<usize>, usize) {
    let mut distinct: Vec<usize> = blocks.to_vec();
    distinct.sort_unstable();
    distinct.dedup();
    if distinct.len() >= 2 {
        let folds = FOLDS.min(distinct.len());
        let fold = blocks
            .iter()
            .map(|b| distinct.binary_search(b).unwrap_or(0) % folds)
            .collect();
        return (fold, folds);
    }
    let n = blocks.len();
    let quarter = n.div_ceil(FOLDS).max(1);
    let folds = n.div_ceil(quarter).max(1);
    ((0..n).map(|i| i / quarter).collect(), folds)
}

fn rows_of(m: &DMatrix<f64>, rows: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), m.ncols(), |i, j| m[(rows[i], j)])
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

/// Scores every (form, floor, M = 1..=`max_m`) by block cross-validation, in parallel over the
/// machine's cores, and chooses one (see the module documentation; `poses` scores the
/// folds' synthesised poses); `progress` is called once per finished fit.
#[allow(clippy::too_many_arguments)]
pub fn cross_validate(
    data: &Data,
    blocks: &[usize],
    kind: FitKind,
    max_m: usize,
    forms: &[CovarianceForm],
    floors: &[f64],
    options: &EmOptions,
    poses: Option<&PoseScorer>,
    progress: &(dyn Fn(usize) + Sync),
) -> Selection {
    let (fold, folds) = folds_of(blocks);
    let floors = if floors.is_empty() {
        &[options.floor][..]
    } else {
        floors
    };
    let candidates: Vec<(CovarianceForm, f64, usize)> = forms
        .iter()
        .flat_map(|&f| {
            floors
                .iter()
                .flat_map(move |&floor| (1..=max_m.max(1)).map(move |m| (f, floor, m)))
        })
        .collect();
    // Jobs: (candidate, fold), largest M first so the slowest start early.
    let mut jobs: Vec<(usize, usize)> = (0..candidates.len())
        .flat_map(|c| (0..folds).map(move |f| (c, f)))
        .collect();
    jobs.sort_by_key(|&(c, _)| std::cmp::Reverse(candidates[c].2));
    let split: Vec<(Vec<usize>, Vec<usize>)> = (0..folds)
        .map(|f| (0..fold.len()).partition(|&i| fold[i] != f))
        .collect();
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(jobs.len().max(1));
    let next = std::sync::atomic::AtomicUsize::new(0);
    // Per finished job: candidate, sum of held-out log-likelihoods, held-out frames and the
    // pose scores.
    let results: Vec<(usize, f64, usize, Option<PoseScores>)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(&(c, f)) = jobs.get(k) else {
                            break done;
                        };
                        let (train, test) = &split[f];
                        let (form, floor, m) = candidates[c];
                        let (x, theta) = (rows_of(data.x, train), rows_of(data.theta, train));
                        let fold_data = Data {
                            x: &x,
                            theta: &theta,
                        };
                        let em = EmOptions {
                            form,
                            floor,
                            ..*options
                        };
                        let model = pgmm::fit(&fold_data, kind, m, &em);
                        let (tx, tt) = (rows_of(data.x, test), rows_of(data.theta, test));
                        let ll = mean_log_conditional(&model, &tx, &tt);
                        let scores = poses.map(|score| score(&model, train, test));
                        progress(m);
                        done.push((c, ll * test.len() as f64, test.len(), scores));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap_or_default())
            .collect()
    });
    let mut sums = vec![(0.0, 0usize); candidates.len()];
    // Error sum, plausibility sum, largest jump ratio.
    let mut pose_sums = vec![(0.0, 0.0, 0.0f64); candidates.len()];
    for (c, ll, n, scores) in results {
        sums[c].0 += ll;
        sums[c].1 += n;
        if let Some(p) = scores {
            pose_sums[c].0 += p.error_sum;
            pose_sums[c].1 += p.plausibility_sum;
            pose_sums[c].2 = pose_sums[c].2.max(p.jump_ratio);
        }
    }
    let (d, s) = (data.x.ncols(), data.theta.ncols());
    let rows: Vec<SelectionRow> = candidates
        .iter()
        .zip(sums.iter().zip(&pose_sums))
        .map(
            |(&(form, floor, m), (&(ll, n), &(error, plausibility, jump)))| {
                let per_frame = |v: f64| if n > 0 { v / n as f64 } else { f64::INFINITY };
                SelectionRow {
                    m,
                    form,
                    floor,
                    parameters: Pgmm::free_parameters(kind, form, m, d, s),
                    heldout_log_likelihood: -per_frame(-ll),
                    poses: poses.map(|_| PoseCv {
                        error: per_frame(error),
                        plausibility: per_frame(plausibility),
                        jump_ratio: jump,
                    }),
                }
            },
        )
        .collect();
    let chosen = choose(&rows);
    Selection {
        rows,
        chosen,
        folds,
    }
}

/// The index of the chosen row: with pose scores, the most likely candidate among those
/// that are at least [`PLAUSIBILITY_GAIN`] more plausible than the reference, at most
/// [`ERROR_TOLERANCE`] times its pose error and smooth on every fold (see the module
/// documentation); without pose scores, or when no candidate qualifies, the most likely.
fn choose(rows: &[SelectionRow]) -> usize {
    let most_likely = |rows: &mut dyn Iterator<Item = (usize, &SelectionRow)>| {
        rows.max_by(|a, b| {
            a.1.heldout_log_likelihood
                .total_cmp(&b.1.heldout_log_likelihood)
        })
        .map(|(i, _)| i)
    };
    let by_likelihood = most_likely(&mut rows.iter().enumerate()).unwrap_or(0);
    if rows.iter().any(|r| r.poses.is_none()) {
        return by_likelihood;
    }
    let Some(reference) = rows
        .iter()
        .find(|r| (r.m, r.form) == (1, CovarianceForm::Full))
        .or_else(|| rows.iter().find(|r| r.m == 1))
        .and_then(|r| r.poses)
    else {
        return by_likelihood;
    };
    let qualifies = |p: &PoseCv| {
        p.plausibility <= (1.0 - PLAUSIBILITY_GAIN) * reference.plausibility
            && p.error <= ERROR_TOLERANCE * reference.error
            && p.jump_ratio <= JUMP_LIMIT
    };
    most_likely(
        &mut rows
            .iter()
            .enumerate()
            .filter(|(_, r)| r.poses.as_ref().is_some_and(qualifies)),
    )
    .unwrap_or(by_likelihood)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_are_dealt_round_robin_into_folds() {
        let blocks = [0, 0, 1, 1, 2, 4, 4, 5, 6];
        let (fold, folds) = folds_of(&blocks);
        assert_eq!(folds, 4);
        assert_eq!(fold, vec![0, 0, 1, 1, 2, 3, 3, 0, 1]);
        let (fold, folds) = folds_of(&[7; 8]);
        assert_eq!(folds, 4);
        assert_eq!(fold, vec![0, 0, 1, 1, 2, 2, 3, 3]);
    }

    fn row(
        m: usize,
        floor: f64,
        ll: f64,
        error: f64,
        plausibility: f64,
        jump: f64,
    ) -> SelectionRow {
        SelectionRow {
            m,
            form: CovarianceForm::Full,
            floor,
            parameters: m,
            heldout_log_likelihood: ll,
            poses: Some(PoseCv {
                error,
                plausibility,
                jump_ratio: jump,
            }),
        }
    }

    #[test]
    fn the_most_likely_candidate_with_a_plausibility_gain_wins() {
        let rows = vec![
            // The reference: most likely, but not more plausible than itself.
            row(1, 1e-3, -10.0, 2.0, 1.0, 1.2),
            // Plausible enough, but less likely than the next one.
            row(2, 1e-3, -30.0, 2.0, 0.8, 2.0),
            row(3, 0.1, -20.0, 2.05, 0.84, 2.5),
            // More likely still, but each fails one condition.
            row(4, 0.1, -12.0, 2.2, 0.7, 2.0),
            row(5, 0.1, -13.0, 2.0, 0.9, 2.0),
            row(6, 0.1, -14.0, 2.0, 0.7, 3.5),
        ];
        assert_eq!(choose(&rows), 2);
        // Without a qualifying candidate the most likely wins.
        assert_eq!(choose(&rows[..1]), 0);
        let mut without_poses = rows.clone();
        without_poses[2].poses = None;
        assert_eq!(choose(&without_poses), 0);
    }
}
