//! Style-space hot paths: one synthesis (style value to pose coordinates, and on to joint
//! positions) and the whole offline fit (EM with hv-block model selection over M = 1..8 and
//! five floors on Boxing_Toes.bvh).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use inbetween::style::bvh;
use inbetween::style::fit::{FitOptions, fit_frames};
use inbetween::style::model::{StyleModel, Synthesiser};
use inbetween::style::pgmm::{FitKind, Synthesis};
use inbetween::style::prepared::Prepared;
use inbetween::style::select::Quiet;
use inbetween::style::values::StyleKind;

fn boxing() -> Option<Prepared> {
    let dir = testkit::shared_data()?;
    let motion = bvh::load(&dir.join("public/mocap/Boxing_Toes.bvh")).expect("shared BVH parses");
    Some(
        Prepared::new(motion, &[StyleKind::Height, StyleKind::Reach])
            .expect("boxer has the joints"),
    )
}

fn style(c: &mut Criterion) {
    let Some(prep) = boxing() else { return };
    let frames: Vec<usize> = (0..prep.frames()).collect();
    let options = FitOptions::default();
    let fitted = fit_frames(&prep, &frames, &options, FitKind::Joint, &Quiet).expect("boxer fits");
    let model = StyleModel::from_fit(&prep, &frames, fitted);
    let m = model.pgmm.components.len();
    let theta = [model.training_styles[0], model.training_styles[1]];
    let mut x = vec![0.0; model.pca.dims()];
    for mode in [Synthesis::Gated, Synthesis::Paper] {
        c.bench_function(
            &format!("synthesise {mode:?} M={m} (theta to PCA coordinates)"),
            |b| {
                b.iter(|| model.pgmm.synthesise(black_box(&theta), mode, &mut x));
            },
        );
    }
    let mut synth = Synthesiser::new(&model);
    c.bench_function(&format!("synthesise Gated M={m} to joint positions"), |b| {
        b.iter(|| synth.synthesise(&model, black_box(&theta), Synthesis::Gated));
    });
    let mut group = c.benchmark_group("fit");
    group.sample_size(10);
    group.bench_function(
        "EM + hv-block selection over M = 1..8, Boxing_Toes.bvh (joint fit)",
        |b| {
            b.iter(|| fit_frames(&prep, &frames, &options, FitKind::Joint, &Quiet));
        },
    );
    group.finish();
}

criterion_group!(benches, style);
criterion_main!(benches);
