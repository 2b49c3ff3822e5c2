//! Model selection for the style mixture: the number of components M and the covariance form
//! by block cross-validated held-out likelihood.
//!
//! Motion capture at 100-120 fps is strongly autocorrelated: neighbouring frames are nearly
//! copies, so BIC's sample count overstates the evidence and picks the largest M tried, and a
//! random frame split leaks each test frame's neighbours into training. Here the frames are
//! cut into one-second blocks, the blocks dealt round-robin into [`FOLDS`] folds, and every
//! candidate (M, form) is fitted on all folds but one and scored by the mean
//! `log P(x | theta)` of the frames of the fold left out. The candidate with the highest
//! mean held-out log-likelihood per frame wins. In: training matrices and each frame's block;
//! out: the [`Selection`] table (what `style fit` prints).

use nalgebra::DMatrix;

use super::pgmm::{self, CovarianceForm, Data, EmOptions, FitKind, Pgmm};

/// Folds of the block cross-validation.
pub const FOLDS: usize = 4;

/// One candidate of the selection table.
#[derive(Clone, Debug)]
pub struct SelectionRow {
    /// Number of components.
    pub m: usize,
    /// Covariance form.
    pub form: CovarianceForm,
    /// Free parameters.
    pub parameters: usize,
    /// Mean held-out `log P(x | theta)` per frame over the folds.
    pub heldout_log_likelihood: f64,
}

/// The table the model was chosen from.
#[derive(Clone, Debug)]
pub struct Selection {
    /// Every candidate, forms in [`CovarianceForm::ALL`] order, M ascending within a form.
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

/// Scores every (form, M = 1..=`max_m`) by block cross-validation, in parallel over the
/// machine's cores; `progress` is called once per finished fit.
pub fn cross_validate(
    data: &Data,
    blocks: &[usize],
    kind: FitKind,
    max_m: usize,
    forms: &[CovarianceForm],
    options: &EmOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Selection {
    let (fold, folds) = folds_of(blocks);
    let candidates: Vec<(CovarianceForm, usize)> = forms
        .iter()
        .flat_map(|&f| (1..=max_m.max(1)).map(move |m| (f, m)))
        .collect();
    // Jobs: (candidate, fold), largest M first so the slowest start early.
    let mut jobs: Vec<(usize, usize)> = (0..candidates.len())
        .flat_map(|c| (0..folds).map(move |f| (c, f)))
        .collect();
    jobs.sort_by_key(|&(c, _)| std::cmp::Reverse(candidates[c].1));
    let split: Vec<(Vec<usize>, Vec<usize>)> = (0..folds)
        .map(|f| (0..fold.len()).partition(|&i| fold[i] != f))
        .collect();
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(jobs.len().max(1));
    let next = std::sync::atomic::AtomicUsize::new(0);
    // Sum of held-out log-likelihoods and held-out frames per candidate.
    let results: Vec<(usize, f64, usize)> = std::thread::scope(|scope| {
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
                        let (form, m) = candidates[c];
                        let (x, theta) = (rows_of(data.x, train), rows_of(data.theta, train));
                        let fold_data = Data {
                            x: &x,
                            theta: &theta,
                        };
                        let model = pgmm::fit(&fold_data, kind, m, &EmOptions { form, ..*options });
                        let (tx, tt) = (rows_of(data.x, test), rows_of(data.theta, test));
                        let ll = mean_log_conditional(&model, &tx, &tt);
                        progress(m);
                        done.push((c, ll * test.len() as f64, test.len()));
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
    for (c, ll, n) in results {
        sums[c].0 += ll;
        sums[c].1 += n;
    }
    let (d, s) = (data.x.ncols(), data.theta.ncols());
    let rows: Vec<SelectionRow> = candidates
        .iter()
        .zip(&sums)
        .map(|(&(form, m), &(ll, n))| SelectionRow {
            m,
            form,
            parameters: Pgmm::free_parameters(kind, form, m, d, s),
            heldout_log_likelihood: if n > 0 {
                ll / n as f64
            } else {
                f64::NEG_INFINITY
            },
        })
        .collect();
    let chosen = rows
        .iter()
        .enumerate()
        .max_by(|a, b| {
            a.1.heldout_log_likelihood
                .total_cmp(&b.1.heldout_log_likelihood)
        })
        .map_or(0, |(i, _)| i);
    Selection {
        rows,
        chosen,
        folds,
    }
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
}
