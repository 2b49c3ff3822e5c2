//! The regression's acceptance bench: one 96 x 128 character's contour (a few hundred
//! anchors displaced by a twist plus 0.5 px noise), the paper's 15000 iterations on one
//! core (target: under 1 s), and how the time grows with the anchor count n and k_max.
//!
//! Two anchor sets: a synthetic one (a wobbly closed curve filling 96 x 128, with a known
//! twist, for the scaling sweeps) and, when the shared data is present, the traced outer
//! contour of the toon robot's walk frame 0 against frame 2 (300 anchors each at uniform arc
//! length, paired by the cyclic shift with the least squared distance: a stand-in for the
//! correspondence stage, realistic in count, spacing and motion).

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use inbetween::raster::load_picture;
use inbetween::regress::{FieldSettings, SamplerSettings, fit_displacement_field};
use inbetween::seeded_rng::seeded_rng;
use inbetween::shape::{extract_components, sample_contour};
use nalgebra::{Point2, Rotation2, Vector2};
use rand_distr::{Distribution, Normal};

/// Anchor positions and their positions in the other pose.
type AnchorPairs = (Vec<Point2<f64>>, Vec<Point2<f64>>);

/// `n` anchors on a closed curve in a 96 x 128 box and their twisted, noisy targets.
fn anchor_pairs(n: usize) -> AnchorPairs {
    let noise = Normal::new(0.0, 0.5).expect("valid normal");
    let mut rng = seeded_rng(1);
    let centre = Point2::new(44.0, 58.0);
    let anchors: Vec<Point2<f64>> = (0..n)
        .map(|i| {
            let t = i as f64 / n as f64 * std::f64::consts::TAU;
            let wobble = 1.0 + 0.12 * (3.0 * t).cos() + 0.05 * (5.0 * t + 1.0).sin();
            Point2::new(
                48.0 + 40.0 * wobble * t.cos(),
                64.0 + 56.0 * wobble * t.sin(),
            )
        })
        .collect();
    let targets = anchors
        .iter()
        .map(|u| {
            let d = u - centre;
            let angle = 0.3 * (-d.norm_squared() / (2.0 * 35.0f64.powi(2))).exp();
            let jitter = Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng));
            centre + Rotation2::new(angle) * d + jitter
        })
        .collect();
    (anchors, targets)
}

fn settings(k_max: usize) -> FieldSettings {
    FieldSettings {
        sampler: SamplerSettings {
            k_max,
            seed: 2,
            ..SamplerSettings::default()
        },
        ..FieldSettings::default()
    }
}

/// Robot walk frame 0 -> frame 2 anchor pairs, or `None` without the shared data.
fn robot_pairs(n: usize) -> Option<AnchorPairs> {
    let dir = testkit::shared_data()?.join("registry/toon/robot");
    let anchors_of = |name: &str| -> Vec<Point2<f64>> {
        let picture = load_picture(&dir.join(name)).expect("robot frame loads");
        let components = extract_components(&picture, None).expect("robot has a matte");
        sample_contour(&components[0].contours[0], n, 0)
            .iter()
            .map(|a| Point2::new(a.position.x as f64, a.position.y as f64))
            .collect()
    };
    let from = anchors_of("robot_walk0.png");
    let to = anchors_of("robot_walk2.png");
    let cost = |shift: usize| -> f64 {
        (0..n)
            .map(|i| (to[(i + shift) % n] - from[i]).norm_squared())
            .sum()
    };
    let best = (0..n)
        .min_by(|&a, &b| cost(a).total_cmp(&cost(b)))
        .unwrap_or(0);
    let targets = (0..n).map(|i| to[(i + best) % n]).collect();
    Some((from, targets))
}

/// One untimed fit, to print what the chain did (time depends on the posterior's k).
fn report(label: &str, anchors: &[Point2<f64>], targets: &[Point2<f64>], s: &FieldSettings) {
    let field = fit_displacement_field(anchors, targets, s).expect("fit");
    let d = field.diagnostics();
    eprintln!(
        "{label}: mean k {:.2}, acceptance birth {:.3} death {:.3} move {:.3}, \
         noise sigma {:.3}, residual RMS {:.3} px, mean p {:.4}, chain {:?}",
        d.sampler.mean_k,
        d.sampler.birth.rate(),
        d.sampler.death.rate(),
        d.sampler.movement.rate(),
        d.sampler.noise_sigma,
        d.residual_rms,
        d.sampler.mean_precision,
        d.sampler.elapsed
    );
}

fn fit_one_character(c: &mut Criterion) {
    let (anchors, targets) = anchor_pairs(300);
    let default = settings(SamplerSettings::default().k_max);
    report("n = 300, k_max = 30", &anchors, &targets, &default);
    let mut group = c.benchmark_group("regress");
    group.sample_size(10);
    group.bench_function("fit_15000_iterations_n300", |b| {
        b.iter(|| fit_displacement_field(black_box(&anchors), &targets, &default).expect("fit"))
    });
    if let Some((robot, robot_targets)) = robot_pairs(300) {
        report(
            "robot walk0 -> walk2, n = 300",
            &robot,
            &robot_targets,
            &default,
        );
        group.bench_function("fit_15000_iterations_robot_walk0_walk2", |b| {
            b.iter(|| {
                fit_displacement_field(black_box(&robot), &robot_targets, &default).expect("fit")
            })
        });
    }
    for n in [100, 200, 400, 800] {
        let (anchors, targets) = anchor_pairs(n);
        report(
            &format!("n = {n}, k_max = 30"),
            &anchors,
            &targets,
            &default,
        );
        group.bench_with_input(BenchmarkId::new("fit_by_n", n), &n, |b, _| {
            b.iter(|| fit_displacement_field(&anchors, &targets, &default).expect("fit"))
        });
    }
    for k_max in [10, 20, 40, 60] {
        let s = settings(k_max);
        report(&format!("n = 300, k_max = {k_max}"), &anchors, &targets, &s);
        group.bench_with_input(BenchmarkId::new("fit_by_k_max", k_max), &k_max, |b, _| {
            b.iter(|| fit_displacement_field(&anchors, &targets, &s).expect("fit"))
        });
    }
    group.finish();
}

criterion_group!(benches, fit_one_character);
criterion_main!(benches);
