//! In-between quality against real drawn frames (DESIGN section 7).
//!
//! Given the frames of one drawn sequence, every triplet (i, i+2) -> i+1 asks a method to
//! synthesise phase 0.5 from frames i and i+2 and compares it with the real frame i+1:
//! silhouette IoU (alpha >= 128), symmetric Chamfer distance between silhouette boundaries,
//! and PSNR of RGB where both are opaque; beside them the ghost area of each synthesised
//! frame and of the real one (the share of the silhouette that is half transparent, a
//! measure of double exposure). Two baselines come built in: a floating-point
//! cross-dissolve of i and i+2, and copying frame i; [`peer`] runs ffmpeg's
//! motion-compensated interpolation as a method a user could pick instead. Frames of
//! different sizes are placed on one canvas by their bottom centre (feet on the ground).

mod metrics;
pub mod peer;
mod sequence;

pub use metrics::{
    FloatFrame, FrameScore, GHOST_MAX_ALPHA, GHOST_MIN_ALPHA, PSNR_IDENTICAL_DB, SILHOUETTE_ALPHA,
    ghost_area, score, silhouette,
};
pub use sequence::{Sequence, glob_match, load_sequence};

use crate::raster::Pixmap;

/// The scores of every method on one triplet.
#[derive(Clone, Debug, serde::Serialize)]
pub struct TripletScores {
    /// File name of frame i.
    pub first: String,
    /// File name of frame i+1, the truth.
    pub middle: String,
    /// File name of frame i+2.
    pub last: String,
    /// One score per method, in the report's method order.
    pub scores: Vec<FrameScore>,
    /// Ghost area of the real middle frame: what a method's `ghost` is judged against.
    pub truth_ghost: f64,
}

/// A whole sequence's evaluation: per-triplet scores and per-method means.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Report {
    /// Method names, in column order.
    pub methods: Vec<String>,
    /// Every triplet.
    pub triplets: Vec<TripletScores>,
    /// Mean score per method.
    pub means: Vec<FrameScore>,
    /// Mean ghost area of the real middle frames.
    pub truth_ghost: f64,
}

/// A way of making the in-between at phase 0.5 from two canvas-aligned frames.
pub type Method<'a> = (
    &'a str,
    &'a dyn Fn(&Pixmap, &Pixmap) -> anyhow::Result<FloatFrame>,
);

/// Runs `methods` (then the two baselines) over every triplet of `seq`.
pub fn evaluate(
    seq: &Sequence,
    methods: &[Method<'_>],
    mut progress: impl FnMut(usize, usize),
) -> anyhow::Result<Report> {
    let n = seq.frames.len();
    anyhow::ensure!(
        n >= 3,
        "a sequence needs at least 3 frames for one triplet, found {n}"
    );
    let mut names: Vec<String> = methods.iter().map(|(m, _)| m.to_string()).collect();
    names.push("cross-dissolve".into());
    names.push("copy-first".into());
    let mut triplets = Vec::with_capacity(n - 2);
    for i in 0..n - 2 {
        progress(i, n - 2);
        let (a, truth, b) = (&seq.frames[i], &seq.frames[i + 1], &seq.frames[i + 2]);
        let want = FloatFrame::from_pixmap(&truth.1);
        let mut scores = Vec::with_capacity(names.len());
        for (name, method) in methods {
            let got = method(&a.1, &b.1)
                .map_err(|e| e.context(format!("{name} on {} and {}", a.0, b.0)))?;
            scores.push(score(&got, &want));
        }
        scores.push(score(&cross_dissolve(&a.1, &b.1), &want));
        scores.push(score(&FloatFrame::from_pixmap(&a.1), &want));
        triplets.push(TripletScores {
            first: a.0.clone(),
            middle: truth.0.clone(),
            last: b.0.clone(),
            scores,
            truth_ghost: ghost_area(&want),
        });
    }
    progress(n - 2, n - 2);
    let mean = |f: &dyn Fn(&TripletScores) -> f64| {
        triplets.iter().map(f).sum::<f64>() / triplets.len() as f64
    };
    let means = (0..names.len())
        .map(|m| FrameScore {
            iou: mean(&|t| t.scores[m].iou),
            chamfer: mean(&|t| t.scores[m].chamfer),
            psnr: mean(&|t| t.scores[m].psnr),
            ghost: mean(&|t| t.scores[m].ghost),
        })
        .collect();
    let truth_ghost = mean(&|t| t.truth_ghost);
    Ok(Report {
        methods: names,
        triplets,
        means,
        truth_ghost,
    })
}

/// The 50/50 cross-dissolve of two frames in floating point (premultiplied).
pub fn cross_dissolve(a: &Pixmap, b: &Pixmap) -> FloatFrame {
    let (fa, fb) = (FloatFrame::from_pixmap(a), FloatFrame::from_pixmap(b));
    FloatFrame {
        width: fa.width,
        height: fa.height,
        pixels: fa
            .pixels
            .iter()
            .zip(&fb.pixels)
            .map(|(x, y)| std::array::from_fn(|c| 0.5 * (x[c] + y[c])))
            .collect(),
    }
}

impl Report {
    /// A plain-text table of the means, one row per method, then the real middle frames'
    /// ghost area (the level a method's ghost column is compared with).
    pub fn table(&self) -> String {
        const TRUTH: &str = "real middle frame";
        let width = self
            .methods
            .iter()
            .map(|m| m.len())
            .chain([TRUTH.len()])
            .max()
            .unwrap_or(0);
        let mut out = format!(
            "{:<width$}  {:>8}  {:>10}  {:>9}  {:>7}\n",
            "method", "IoU", "Chamfer px", "PSNR dB", "ghost"
        );
        for (m, s) in self.methods.iter().zip(&self.means) {
            out += &format!(
                "{m:<width$}  {:>8.4}  {:>10.3}  {:>9.2}  {:>7.4}\n",
                s.iou, s.chamfer, s.psnr, s.ghost
            );
        }
        out += &format!(
            "{TRUTH:<width$}  {:>8}  {:>10}  {:>9}  {:>7.4}\n",
            "-", "-", "-", self.truth_ghost
        );
        out
    }
}
