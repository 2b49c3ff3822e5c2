//! The acceptance measurement on real data: on both shared takes, hold out every 4th
//! one-second block, choose M and the covariance floor by block cross-validation on the rest
//! (joint fit, gated synthesis; the held-out blocks take no part in the choice), and compare
//! the chosen model with M = 1 (full covariance, the smallest floor) on the held-out blocks:
//! at least as likely, at most 5 % more pose error, poses at least 15 % nearer to performed
//! ones, and smooth along a style ellipse. (`inbetween style eval --holdout` prints the full
//! tables.)

use inbetween::style::bvh;
use inbetween::style::eval;
use inbetween::style::model::{FitOptions, Prepared};
use inbetween::style::pgmm::Synthesis;
use inbetween::style::values::StyleKind;

fn check(file: &str, kinds: &[StyleKind], split: (usize, usize)) {
    let Some(data) = inbetween::testdata::shared_data() else {
        return;
    };
    let motion = bvh::load(&data.join("public/mocap").join(file)).unwrap();
    let prep = Prepared::new(motion, kinds).unwrap();
    let options = FitOptions::default();
    let h = eval::holdout(&prep, &options, false, &|_| {});
    assert_eq!(h.split, split);
    let one = h
        .reference(Synthesis::Gated, &options)
        .unwrap()
        .scores
        .clone();
    let best = h.chosen(Synthesis::Gated).unwrap();
    let (name, best) = (&best.method, best.scores.clone());
    println!(
        "{file}: {name}: held-out LL {:.2} vs {:.2}, error {:.3} vs {:.3}, plausibility {:.3} vs {:.3}, jump ratio {:.2}",
        ll(&best),
        ll(&one),
        best.error,
        one.error,
        best.plausibility,
        one.plausibility,
        best.jump_ratio
    );
    assert!(
        ll(&best) >= ll(&one),
        "{file} {name}: held-out LL {} vs {}",
        ll(&best),
        ll(&one)
    );
    assert!(
        best.error <= 1.05 * one.error,
        "{file} {name}: error {} vs {}",
        best.error,
        one.error
    );
    assert!(
        best.plausibility <= 0.85 * one.plausibility,
        "{file} {name}: plausibility {} vs {}",
        best.plausibility,
        one.plausibility
    );
    assert!(
        best.jump_ratio <= 3.0,
        "{file} {name}: jump ratio {}",
        best.jump_ratio
    );
    // The nearest training frame is plausible by construction but jumps along a curve.
    let nearest = h.rows.last().unwrap().scores.clone();
    assert_eq!(nearest.plausibility, 0.0);
    assert!(nearest.max_jump > 5.0 * best.max_jump);
}

fn ll(s: &eval::Scores) -> f64 {
    s.heldout_log_likelihood.unwrap()
}

#[test]
fn chosen_walk_model_is_as_likely_accurate_and_smooth_as_one_gaussian_and_more_plausible() {
    check(
        "131_01.bvh",
        &[StyleKind::Height, StyleKind::Stride],
        (754, 240),
    );
}

#[test]
fn chosen_boxer_model_is_as_likely_accurate_and_smooth_as_one_gaussian_and_more_plausible() {
    check(
        "Boxing_Toes.bvh",
        &[StyleKind::Height, StyleKind::Reach],
        (2369, 700),
    );
}
