//! Issue 29's crowd: `scenes/crowd/scene.toml` (twelve walkers sharing one pair of poses at
//! scale 3, six per row at x = 60 + 300 k on rows y = 150 and 600, four swaying bushes
//! behind them, 1920 x 1080), one frame per iteration with every walker at its own phase
//! of the cycle, drawn on one thread and in two bands on two, in CPU time
//! (`inbetween bench scenes/crowd/scene.toml` measures the same scene in real-time
//! playback).

use std::f64::consts::TAU;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use inbetween::prepare::PrepareSettings;
use inbetween::raster::Pixmap;
use inbetween::render::{PreparedActor, PreparedScene, Renderer, View};

#[path = "common/cpu_time.rs"]
mod cpu_time;

/// Frames per walk cycle of the bench (0.8 s at 30 fps).
const CYCLE_FRAMES: u64 = 24;

/// Every actor's pose at frame `n`: walker `k` eased along A -> B -> A a twelfth of a cycle
/// after walker `k - 1`; bushes swaying up to 0.1 rad, each on its own beat.
fn poses(scene: &PreparedScene, n: u64, out: &mut Vec<f64>) {
    out.clear();
    let t = n as f64 / CYCLE_FRAMES as f64;
    for (k, actor) in scene.actors.iter().enumerate() {
        let beat = TAU * (t + k as f64 / 12.0);
        out.push(match actor {
            PreparedActor::Character(_) => 0.5 - 0.5 * beat.cos(),
            PreparedActor::Prop(_) => 0.1 * (0.7 * beat).sin(),
        });
    }
}

fn bench_crowd(c: &mut Criterion<cpu_time::ThreadCpu>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/crowd/scene.toml");
    let scene = inbetween::scene::load(&path).expect("scenes/crowd loads");
    let prepared = PreparedScene::prepare(&scene, &PrepareSettings::default()).expect("prepares");
    let view = View::identity(prepared.size);
    let mut out = Pixmap::new(prepared.size.0, prepared.size.1);
    let mut pose = Vec::new();
    for (name, mut renderer) in [
        ("crowd_1080p_frame_one_thread", Renderer::new()),
        ("crowd_1080p_frame_two_bands", Renderer::parallel()),
    ] {
        let mut n = 0;
        c.bench_function(name, |b| {
            b.iter(|| {
                poses(&prepared, n, &mut pose);
                renderer.render(&prepared, &pose, &view, [0, 0, 0, 255], &mut out);
                n += 1;
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().with_measurement(cpu_time::ThreadCpu).sample_size(30);
    targets = bench_crowd
}
criterion_main!(benches);
