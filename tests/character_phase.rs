//! A character's layers forecast by BARMA never repeat, keep the scene's period, stay within
//! their overshoot and keep joined layers together, over a million frames computed by
//! blocks; frame 10^8 drawn directly equals the one stepped to from its block start. In
//! playback, `variation = 0` draws the cycle's frames byte for byte, and the garden's
//! adventurer (`variation = 1`) leaves the cycle.

use std::time::Instant;

use inbetween::content::scene::SceneLoader;
use inbetween::content::scene::motion::{MotionState, Rates};
use inbetween::motion::{MotionSource, Resampled};
use inbetween::raster::Pixmap;
use inbetween::render::{Renderer, View};
use inbetween::runtime::{Content, Loader};
use inbetween::trajectory::{
    LayerPhase, PHASE_BLOCK_CYCLES, PHASE_CYCLE_FRAMES, PhasePlay, PhaseSettings, StoredSeries,
    fit_phase, join_phase,
};

/// The garden's adventurer: a 0.9 s cycle at 30 fps.
const PERIOD_S: f64 = 0.9;
const FPS: u32 = 30;
const OVERSHOOT: f64 = 0.05;
const JOIN_BOUND: f64 = 0.1;

fn fitted(seed: u64) -> StoredSeries {
    let t = Instant::now();
    let fit = fit_phase(&PhaseSettings {
        seed,
        ..PhaseSettings::default()
    });
    eprintln!(
        "layer fit (seed {seed}): {:.1} s, {} kernels, C = {:.2e}, fallback {:?}; {:?}",
        t.elapsed().as_secs_f64(),
        fit.stored.model.kernels.len(),
        fit.stored.model.innovation_scale,
        fit.fallback,
        fit.adjustments
    );
    fit.stored
}

fn play(variation: f64, seed: u64) -> PhasePlay {
    PhasePlay {
        period_s: PERIOD_S,
        cycle_frames: PHASE_CYCLE_FRAMES,
        variation,
        overshoot: OVERSHOOT,
        seed,
    }
}

/// Two joined layers: the body and a limb held within the join bound of it.
struct Joined {
    body: Resampled<LayerPhase>,
    limb: Resampled<LayerPhase>,
    range: [f64; 2],
}

impl Joined {
    fn new(models: &[StoredSeries; 2], variation: f64) -> Joined {
        Joined {
            body: LayerPhase::at_clock(&models[0], play(variation, 1), FPS),
            limb: LayerPhase::at_clock(&models[1], play(variation, 2), FPS),
            range: [-OVERSHOOT, 1.0 + OVERSHOOT],
        }
    }

    fn at(&mut self, n: u64) -> [f64; 2] {
        let body = self.body.sample(n);
        let limb = join_phase(body, self.limb.sample(n), JOIN_BOUND);
        [body, limb.clamp(self.range[0], self.range[1])]
    }
}

/// The RMS phase difference two 10 s windows must keep at the least: a 200th of the A-to-B
/// stroke, far above rounding (a repeated window is 0 apart) and well below the departure
/// of a varied forecast from the exact cycle (several hundredths).
const MIN_WINDOW_DISTANCE: f64 = 0.005;

/// The smallest RMS difference between two of `windows` (equal lengths but the last).
/// Each pair stops adding once it is past the bound, so the search costs little when all
/// differ.
fn closest_windows(windows: &[Vec<f64>]) -> f64 {
    let mut closest = f64::INFINITY;
    for (i, a) in windows.iter().enumerate() {
        for b in &windows[i + 1..] {
            let len = a.len().min(b.len());
            let stop = closest.min(1.0).powi(2) * len as f64;
            let mut sum = 0.0;
            for (x, y) in a[..len].iter().zip(&b[..len]) {
                sum += (x - y).powi(2);
                if sum > stop {
                    break;
                }
            }
            closest = closest.min((sum / len.max(1) as f64).sqrt());
        }
    }
    closest
}

#[test]
fn a_million_frames_never_repeat_and_keep_the_period() {
    let models = [fitted(11), fitted(12)];
    let mut character = Joined::new(&models, 1.0);
    let frames = 1_000_000u64;
    let window = 10 * FPS as u64;
    let mut windows: Vec<Vec<f64>> = Vec::new();
    let (mut lo, mut hi, mut widest) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    let mut crossings = 0u64;
    let mut last = character.at(0)[0];
    let started = Instant::now();
    for n in 0..frames {
        let phases = character.at(n);
        for p in phases {
            lo = lo.min(p);
            hi = hi.max(p);
        }
        if n % window == 0 {
            windows.push(Vec::with_capacity(window as usize));
        }
        if let Some(w) = windows.last_mut() {
            w.push(phases[0]);
        }
        widest = widest.max((phases[1] - phases[0]).abs());
        if last < 0.5 && phases[0] >= 0.5 {
            crossings += 1;
        }
        last = phases[0];
    }
    let elapsed = started.elapsed().as_secs_f64();
    let period = frames as f64 / crossings as f64 / FPS as f64;
    let closest = closest_windows(&windows);
    eprintln!(
        "{frames} frames in {elapsed:.2} s ({:.0} ns per frame for two layers): the closest \
         two of {} 10 s windows are {closest:.4} apart (RMS phase); mean period {period:.4} s \
         vs {PERIOD_S} ({:+.2} %); phases in [{lo:.4}, {hi:.4}]; widest joined offset \
         {widest:.4} (bound {JOIN_BOUND})",
        elapsed * 1e9 / frames as f64,
        windows.len(),
        100.0 * (period / PERIOD_S - 1.0)
    );
    assert!(
        closest > MIN_WINDOW_DISTANCE,
        "two 10 s windows are only {closest} apart"
    );
    assert!(
        (period / PERIOD_S - 1.0).abs() < 0.02,
        "mean period {period} s"
    );
    assert!(lo >= -OVERSHOOT && hi <= 1.0 + OVERSHOOT);
    assert!(lo < 0.05 && hi > 0.95, "the phase visits both poses");
    assert!(widest <= JOIN_BOUND, "joined layers {widest} apart");

    // Variation scales the departure from the exact cycle.
    for variation in [0.0, 0.25, 0.5, 1.0] {
        let mut c = Joined::new(&models, variation);
        let mut cycle = inbetween::motion::PingPong::new(PERIOD_S, FPS);
        let rms = ((0..30_000)
            .map(|n| (c.at(n)[0] - cycle.sample(n)).powi(2))
            .sum::<f64>()
            / 30_000.0)
            .sqrt();
        eprintln!("variation {variation}: RMS departure from the exact cycle {rms:.4}");
        if variation == 1.0 {
            for (a, b) in [(0, 5), (5, 10)] {
                let (mut s2, mut k) = (0.0, 0);
                for block in 0..100u64 {
                    for n in block * 300 + a * 30..block * 300 + b * 30 {
                        s2 += (c.at(n)[0] - cycle.sample(n)).powi(2);
                        k += 1;
                    }
                }
                eprintln!(
                    "  {a}-{b} s into a block: RMS {:.4}",
                    (s2 / k as f64).sqrt()
                );
            }
        }
        if variation == 0.0 {
            assert!(rms < 1e-9, "variation 0 is the cycle: {rms}");
        }
    }

    // Frame 10^8 directly equals stepping there from its block start.
    let n = 100_000_000u64;
    let direct = Joined::new(&models, 1.0).at(n);
    let mut stepped = Joined::new(&models, 1.0);
    // 0.9 s at 30 fps is one model step per frame.
    let block = PHASE_BLOCK_CYCLES * PHASE_CYCLE_FRAMES as u64;
    let start = n - n % block - 40;
    let last = (start..=n).map(|m| stepped.at(m)).last().unwrap();
    assert_eq!(direct, last);
}

/// Frames `ns` of `scene` as playback draws them (every layer its own phase) and as the
/// cycle draws them (one pose per actor, the renderer's path before layers had phases).
fn layered_and_cycle_frames(scene: &str, ns: &[u64]) -> Vec<(Pixmap, Pixmap)> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(scene);
    let content = SceneLoader::default().load(&path).unwrap();
    let prepared = content.prepared();
    let size = content.canvas_size();
    let view = View::identity(size);
    let mut state = content.new_state(None, size, 30);
    let rates = Rates {
        scene: prepared.fps,
        play: 30,
    };
    let cycle_motions: Vec<_> = content
        .motions()
        .iter()
        .map(|m| inbetween::content::scene::motion::ActorMotion {
            layers: Vec::new(),
            joins: Vec::new(),
            ..m.clone()
        })
        .collect();
    let mut cycle = MotionState::new(&cycle_motions, rates, prepared.seed);
    let mut renderer = Renderer::new();
    ns.iter()
        .map(|&n| {
            let mut layered = Pixmap::new(size.0, size.1);
            content.render(&mut state, n, &view, &mut layered);
            let frame = cycle.sample(&cycle_motions, n);
            let mut plain = Pixmap::new(size.0, size.1);
            renderer.render_swayed(
                prepared,
                frame.poses,
                frame.sways,
                &view,
                [0, 0, 0, 255],
                &mut plain,
            );
            (layered, plain)
        })
        .collect()
}

#[test]
fn variation_0_draws_the_cycle_byte_for_byte_and_variation_1_leaves_it() {
    let ns = [0, 7, 13, 20, 41, 95, 400];
    for (n, (layered, plain)) in ns
        .iter()
        .zip(layered_and_cycle_frames("scenes/demo/scene.toml", &ns))
    {
        assert!(layered == plain, "demo frame {n} differs from the cycle's");
    }
    let differ = layered_and_cycle_frames("scenes/garden/scene.toml", &ns)
        .iter()
        .filter(|(layered, plain)| layered != plain)
        .count();
    eprintln!(
        "garden: {differ} of {} frames differ from the exact cycle",
        ns.len()
    );
    assert!(
        differ >= ns.len() - 2,
        "the adventurer follows its forecast"
    );
}
