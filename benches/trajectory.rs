//! Forecast step time: one frame of a BARMA trajectory (kernels over the lag vector's plane)
//! and of the linear ARMA(10, 10), with innovations, as the producer thread runs it; plus a
//! pendulum sway frame (8 RK4 substeps with wind, through the block wrapper) and one
//! character layer's phase frame (`layer_phase_frame`, the model every layer shares; the
//! bench prints whether it is BARMA or the seasonal fallback). Target: a forecast step well under
//! a microsecond per layer. `barma_plain_predict` evaluates the model's plain
//! definition (`ArmaModel::predict`, what a step computed before the forecaster compiled
//! its model) on the same lags, for a before/after comparison in one run.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use inbetween::motion::MotionSource;
use inbetween::trajectory::{
    ArmaOrders, Forecaster, LayerPhase, PHASE_CYCLE_FRAMES, Pendulum, PendulumSway, PhasePlay,
    PhaseSettings, SettleSettings, SwaySettings, fit_phase, settle_barma, settle_linear,
};

fn forecast_step(c: &mut Criterion) {
    let pendulum = Pendulum {
        length_m: 1.0,
        damping_per_s: 0.15,
    };
    let series = pendulum.simulate(85f64.to_radians(), 30.0, 900, None);
    let barma = settle_barma(&series, &SettleSettings::default())
        .expect("BARMA fit")
        .model;
    let linear = settle_linear(&series, ArmaOrders::default(), 1_000_000)
        .expect("linear fit")
        .model;
    let mut group = c.benchmark_group("trajectory");
    for (name, model) in [("barma_step", &barma), ("linear_step", &linear)] {
        let mut f = Forecaster::new(model, &series[..10], model.innovation_scale, 1);
        group.bench_function(name, |b| b.iter(|| black_box(f.step())));
    }
    let lags = series[..10].to_vec();
    let innovations = vec![0.0; barma.q()];
    group.bench_function("barma_plain_predict", |b| {
        b.iter(|| black_box(barma.predict(black_box(&lags), black_box(&innovations))))
    });
    // One character layer's phase per frame as playback steps it: the forecast step, the
    // pull toward the base cycle, the block's share of warm-up and cross-fade, the clamp.
    // The model is the one `play` fits for every layer (the garden adventurer's among them).
    let phase = fit_phase(&PhaseSettings::default());
    // Which model the layer bench measures: the fit may fall back to the seasonal model.
    eprintln!(
        "layer phase model: {} kernels ({}), p = {}, q = {}; fit steps: {:?}",
        phase.stored.model.kernels.len(),
        match &phase.fallback {
            Some(_) => "the seasonal fallback",
            None => "BARMA",
        },
        phase.stored.model.p(),
        phase.stored.model.q(),
        phase.adjustments
    );
    let mut layer = LayerPhase::new(
        &phase.stored,
        PhasePlay {
            period_s: 0.9,
            cycle_frames: PHASE_CYCLE_FRAMES,
            variation: 1.0,
            overshoot: 0.05,
            seed: 3,
        },
    );
    let mut k = 0u64;
    group.bench_function("layer_phase_frame", |b| {
        b.iter(|| {
            k += 1;
            black_box(layer.sample(k))
        })
    });
    let mut sway = PendulumSway::new(SwaySettings::default()).expect("sway");
    let mut n = 0u64;
    group.bench_function("pendulum_sway_frame", |b| {
        b.iter(|| {
            n += 1;
            black_box(sway.sample(n))
        })
    });
    group.finish();
    eprintln!("BARMA model: {} kernels", barma.kernels.len());
}

criterion_group!(benches, forecast_step);
criterion_main!(benches);
