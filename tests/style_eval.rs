//! The acceptance measurement on real data (walking file, style height,stride): hold out every
//! 4th one-second block, fit M = 1..8, and check that the default (gated) synthesis with M
//! chosen by BIC keeps the error within 10% of M = 1 and is at least 10% more plausible.
//! (`inbetween style eval --holdout` prints the full tables for both files.)

use inbetween::style::bvh;
use inbetween::style::eval;
use inbetween::style::model::{FitOptions, Prepared};
use inbetween::style::values::StyleKind;

#[test]
fn gated_mixture_chosen_by_bic_is_as_accurate_and_more_plausible_than_one_gaussian() {
    let Some(data) = inbetween::testdata::shared_data() else {
        return;
    };
    let motion = bvh::load(&data.join("public/mocap/131_01.bvh")).unwrap();
    let prep = Prepared::new(motion, &[StyleKind::Height, StyleKind::Stride]).unwrap();
    let h = eval::holdout(&prep, &FitOptions::default(), &|_| {});
    assert_eq!(h.split, (754, 240));
    let row = |name: String| {
        h.rows
            .iter()
            .find(|r| r.method == name)
            .unwrap()
            .scores
            .clone()
    };
    let one = row("gated M=1".into());
    let best = row(format!("gated M={}", h.bic_joint));
    assert!(
        best.error <= 1.1 * one.error,
        "error {} vs {}",
        best.error,
        one.error
    );
    assert!(
        best.plausibility <= 0.9 * one.plausibility,
        "plausibility {} vs {}",
        best.plausibility,
        one.plausibility
    );
    // The nearest training frame is plausible by construction but jumps along a curve.
    let nearest = h.rows.last().unwrap().scores.clone();
    assert_eq!(nearest.plausibility, 0.0);
    assert!(nearest.max_jump > 5.0 * best.max_jump);
}
