//! Fitting a style model: the settings, the hv-block cross-validation that chooses the
//! number of components, covariance form and floor (each fold prepared once by
//! [`super::folds`]), and the chosen candidate fitted on every frame.

use super::folds;
use super::model::StyleModel;
use super::pca::Pca;
use super::pgmm::{self, CovarianceForm, Data, EmOptions, FitKind, Pgmm, Synthesis};
use super::prepared::{Prepared, canonical_frames, fit_pca, training_matrices};
use super::select::{self, FLOORS, Progress, Search, Selection};

/// The covariance forms model selection tries by default: full covariances, regularised by
/// the floors. Measured with `inbetween style eval --holdout --every-candidate` on both
/// shared takes: diagonal and tied mixtures score a higher cross-validated likelihood on
/// the training blocks, but that advantage does not carry over to the held-out blocks
/// (diagonal M = 2-3 chosen that way were 5-11 % less plausible there than the 15 % the
/// floored full mixtures gain), so they are left to `--covariance`.
pub const SELECTED_FORMS: [CovarianceForm; 1] = [CovarianceForm::Full];

/// Fitting settings.
#[derive(Clone, Copy, Debug)]
pub struct FitOptions {
    /// PCA dimensions; `None` keeps 95% of the variance (at most 20).
    pub dims: Option<usize>,
    /// Largest number of components model selection tries.
    pub max_components: usize,
    /// The covariance forms model selection tries.
    pub forms: &'static [CovarianceForm],
    /// The per-dimension covariance floors model selection tries ([`EmOptions::floor`]);
    /// the first is the reference single Gaussian's.
    pub floors: &'static [f64],
    /// What EM maximises.
    pub kind: FitKind,
    /// EM settings.
    pub em: EmOptions,
    /// Worker threads for the cross-validation fits; `None`: one per core. The model does
    /// not depend on it.
    pub threads: Option<usize>,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            dims: None,
            max_components: 8,
            forms: &SELECTED_FORMS,
            floors: &FLOORS,
            kind: FitKind::Joint,
            em: EmOptions::default(),
            threads: None,
        }
    }
}

impl FitOptions {
    fn threads(&self) -> usize {
        self.threads.unwrap_or_else(|| {
            std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
        })
    }
}

/// Most frames a fit uses: a longer take is fitted on every k-th frame, the smallest k that
/// keeps it within this (k is [`Fitted::stride`]), so fitting time stays bounded. At 100-120
/// fps neighbouring frames are nearly copies, so little is lost.
pub const MAX_FIT_FRAMES: usize = 6000;

/// Everything a fit of a subset of frames produces.
pub struct Fitted {
    /// The PCA of the training frames.
    pub pca: Pca,
    /// The table the model was chosen from.
    pub selection: Selection,
    /// The chosen candidate, fitted on all the frames.
    pub pgmm: Pgmm,
    /// Every how many frames were used (1: all of them; see [`MAX_FIT_FRAMES`]).
    pub stride: usize,
}

/// Why `frames` of a prepared take cannot teach a style model, if they cannot: the pose or
/// a style value never changes (a fit would divide by its zero variance).
fn unfittable(prep: &Prepared, frames: &[usize]) -> Option<String> {
    let spread = |values: &dyn Fn(usize) -> f64| {
        let n = frames.len().max(1) as f64;
        let mean = frames.iter().map(|&i| values(i)).sum::<f64>() / n;
        let var = frames
            .iter()
            .map(|&i| (values(i) - mean).powi(2))
            .sum::<f64>()
            / n;
        (var, mean)
    };
    let still = |(var, mean): (f64, f64)| var <= 1e-12 * mean.powi(2).max(1.0);
    let f = prep.codec.dims();
    if (0..f).all(|k| still(spread(&|i| prep.features[i * f + k]))) {
        return Some(format!(
            "the pose is the same in all {} frames: there is no motion to learn from",
            frames.len()
        ));
    }
    let s = prep.kinds.len();
    prep.kinds.iter().enumerate().find_map(|(k, kind)| {
        let (var, mean) = spread(&|i| prep.styles[i * s + k]);
        still((var, mean)).then(|| {
            format!(
                "style value `{}` is {mean:.4} in every frame: it cannot steer the pose",
                kind.name()
            )
        })
    })
}

/// Fits PCA on `frames` of a prepared file, chooses M and the covariance form by hv-block
/// cross-validation over them ([`select`], each fold with its own PCA), and fits the chosen
/// candidate on all of them. A take that cannot be fitted (too short for the folds, no
/// motion, a style value that never changes) is an error saying why. Takes over
/// [`MAX_FIT_FRAMES`] frames are subsampled.
pub fn fit_frames(
    prep: &Prepared,
    frames: &[usize],
    options: &FitOptions,
    kind: FitKind,
    progress: &dyn Progress,
) -> Result<Fitted, String> {
    let stride = frames.len().div_ceil(MAX_FIT_FRAMES).max(1);
    let frames: Vec<usize> = frames.iter().copied().step_by(stride).collect();
    let folds = select::hv_block_folds(&frames, prep.motion.fps())?;
    if let Some(why) = unfittable(prep, &frames) {
        return Err(why);
    }
    let mode = match kind {
        FitKind::Conditional => Synthesis::Paper,
        FitKind::Joint => Synthesis::Gated,
    };
    let poses = canonical_frames(prep, &frames);
    let (data, scorers) = folds::prepare(prep, &frames, &poses, &folds, options.dims, mode);
    let pca = fit_pca(prep, &frames, options.dims);
    let search = Search {
        kind,
        max_m: options.max_components,
        forms: options.forms,
        floors: options.floors,
        em: options.em,
        threads: options.threads(),
    };
    let selection = select::cross_validate(
        &data,
        pca.dims(),
        &search,
        Some(&|f: usize, pgmm: &Pgmm| scorers[f].score(pgmm)),
        progress,
    );
    let best = selection.best();
    progress.planned(1);
    let pgmm = fit_on(
        prep,
        &frames,
        &pca,
        options,
        kind,
        (best.m, best.form, best.floor),
    );
    progress.finished();
    Ok(Fitted {
        pca,
        selection,
        pgmm,
        stride,
    })
}

/// Fits one candidate (M, form, floor) on `frames` in the pose space of `pca`.
pub fn fit_on(
    prep: &Prepared,
    frames: &[usize],
    pca: &Pca,
    options: &FitOptions,
    kind: FitKind,
    (m, form, floor): (usize, CovarianceForm, f64),
) -> Pgmm {
    let (x, theta) = training_matrices(prep, pca, frames);
    let data = Data {
        x: &x,
        theta: &theta,
    };
    let em = EmOptions {
        form,
        floor,
        ..options.em
    };
    pgmm::fit(&data, kind, m, &em)
}

impl StyleModel {
    /// Builds the model of a fit (here rather than beside the model, which knows nothing of
    /// fitting).
    pub fn from_fit(prep: &Prepared, frames: &[usize], fitted: Fitted) -> Self {
        StyleModel::new(prep, frames, fitted.pca, fitted.pgmm, fitted.selection.rows)
    }
}
