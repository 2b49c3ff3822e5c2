//! Acceptance tests of the RJMCMC regression (issue 4): the sampler targets the right
//! distribution, recovers a known field, and its closed-form marginal likelihood is the
//! integral it claims to be.

use inbetween::regress::{
    AxisPrior, BasisFamily, Erbf, ErbfFamily, FieldSettings, GammaPrior, InputPoints, Likelihood,
    RegressError, RegressionData, SamplerSettings, fit_displacement_field, log_marginal_likelihood,
    sample,
};
use inbetween::seeded_rng::seeded_rng;
use nalgebra::{DMatrix, Point2, Rotation2, Vector2};
use rand_distr::{Distribution, Normal};

/// A closed, wobbly contour filling a 96 x 128 box, `n` anchors, and positions halfway
/// between consecutive anchors (held out from the fit).
fn contour(n: usize) -> (Vec<Point2<f64>>, Vec<Point2<f64>>) {
    let at = |s: f64| {
        let t = s * std::f64::consts::TAU;
        let wobble = 1.0 + 0.12 * (3.0 * t).cos() + 0.05 * (5.0 * t + 1.0).sin();
        Point2::new(
            48.0 + 40.0 * wobble * t.cos(),
            64.0 + 56.0 * wobble * t.sin(),
        )
    };
    let anchors = (0..n).map(|i| at(i as f64 / n as f64)).collect();
    let between = (0..n).map(|i| at((i as f64 + 0.5) / n as f64)).collect();
    (anchors, between)
}

/// A twist about an interior point: rotation by an angle that fades with distance.
fn twist(u: &Point2<f64>) -> Vector2<f64> {
    let centre = Point2::new(44.0, 58.0);
    let d = u - centre;
    let angle = 0.3 * (-d.norm_squared() / (2.0 * 35.0f64.powi(2))).exp();
    Rotation2::new(angle) * d - d
}

#[test]
fn recovers_a_twist_field_and_its_noise_level() {
    let (anchors, between) = contour(300);
    let noise = Normal::new(0.0, 0.5).unwrap();
    let mut rng = seeded_rng(7);
    let targets: Vec<Point2<f64>> = anchors
        .iter()
        .map(|u| {
            let jitter = Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng));
            u + twist(u) + jitter
        })
        .collect();
    let settings = FieldSettings {
        sampler: SamplerSettings {
            seed: 11,
            ..SamplerSettings::default()
        },
        ..FieldSettings::default()
    };
    let field = fit_displacement_field(&anchors, &targets, &settings).unwrap();
    let rms = |points: &[Point2<f64>]| {
        let predicted = field.mean(points).unwrap();
        let sum: f64 = points
            .iter()
            .zip(&predicted)
            .map(|(u, r)| (r - twist(u)).norm_squared())
            .sum();
        (sum / points.len() as f64).sqrt()
    };
    let d = field.diagnostics();
    let (at_anchors, held_out) = (rms(&anchors), rms(&between));
    println!(
        "twist: RMS error {at_anchors:.4} px at anchors, {held_out:.4} px between; \
         noise sigma {:.4}; mean k {:.2}; acceptance birth {:.3} death {:.3} move {:.3}; \
         residual RMS {:.4} px; {:?}",
        d.sampler.noise_sigma,
        d.sampler.mean_k,
        d.sampler.birth.rate(),
        d.sampler.death.rate(),
        d.sampler.movement.rate(),
        d.residual_rms,
        d.sampler.elapsed
    );
    assert!(at_anchors < 0.25, "RMS error at anchors {at_anchors}");
    assert!(held_out < 0.25, "RMS error between anchors {held_out}");
    assert!(
        (d.sampler.noise_sigma - 0.5).abs() < 0.1,
        "noise sigma {}",
        d.sampler.noise_sigma
    );
    assert!(d.sampler.mean_k >= 1.0, "mean k {}", d.sampler.mean_k);
    // The posterior standard deviation is small where the data are, and finite.
    let std = field.std(&between).unwrap();
    let mean_std = std.iter().map(|s| s.norm()).sum::<f64>() / std.len() as f64;
    println!("twist: mean posterior std between anchors {mean_std:.4} px");
    assert!(mean_std > 0.0 && mean_std < 0.5, "mean std {mean_std}");
}

#[test]
fn same_seed_gives_the_same_field_bit_for_bit() {
    let (anchors, between) = contour(60);
    let targets: Vec<Point2<f64>> = anchors.iter().map(|u| u + twist(u)).collect();
    let settings = FieldSettings {
        sampler: SamplerSettings {
            burn_in: 500,
            samples: 1000,
            seed: 5,
            ..SamplerSettings::default()
        },
        ..FieldSettings::default()
    };
    let bits = |settings: &FieldSettings| -> Vec<u64> {
        let field = fit_displacement_field(&anchors, &targets, settings).unwrap();
        let mean = field.mean(&between).unwrap();
        let std = field.std(&between).unwrap();
        mean.iter()
            .chain(&std)
            .flat_map(|v| [v.x.to_bits(), v.y.to_bits()])
            .collect()
    };
    let first = bits(&settings);
    assert_eq!(first, bits(&settings));
    let other_seed = FieldSettings {
        sampler: SamplerSettings {
            seed: 6,
            ..settings.sampler.clone()
        },
        ..settings.clone()
    };
    assert_ne!(first, bits(&other_seed));
}

#[test]
fn with_a_constant_likelihood_k_follows_its_uniform_prior() {
    let (anchors, _) = contour(30);
    let inputs =
        InputPoints::from_rows(2, anchors.iter().flat_map(|p| [p.x, p.y]).collect()).unwrap();
    let linear = DMatrix::from_fn(30, 3, |i, j| match j {
        0 => 1.0,
        1 => anchors[i].x / 100.0,
        _ => anchors[i].y / 100.0,
    });
    let outputs = DMatrix::from_fn(30, 2, |i, c| ((i * 7 + c * 3) % 11) as f64 - 5.0);
    let data = RegressionData::new(inputs.clone(), linear, outputs).unwrap();
    let family = ErbfFamily::new(&inputs, 150.0, AxisPrior::default());
    let k_max = 5;
    let settings = SamplerSettings {
        burn_in: 1000,
        samples: 300_000,
        k_max,
        likelihood: Likelihood::Constant,
        std_every: 1000,
        seed: 3,
        ..SamplerSettings::default()
    };
    let posterior = sample(&family, &data, &[], &settings).unwrap();
    // Thin well past the walk's mixing time (second eigenvalue about 0.91 per step).
    let thin = 100;
    let mut counts = vec![0u64; k_max + 1];
    for &k in posterior.diagnostics.k_trace.iter().step_by(thin) {
        counts[k as usize] += 1;
    }
    let total: u64 = counts.iter().sum();
    let expected = total as f64 / (k_max + 1) as f64;
    let chi2: f64 = counts
        .iter()
        .map(|&c| (c as f64 - expected).powi(2) / expected)
        .sum();
    println!("constant likelihood: k counts {counts:?}, chi-square {chi2:.2} (5 df)");
    // 5 degrees of freedom: P(chi2 > 20.52) = 0.001.
    assert!(chi2 < 20.52, "chi-square {chi2} for counts {counts:?}");
}

/// Trapezoid sum of `f` over a 2-D grid centred at 0 with half-width `half` and step `h`.
fn grid_sum(half: f64, h: f64, mut f: impl FnMut(f64, f64) -> f64) -> f64 {
    let steps = (half / h).ceil() as i64;
    let mut sum = 0.0;
    for i in -steps..=steps {
        for j in -steps..=steps {
            sum += f(i as f64 * h, j as f64 * h);
        }
    }
    sum * h * h
}

#[test]
fn closed_form_marginal_likelihood_matches_brute_force_integration() {
    // Six points, an intercept (flat prior), one ERBF (coefficient precision p), two
    // outputs sharing sigma^2 ~ InvGamma(a0, b0).
    let points = [
        [0.0, 0.0],
        [1.0, 0.3],
        [2.0, 1.0],
        [0.5, 2.0],
        [1.7, 1.6],
        [2.4, 0.2],
    ];
    let ys = [
        [0.3, -0.5, 1.2, 0.8, -0.1, 0.4],
        [-0.2, 0.6, 0.1, -0.9, 0.5, 0.3],
    ];
    let n = points.len();
    let inputs = InputPoints::from_rows(2, points.iter().flatten().copied().collect()).unwrap();
    let linear = DMatrix::from_element(n, 1, 1.0);
    let outputs = DMatrix::from_fn(n, 2, |i, c| ys[c][i]);
    let data = RegressionData::new(inputs.clone(), linear, outputs).unwrap();
    let family = ErbfFamily::new(&inputs, 3.0, AxisPrior::default());
    let kernel = Erbf::new([1.0, 1.0], 0.4, 1.0, 0.6);
    let precision = 0.5;
    let prior = GammaPrior {
        shape: 1.0,
        rate: 0.5,
    };
    let closed = log_marginal_likelihood(&family, &data, &[kernel], precision, prior).unwrap();

    let eta: Vec<f64> = points.iter().map(|p| family.eval(&kernel, p)).collect();
    // Grid design only: the curvature of the coefficient integrand in w, per unit tau.
    let lambda = nalgebra::Matrix2::new(
        n as f64,
        eta.iter().sum(),
        eta.iter().sum(),
        eta.iter().map(|e| e * e).sum::<f64>() + precision,
    );
    let eig = lambda.symmetric_eigenvalues();
    let (lmin, lmax) = (eig.min(), eig.max());
    let two_pi = std::f64::consts::TAU;
    // Integral over (intercept, beta) of likelihood x prior, for one output, given tau.
    let coefficient_integral = |y: &[f64; 6], tau: f64| {
        let sigma = tau.powf(-0.5);
        let h = 0.4 * sigma / lmax.sqrt();
        let half = 3.0 + 12.0 * sigma / lmin.sqrt();
        let log_norm = 0.5 * n as f64 * (tau / two_pi).ln() + 0.5 * (tau * precision / two_pi).ln();
        grid_sum(half, h, |w0, beta| {
            let sq: f64 = (0..n).map(|i| (y[i] - w0 - beta * eta[i]).powi(2)).sum();
            (log_norm - 0.5 * tau * (sq + precision * beta * beta)).exp()
        })
    };
    // Outer integral over tau = exp(t): Gamma(shape 1, rate b0) density times both outputs.
    let dt = 0.05;
    let mut total = 0.0;
    let mut peak: f64 = 0.0;
    let mut t = (1e-4f64).ln();
    loop {
        let tau = t.exp();
        let density = prior.rate * (-prior.rate * tau).exp();
        let value =
            tau * density * coefficient_integral(&ys[0], tau) * coefficient_integral(&ys[1], tau);
        total += value * dt;
        peak = peak.max(value);
        if value < 1e-16 * peak && tau > 1.0 {
            break;
        }
        t += dt;
    }
    let brute = total.ln();
    println!("log marginal likelihood: closed form {closed:.12}, brute force {brute:.12}");
    assert!(
        (closed - brute).abs() < 1e-6,
        "closed form {closed} vs brute force {brute}: relative {}",
        (closed - brute).exp() - 1.0
    );
}

#[test]
fn bad_inputs_give_clear_errors() {
    let settings = FieldSettings::default();
    let few: Vec<Point2<f64>> = (0..7)
        .map(|i| Point2::new(i as f64, (i * i) as f64))
        .collect();
    assert_eq!(
        fit_displacement_field(&few, &few, &settings).unwrap_err(),
        RegressError::TooFewPoints {
            found: 7,
            needed: 8
        }
    );
    let line: Vec<Point2<f64>> = (0..20)
        .map(|i| Point2::new(i as f64, 2.0 * i as f64 + 1.0))
        .collect();
    let err = fit_displacement_field(&line, &line, &settings).unwrap_err();
    assert!(
        matches!(err, RegressError::Collinear { count: 20, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("lie on a line"));
    let (anchors, _) = contour(20);
    let mut targets = anchors.clone();
    targets[4].y = f64::NAN;
    let err = fit_displacement_field(&anchors, &targets, &settings).unwrap_err();
    assert_eq!(
        err,
        RegressError::NonFinite {
            what: "target",
            index: 4
        }
    );
    assert_eq!(err.to_string(), "target 4 is not finite");
    let mut bad_anchors = anchors.clone();
    bad_anchors[0].x = f64::INFINITY;
    assert!(matches!(
        fit_displacement_field(&bad_anchors, &anchors, &settings).unwrap_err(),
        RegressError::NonFinite {
            what: "anchor",
            index: 0
        }
    ));
    let mismatched = fit_displacement_field(&anchors, &anchors[..10], &settings).unwrap_err();
    assert!(matches!(mismatched, RegressError::Shape(_)));
    let zero_samples = FieldSettings {
        sampler: SamplerSettings {
            samples: 0,
            ..SamplerSettings::default()
        },
        ..FieldSettings::default()
    };
    assert!(matches!(
        fit_displacement_field(&anchors, &anchors, &zero_samples).unwrap_err(),
        RegressError::Setting {
            name: "samples",
            ..
        }
    ));
}
