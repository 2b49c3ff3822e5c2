//! `amplitude_deg` is the peak angle a viewer sees: for every swaying plant of the shipped
//! scenes (the demo's bush and flower, the garden's bush and flowers, the latter two from
//! its `retarget.toml`) the largest angle reached in the first 5 s of playback is within
//! 25 % of its `amplitude_deg`, under the scene's seed and re-rolled seeds, at 30 and 60 fps.
//! Measured from the motion sources playback samples, not from pictures.

use std::path::Path;

use inbetween::content::scene::SceneLoader;
use inbetween::content::scene::motion::{Motion, MotionState, Rates};
use inbetween::motion::MotionSource;
use inbetween::runtime::Loader;
use inbetween::trajectory::{PendulumSway, SwaySettings};

/// The largest `|angle|` over `frames`, over the amplitude.
fn peak_ratio(angles: impl Iterator<Item = f64>, amplitude_rad: f64) -> f64 {
    angles.map(f64::abs).fold(0.0, f64::max) / amplitude_rad
}

#[test]
fn shipped_plants_reach_their_amplitude_within_the_first_five_seconds() {
    let mut checked = 0;
    for scene in ["demo", "garden"] {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenes/{scene}/scene.toml"));
        let content = SceneLoader::default().load(&file).unwrap();
        let motions = content.motions();
        let scene_seed = content.prepared().seed;
        for (i, m) in motions.iter().enumerate() {
            let Motion::Sway(settings) = &m.motion else {
                continue;
            };
            let amplitude = settings.amplitude_rad;
            for seed in [scene_seed, 1, 2, 3] {
                for fps in [30u32, 60] {
                    let rates = Rates {
                        scene: 30,
                        play: fps,
                    };
                    let mut state = MotionState::new(motions, rates, seed);
                    let frames = 5 * fps as u64;
                    let angles: Vec<f64> = (0..frames)
                        .map(|n| state.sample(motions, n).poses[i])
                        .collect();
                    let ratio = peak_ratio(angles.iter().copied(), amplitude);
                    let first_second =
                        peak_ratio(angles[..fps as usize].iter().copied(), amplitude);
                    println!(
                        "{scene} actor {i} (amplitude {:.1} deg), seed {seed}, {fps} fps: \
                         peak in 5 s {:.2} deg ({ratio:.2} x), in the first second {first_second:.2} x",
                        amplitude.to_degrees(),
                        ratio * amplitude.to_degrees()
                    );
                    assert!(
                        (0.75..=1.25).contains(&ratio),
                        "{scene} actor {i} seed {seed} at {fps} fps: peak {ratio:.3} x amplitude"
                    );
                    assert!(first_second > 0.5, "{scene} actor {i} sways from the start");
                }
            }
            checked += 1;
        }
    }
    // demo: bush and flower; garden: bush and three flowers.
    assert_eq!(checked, 6, "every shipped swaying plant is measured");
}

/// Beyond the shipped scenes: every 5 s window of two minutes peaks within 25 % of the
/// amplitude, for stems of 0.2 to 4 m, amplitudes up to 10 degrees at damping of 0.05 to 1
/// per second and up to 20 degrees from a damping of 0.1 (the range the README states: a
/// wider swing on a lighter damping slows out of tune with its wind and swings less).
#[test]
fn every_five_seconds_peak_near_the_amplitude_up_to_20_degrees() {
    let (mut lo, mut hi) = (f64::MAX, 0f64);
    let cases = [
        (2.0f64, 0.05),
        (10.0, 0.05),
        (10.0, 0.3),
        (20.0, 0.1),
        (20.0, 0.3),
        (20.0, 1.0),
    ];
    for (amplitude_deg, damping_per_s) in cases {
        for length_m in [0.2, 0.5, 1.5, 4.0] {
            {
                for seed in 0..3u64 {
                    let amplitude_rad = amplitude_deg.to_radians();
                    let mut sway = PendulumSway::new(SwaySettings {
                        amplitude_rad,
                        length_m,
                        damping_per_s,
                        wind: true,
                        fps: 30.0,
                        seed,
                    })
                    .unwrap();
                    for w in 0..24u64 {
                        let r = peak_ratio(
                            (w * 150..(w + 1) * 150).map(|n| sway.sample(n)),
                            amplitude_rad,
                        );
                        assert!(
                            (0.75..=1.25).contains(&r),
                            "{amplitude_deg} deg, {length_m} m, damping {damping_per_s}, seed {seed}, \
                             window {w}: {r:.3}"
                        );
                        lo = lo.min(r);
                        hi = hi.max(r);
                    }
                }
            }
        }
    }
    println!("5 s peaks over the amplitude: {lo:.2} to {hi:.2}");
}
