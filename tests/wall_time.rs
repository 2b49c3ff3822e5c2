//! Motion keeps wall time at any `--fps`: the frame drawn at t = 1 s by a 60 fps clock
//! (frame 60) shows what a 30 fps clock draws at t = 1 s (frame 30), for the demo and the
//! garden, characters and swaying props alike; frame 30 of the 60 fps clock (t = 0.5 s)
//! does not.

use std::path::Path;
use std::sync::Arc;

use inbetween::content::scene::motion::{MotionState, Rates};
use inbetween::content::scene::{SceneContent, SceneLoader};
use inbetween::raster::Pixmap;
use inbetween::render::PreparedActor;
use inbetween::runtime::playback::Playback;
use inbetween::runtime::{Loader, Rotation};

fn load(scene: &str) -> Arc<SceneContent> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(scene);
    SceneLoader::default().load(&path).unwrap()
}

/// Frame `n` of `content` played by a clock at `fps`, at the canvas size.
fn frame(content: &Arc<SceneContent>, fps: u32, n: u64) -> Pixmap {
    use inbetween::runtime::Content;
    let size = content.canvas_size();
    let mut playback = Playback::new(content.clone(), None, size, fps, Rotation::None, 0);
    let mut out = Pixmap::new(size.0, size.1);
    playback.render(n, &mut out);
    out
}

/// Mean absolute difference per colour channel, in 0..=255.
fn mean_difference(a: &Pixmap, b: &Pixmap) -> f64 {
    let total: u64 = a
        .data()
        .iter()
        .zip(b.data())
        .map(|(x, y)| x.abs_diff(*y) as u64)
        .sum();
    total as f64 / a.data().len() as f64
}

/// How far apart the same second drawn at 30 and at 60 fps may be: the pendulums are
/// integrated at each clock's own step (RK4 either way, so they agree to a small fraction
/// of a pixel); the characters' timing is exact.
const SAME_SECOND_TOLERANCE: f64 = 0.05;

#[test]
fn one_second_is_one_second_at_30_and_60_fps() {
    for scene in ["scenes/demo/scene.toml", "scenes/garden/scene.toml"] {
        let content = load(scene);
        let at_30 = frame(&content, 30, 30);
        let at_60 = frame(&content, 60, 60);
        let half_second = frame(&content, 60, 30);
        let same = mean_difference(&at_30, &at_60);
        let early = mean_difference(&at_30, &half_second);
        eprintln!(
            "{scene}: t = 1 s at 60 vs 30 fps differs by {same:.4}, frame 30 at 60 fps by {early:.4}"
        );
        assert!(
            same < SAME_SECOND_TOLERANCE,
            "{scene}: t = 1 s at 60 fps differs from 30 fps by {same}"
        );
        assert!(
            early > 0.1 && early > 10.0 * same,
            "{scene}: frame 30 at 60 fps ({early}) should differ clearly"
        );
        // Every actor kind moved between 0.5 s and 1 s and is back in step at 1 s.
        let poses = |play, n| {
            let rates = Rates {
                scene: content.prepared().fps,
                play,
            };
            let mut state = MotionState::new(content.motions(), rates, content.prepared().seed);
            state.sample(content.motions(), n).poses.to_vec()
        };
        let (p30, p60, half) = (poses(30, 30), poses(60, 60), poses(60, 30));
        for (i, actor) in content.prepared().actors.iter().enumerate() {
            let kind = match actor {
                PreparedActor::Character(_) => "character",
                PreparedActor::Prop(_) => "prop",
            };
            if p30[i] == 0.0 && half[i] == 0.0 {
                continue; // a still prop
            }
            assert!(
                (p30[i] - p60[i]).abs() < 2e-3,
                "{scene}: {kind} {i} at 1 s: {} at 30 fps, {} at 60 fps",
                p30[i],
                p60[i]
            );
            assert!(
                (p30[i] - half[i]).abs() > 10.0 * (p30[i] - p60[i]).abs(),
                "{scene}: {kind} {i} at 0.5 s ({}) is not at 1 s ({})",
                half[i],
                p30[i]
            );
        }
    }
}
