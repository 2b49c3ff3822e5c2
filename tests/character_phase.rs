//! A character's layers forecast by BARMA never repeat, keep the scene's period, stay within
//! their overshoot and keep joined layers together, over a million frames computed by
//! blocks; frame 10^8 drawn directly equals the one stepped to from its block start.

use std::collections::HashSet;
use std::hash::{DefaultHasher, Hash, Hasher};
use std::time::Instant;

use inbetween::motion::MotionSource;
use inbetween::trajectory::{
    LayerPhase, PHASE_BLOCK_SECONDS, PhasePlay, PhaseSettings, StoredSeries, fit_phase, join_phase,
};

/// The garden's adventurer: a 0.9 s cycle at 30 fps.
const PERIOD_S: f64 = 0.9;
const FPS: u32 = 30;
const OVERSHOOT: f64 = 0.05;
const JOIN_BOUND: f64 = 0.1;

fn fitted(seed: u64) -> StoredSeries {
    let t = Instant::now();
    let fit = fit_phase(&PhaseSettings {
        period_s: PERIOD_S,
        fps: FPS,
        seed,
        ..PhaseSettings::default()
    })
    .unwrap();
    eprintln!(
        "layer fit (seed {seed}): {:.1} s, {} kernels, C = {:.2e}; {:?}",
        t.elapsed().as_secs_f64(),
        fit.stored.model.kernels.len(),
        fit.stored.model.innovation_scale,
        fit.adjustments
    );
    fit.stored
}

fn play(variation: f64, seed: u64) -> PhasePlay {
    PhasePlay {
        period_s: PERIOD_S,
        fps: FPS,
        variation,
        overshoot: OVERSHOOT,
        seed,
    }
}

/// Two joined layers: the body and a limb held within the join bound of it.
struct Joined {
    body: LayerPhase,
    limb: LayerPhase,
    range: [f64; 2],
}

impl Joined {
    fn new(models: &[StoredSeries; 2], variation: f64) -> Joined {
        Joined {
            body: LayerPhase::new(&models[0], play(variation, 1)),
            limb: LayerPhase::new(&models[1], play(variation, 2)),
            range: [-OVERSHOOT, 1.0 + OVERSHOOT],
        }
    }

    fn at(&mut self, n: u64) -> [f64; 2] {
        let body = self.body.sample(n);
        let limb = join_phase(body, self.limb.sample(n), JOIN_BOUND);
        [body, limb.clamp(self.range[0], self.range[1])]
    }
}

#[test]
fn a_million_frames_never_repeat_and_keep_the_period() {
    let models = [fitted(11), fitted(12)];
    let mut character = Joined::new(&models, 1.0);
    let frames = 1_000_000u64;
    let window = 10 * FPS as u64;
    let mut windows = HashSet::new();
    let mut hasher = DefaultHasher::new();
    let (mut lo, mut hi, mut widest) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    let mut crossings = 0u64;
    let mut last = character.at(0)[0];
    let started = Instant::now();
    for n in 0..frames {
        let phases = character.at(n);
        for p in phases {
            lo = lo.min(p);
            hi = hi.max(p);
            p.to_bits().hash(&mut hasher);
        }
        widest = widest.max((phases[1] - phases[0]).abs());
        if last < 0.5 && phases[0] >= 0.5 {
            crossings += 1;
        }
        last = phases[0];
        if (n + 1) % window == 0 {
            windows.insert(hasher.finish());
            hasher = DefaultHasher::new();
        }
    }
    let elapsed = started.elapsed().as_secs_f64();
    let period = frames as f64 / crossings as f64 / FPS as f64;
    let count = frames / window;
    eprintln!(
        "{frames} frames in {elapsed:.2} s ({:.0} ns per frame for two layers): {} distinct of \
         {count} 10 s windows; mean period {period:.4} s vs {PERIOD_S} ({:+.2} %); phases in \
         [{lo:.4}, {hi:.4}]; widest joined offset {widest:.4} (bound {JOIN_BOUND})",
        elapsed * 1e9 / frames as f64,
        windows.len(),
        100.0 * (period / PERIOD_S - 1.0)
    );
    assert_eq!(windows.len() as u64, count, "a 10 s window repeated");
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
    let block = PHASE_BLOCK_SECONDS * FPS as u64;
    let start = n - n % block - 40;
    let last = (start..=n).map(|m| stepped.at(m)).last().unwrap();
    assert_eq!(direct, last);
}
