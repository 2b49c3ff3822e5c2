//! EM recovers a known mixture; synthesis, gates and floors behave as documented.

use super::*;
use crate::seeded_rng::seeded_rng;
use rand::RngExt;
use rand_distr::{Distribution, StandardNormal};

struct Truth {
    alpha: [f64; 3],
    w: [[f64; 3]; 3],
    b: [[f64; 3]; 3],
    theta_mean: [f64; 3],
    sd: f64,
}

const TRUTH: Truth = Truth {
    alpha: [0.5, 0.3, 0.2],
    w: [[1.0, -0.5, 0.0], [0.0, 2.0, 1.0], [-1.0, 0.0, 0.5]],
    b: [[0.0, 0.0, 0.0], [3.0, 0.0, -1.0], [0.0, 3.0, 2.0]],
    theta_mean: [-1.5, 0.0, 1.5],
    sd: 0.1,
};

/// Samples (x, theta) from the known 3-component PGMM (d = 3, s = 1); theta of each
/// component is N(theta_mean_l, 0.7^2).
fn sample(n: usize, seed: u64) -> (DMatrix<f64>, DMatrix<f64>) {
    let mut rng = seeded_rng(seed);
    let mut x = DMatrix::zeros(n, 3);
    let mut theta = DMatrix::zeros(n, 1);
    for i in 0..n {
        let u: f64 = rng.random();
        let l = if u < TRUTH.alpha[0] {
            0
        } else if u < TRUTH.alpha[0] + TRUTH.alpha[1] {
            1
        } else {
            2
        };
        let z: f64 = StandardNormal.sample(&mut rng);
        let t = TRUTH.theta_mean[l] + 0.7 * z;
        theta[(i, 0)] = t;
        for k in 0..3 {
            let e: f64 = StandardNormal.sample(&mut rng);
            x[(i, k)] = TRUTH.w[l][k] * t + TRUTH.b[l][k] + TRUTH.sd * e;
        }
    }
    (x, theta)
}

fn check_recovery(model: &Pgmm) {
    for l in 0..3 {
        // Match by the intercept, which separates the components.
        let c = model
            .components
            .iter()
            .min_by(|a, b| {
                let da: f64 = (0..3).map(|k| (a.z[(k, 1)] - TRUTH.b[l][k]).powi(2)).sum();
                let db: f64 = (0..3).map(|k| (b.z[(k, 1)] - TRUTH.b[l][k]).powi(2)).sum();
                da.total_cmp(&db)
            })
            .unwrap();
        assert!(
            (c.alpha - TRUTH.alpha[l]).abs() < 0.04,
            "alpha {l}: {}",
            c.alpha
        );
        for k in 0..3 {
            assert!(
                (c.z[(k, 0)] - TRUTH.w[l][k]).abs() < 0.05,
                "W {l},{k}: {}",
                c.z
            );
            assert!(
                (c.z[(k, 1)] - TRUTH.b[l][k]).abs() < 0.08,
                "b {l},{k}: {}",
                c.z
            );
            let sd = c.cov[(k, k)].sqrt();
            assert!((sd - TRUTH.sd).abs() < 0.02, "sd {l},{k}: {sd}");
        }
        if let Some(m) = &c.theta_mean {
            assert!(
                (m[0] - TRUTH.theta_mean[l]).abs() < 0.15,
                "theta mean {l}: {m}"
            );
        }
    }
}

#[test]
fn block_cross_validation_picks_three_components_and_recovers_them() {
    let (x, theta) = sample(1500, 7);
    let data = Data {
        x: &x,
        theta: &theta,
    };
    // Independent samples: 50 a "second".
    let frames: Vec<usize> = (0..1500).collect();
    let folds = crate::style::select::hv_block_folds(&frames, 50).unwrap();
    let rows = |m: &DMatrix<f64>, rows: &[usize]| {
        DMatrix::from_fn(rows.len(), m.ncols(), |i, j| m[(rows[i], j)])
    };
    let fold_data: Vec<_> = folds
        .iter()
        .map(|f| crate::style::select::FoldData {
            x: rows(&x, &f.train),
            theta: rows(&theta, &f.train),
            test_x: rows(&x, &f.test),
            test_theta: rows(&theta, &f.test),
        })
        .collect();
    for kind in [FitKind::Conditional, FitKind::Joint] {
        let options = EmOptions::default();
        let search = crate::style::select::Search {
            kind,
            max_m: 5,
            forms: &[CovarianceForm::Full],
            floors: &[options.floor],
            em: options,
            threads: 2,
        };
        let sel = crate::style::select::cross_validate(
            &fold_data,
            3,
            &search,
            None,
            &crate::style::select::Quiet,
        );
        let lls: Vec<f64> = sel.rows.iter().map(|r| r.heldout_log_likelihood).collect();
        assert_eq!(sel.best().m, 3, "{kind:?}: held-out {lls:?}");
        check_recovery(&fit(&data, kind, 3, &options));
    }
}

#[test]
fn diagonal_and_tied_forms_fit_their_shapes() {
    let (x, theta) = sample(900, 5);
    let data = Data {
        x: &x,
        theta: &theta,
    };
    for form in [CovarianceForm::Diagonal, CovarianceForm::Tied] {
        let options = EmOptions {
            form,
            ..EmOptions::default()
        };
        let model = fit(&data, FitKind::Joint, 3, &options);
        assert_eq!(model.form, form);
        for c in &model.components {
            if form == CovarianceForm::Diagonal {
                assert_eq!(c.cov[(0, 1)], 0.0);
            } else {
                assert_eq!(c.cov, model.components[0].cov);
            }
        }
        // The truth has isotropic noise shared by all components: both forms recover it.
        check_recovery(&model);
    }
}

#[test]
fn log_likelihood_never_decreases() {
    let (x, theta) = sample(600, 11);
    let data = Data {
        x: &x,
        theta: &theta,
    };
    for kind in [FitKind::Conditional, FitKind::Joint] {
        for m in [2, 3, 5] {
            let options = EmOptions {
                tolerance: 0.0,
                max_iterations: 60,
                restarts: 2,
                ..EmOptions::default()
            };
            let model = fit(&data, kind, m, &options);
            assert!(
                model.history.len() >= 30,
                "{kind:?} M={m}: ran {}",
                model.history.len()
            );
            for w in model.history.windows(2) {
                assert!(
                    w[1] >= w[0] - 1e-9 * w[0].abs(),
                    "{kind:?} M={m}: {} -> {}",
                    w[0],
                    w[1]
                );
            }
        }
    }
}

#[test]
fn gated_synthesis_follows_the_component_of_the_style_value() {
    let (x, theta) = sample(1500, 3);
    let data = Data {
        x: &x,
        theta: &theta,
    };
    let model = fit(&data, FitKind::Joint, 3, &EmOptions::default()).with_gate_bandwidth(0.0);
    let mut out = [0.0; 3];
    // theta = -2.5 lies in component 0's range only: x ~ W_0 theta + b_0.
    model.synthesise(&[-2.5], Synthesis::Gated, &mut out);
    for k in 0..3 {
        let want = TRUTH.w[0][k] * -2.5 + TRUTH.b[0][k];
        assert!((out[k] - want).abs() < 0.1, "{out:?}");
    }
    // The paper's rule always uses the heaviest component (0 here).
    model.synthesise(&[2.5], Synthesis::Paper, &mut out);
    assert!(
        (out[0] - (TRUTH.w[0][0] * 2.5 + TRUTH.b[0][0])).abs() < 0.1,
        "{out:?}"
    );
}

#[test]
fn gate_bandwidth_spreads_the_switch_between_components() {
    let (x, theta) = sample(1500, 3);
    let data = Data {
        x: &x,
        theta: &theta,
    };
    let fitted = fit(&data, FitKind::Joint, 3, &EmOptions::default());
    let largest_step = |model: &Pgmm| {
        let (mut prev, mut out, mut largest) = ([0.0; 3], [0.0; 3], 0.0f64);
        for i in 0..=600 {
            model.synthesise(&[-3.0 + 0.01 * i as f64], Synthesis::Gated, &mut out);
            if i > 0 {
                let step: f64 = (0..3).map(|k| (out[k] - prev[k]).powi(2)).sum();
                largest = largest.max(step.sqrt());
            }
            prev = out;
        }
        largest
    };
    let sharp = largest_step(&fitted.clone().with_gate_bandwidth(0.0));
    let smooth = largest_step(&fitted.with_gate_bandwidth(GATE_BANDWIDTH));
    assert!(smooth < 0.7 * sharp, "largest step {smooth} vs {sharp}");
}

#[test]
fn free_parameters_follow_the_design_formula() {
    use CovarianceForm::{Diagonal, Full, Tied};
    let k = Pgmm::free_parameters;
    assert_eq!(k(FitKind::Conditional, Full, 1, 2, 1), 2 * 2 + 3);
    assert_eq!(k(FitKind::Conditional, Full, 3, 20, 2), 3 * (60 + 210) + 2);
    assert_eq!(
        k(FitKind::Joint, Full, 3, 20, 2),
        3 * (60 + 210) + 2 + 3 * 5
    );
    assert_eq!(
        k(FitKind::Conditional, Diagonal, 3, 20, 2),
        3 * (60 + 20) + 2
    );
    assert_eq!(k(FitKind::Conditional, Tied, 3, 20, 2), 3 * 60 + 210 + 2);
}
