//! Frame n is a function of (scene, seed, n), and stays so across builds: the motion values
//! (every actor's pose or sway angle, every character layer's phase) of the demo and the
//! garden at frames 0, 1000 and 10^8 are pinned here.
//!
//! They depend on the generator every seeded stream is drawn from,
//! `inbetween::seeded_rng::SeededRng` (ChaCha8 of the `chacha20` crate, keyed by SplitMix64
//! of the seed), and on `rand_distr`'s normal sampler over it: a change of either, or of
//! any motion model, changes these numbers, and must be a deliberate one.

use inbetween::content::scene::SceneLoader;
use inbetween::content::scene::motion::{MotionState, Rates};
use inbetween::runtime::Loader;
use testkit::scene_copy;

/// The motion values of `scene` (a shipped scene folder) at each of `frames`: poses, then
/// layer phases.
fn motion_values(scene: &str, frames: &[u64]) -> Vec<Vec<f64>> {
    let dir = scene_copy(scene, "pinned").unwrap();
    let content = SceneLoader::default()
        .load(&dir.path().join("scene.toml"))
        .unwrap();
    let prepared = content.prepared();
    let rates = Rates {
        scene: prepared.fps,
        play: prepared.fps,
    };
    let mut state = MotionState::new(content.motions(), rates, prepared.seed);
    frames
        .iter()
        .map(|&n| {
            let frame = state.sample(content.motions(), n);
            let mut values = frame.poses.to_vec();
            values.extend_from_slice(frame.layers.phases);
            values
        })
        .collect()
}

fn assert_pinned(scene: &str, pinned: &[[f64; 3]]) {
    let frames = [0, 1000, 100_000_000];
    let values = motion_values(scene, &frames);
    for (i, n) in frames.iter().enumerate() {
        eprintln!("{scene} frame {n}: {:?}", values[i]);
    }
    assert_eq!(values[0].len(), pinned.len(), "{scene}: values per frame");
    for (k, want) in pinned.iter().enumerate() {
        for (i, n) in frames.iter().enumerate() {
            let got = values[i][k];
            assert!(
                (got - want[i]).abs() <= 1e-9 * want[i].abs().max(1e-3),
                "{scene} frame {n} value {k}: {got} (pinned {})",
                want[i]
            );
        }
    }
}

#[test]
fn the_generator_stream_is_pinned() {
    use rand::Rng;
    let mut rng = inbetween::seeded_rng::seeded_rng(2026);
    let got: Vec<u64> = (0..3).map(|_| rng.next_u64()).collect();
    eprintln!("seeded_rng(2026) starts {got:#x?}");
    assert_eq!(
        got,
        [
            0x2779_1202_ae4e_57a8,
            0xce51_2099_2679_c3b7,
            0x4666_eb1f_4aeb_57e6
        ]
    );
}

#[test]
fn demo_frames_are_pinned() {
    assert_pinned(
        "demo",
        &[
            // bush angle
            [
                -0.06603393529930561,
                0.07787746390145357,
                0.07732396093544604,
            ],
            // flower angle
            [
                -0.14199415014340197,
                0.15161663589716723,
                -0.06096211629790428,
            ],
            // robot pose (its cycle)
            [0.0, 0.013477564710088097, 0.6434016163555454],
            // robot layer phase (variation 0: the cycle)
            [0.0, 0.013477564710088097, 0.6434016163555454],
        ],
    );
}

#[test]
fn garden_frames_are_pinned() {
    assert_pinned(
        "garden",
        &[
            // bush angle (a retarget pendulum)
            [
                0.014078695469044073,
                0.008763310157796092,
                0.023854533553468334,
            ],
            // mushroom (still)
            [0.0, 0.0, 0.0],
            // sprout_left (still)
            [0.0, 0.0, 0.0],
            // adventurer pose (its cycle)
            [0.0, 0.013477564710088097, 0.6434016163555454],
            // flower_back angle (the flowers' retarget pendulum)
            [0.147934753943141, -0.1839623430759303, -0.14532383573276011],
            // flower_left angle
            [0.147934753943141, -0.1839623430759303, -0.14532383573276011],
            // flower_right angle
            [0.147934753943141, -0.1839623430759303, -0.14532383573276011],
            // rock (still)
            [0.0, 0.0, 0.0],
            // sprout_right (still)
            [0.0, 0.0, 0.0],
            // adventurer layer phase (variation 1: its forecast)
            [
                0.0013465860585372064,
                -0.015560939701995145,
                0.629741686647586,
            ],
        ],
    );
}
