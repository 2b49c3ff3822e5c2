//! The held-out measurement on real data: on both shared takes, each hv-block test block is
//! held out in turn (1 s left out on either side), the whole fit (PCA, selection by its own
//! hv-block cross-validation, EM) runs on the rest, and the chosen model and one Gaussian
//! are scored on the block. The figures are printed (`inbetween style fit --holdout` prints
//! the same table); the test asserts the protocol: every frame is held out once, no training
//! frame is within a second of its block, and the figures are those of models that never
//! saw the block; and that on those blocks the chosen models are no worse than one Gaussian.
//! The pooled figures are the table of `docs/style.md`, which each test checks for its take.

#[path = "support/docs_table.rs"]
mod docs_table;

use inbetween::style::bvh;
use inbetween::style::eval::Scores;
use inbetween::style::fit::FitOptions;
use inbetween::style::holdout::{self, CHOSEN};
use inbetween::style::pgmm::FitKind;
use inbetween::style::prepared::Prepared;
use inbetween::style::select::{self, Quiet};
use inbetween::style::values::StyleKind;

/// How far the page's figures may be from the held-out fits': log-likelihood per frame,
/// error, plausibility, largest jump over the median.
const TOLERANCE: [f64; 4] = [0.05, 0.005, 0.005, 0.02];

/// docs/style.md's row `row` shows the pooled held-out figures of the chosen models
/// (`best`) and of one Gaussian (`one`).
fn check_page(row: &str, best: &Scores, one: &Scores) {
    let (chosen, single) = ("chosen by selection", "one Gaussian (M = 1, floor 0.001)");
    let t = docs_table::table("style.md", &["take", chosen, single]);
    let mut check = docs_table::Check::default();
    let [l, e, p, j] = TOLERANCE;
    check.note(
        &t,
        &format!(
            "Checked by `tests/style_eval.rs` against the held-out fits now: log-likelihood \
             within {l}, error and plausibility within {e} and {p}, jump ratio within {j}."
        ),
    );
    let v = |s: &Scores| [ll(s), s.error, s.plausibility, s.jump_ratio];
    check.cell(&t, row, chosen, &v(best), &TOLERANCE);
    check.cell(&t, row, single, &v(one), &TOLERANCE);
    let cell = |s: &Scores| {
        format!(
            "{:.2} / {:.3} / {:.3} / {:.2}",
            ll(s),
            s.error,
            s.plausibility,
            s.jump_ratio
        )
    };
    check.finish(&format!("| {row} | {} | {} |", cell(best), cell(one)));
}

fn check(file: &str, kinds: &[StyleKind], row: &str) {
    let Some(data) = testkit::shared_data() else {
        return;
    };
    let motion = bvh::load(&data.join("public/mocap").join(file)).unwrap();
    let prep = Prepared::new(motion, kinds).unwrap();
    let (frames, fps) = (prep.frames(), prep.motion.fps());
    let options = FitOptions::default();
    let h = holdout::holdout(&prep, &options, FitKind::Joint, false, &Quiet).unwrap();
    let gap = (select::GAP_SECONDS * fps as f64) as usize;
    let mut next = 0;
    for b in &h.blocks {
        assert_eq!(
            b.test.0, next,
            "{file}: blocks are contiguous and cover the take"
        );
        next = b.test.1 + 1;
        // Training: every frame at least a second before or after the block.
        let far = (0..frames)
            .filter(|&n| n + gap <= b.test.0 || n >= b.test.1 + gap)
            .count();
        assert_eq!(b.train, far, "{file}: block {:?}", b.test);
        let names: Vec<&str> = b.rows.iter().map(|r| r.method.as_str()).collect();
        assert_eq!(names[0], CHOSEN);
        assert_eq!(names[1], "gated M=1 full floor 0.001");
        assert_eq!(names[2], "nearest training frame");
        println!(
            "{file} block {:?} ({} training frames): chosen M={} floor {}: LL {:.2} vs {:.2}, error {:.3} vs {:.3}, plausibility {:.3} vs {:.3}",
            b.test,
            b.train,
            b.chosen.m,
            b.chosen.floor,
            ll(&b.rows[0].scores),
            ll(&b.rows[1].scores),
            b.rows[0].scores.error,
            b.rows[1].scores.error,
            b.rows[0].scores.plausibility,
            b.rows[1].scores.plausibility
        );
    }
    assert_eq!(next, frames);
    assert_eq!(h.blocks.len(), select::FOLDS);
    let (best, one) = (&h.chosen().scores, &h.reference().scores);
    println!(
        "{file} pooled: held-out LL {:.2} vs {:.2}, error {:.3} vs {:.3}, plausibility {:.3} vs {:.3}, jump ratio {:.2} vs {:.2}",
        ll(best),
        ll(one),
        best.error,
        one.error,
        best.plausibility,
        one.plausibility,
        best.jump_ratio,
        one.jump_ratio
    );
    for s in [best, one] {
        assert!(ll(s).is_finite() && s.error.is_finite() && s.plausibility > 0.0);
    }
    // On blocks no choice saw, the chosen models are no worse than one Gaussian: as likely
    // or more, as accurate within selection's tolerance, as near to performed poses.
    assert!(ll(best) >= ll(one), "{file}: held-out likelihood");
    assert!(
        best.error <= select::ERROR_TOLERANCE * one.error,
        "{file}: error"
    );
    assert!(
        best.plausibility <= one.plausibility,
        "{file}: plausibility"
    );
    // The nearest training frame is plausible by construction but jumps along a curve, and a
    // held-out pose is never a training pose, so it is not exact either.
    let nearest = &h.nearest().scores;
    assert_eq!(nearest.plausibility, 0.0);
    assert!(nearest.error > 0.0);
    assert!(nearest.max_jump > 5.0 * best.max_jump);
    check_page(row, best, one);
}

fn ll(s: &Scores) -> f64 {
    s.heldout_log_likelihood.unwrap()
}

#[test]
fn walk_held_out_blocks_are_a_second_from_everything_their_models_saw() {
    check(
        "131_01.bvh",
        &[StyleKind::Height, StyleKind::Stride],
        "131_01 (`height,stride`)",
    );
}

#[test]
fn boxer_held_out_blocks_are_a_second_from_everything_their_models_saw() {
    check(
        "Boxing_Toes.bvh",
        &[StyleKind::Height, StyleKind::Reach],
        "Boxing_Toes (`height,reach`)",
    );
}
