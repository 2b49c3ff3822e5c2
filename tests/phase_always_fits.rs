//! A scene `check` accepts is never refused for its phase models (issue 25): the 12-walker
//! 1080p scene of the issue (shared maleAdventurer walk0 / walk2 at scale 3, variation 1)
//! plays at periods 0.8, 0.9, 1.0 and 1.2 under seeds 1 to 20, and under 50 names for its
//! walkers (seeds 1 to 5 and 10 names unless `INBETWEEN_LONG=1`); one walker plays at periods from 0.05 s to an hour, keeping its mean period
//! where it can be measured; the one phase fit they share stays within its CPU budget.

#[path = "support/long.rs"]
mod long;

use std::path::Path;

use inbetween::content::scene::motion::{MotionState, Rates, scene_motions};
use inbetween::content::scene::{Playable, phase_models};
use inbetween::motion::MotionSource;
use inbetween::render::PreparedScene;
use inbetween::scene::{self, ActorKind, Scene};
use inbetween::thread_cpu::thread_cpu_ns;
use inbetween::trajectory::{LayerPhase, PHASE_CYCLE_FRAMES, PhasePlay, PhaseSettings, fit_phase};
use testkit::{TempDir, shared_data};

const POSES: [&str; 2] = ["maleAdventurer_walk0.png", "maleAdventurer_walk2.png"];

/// The scene: 12 walkers, 6 per row at x = 60 + 300 k, rows at y = 150 and 600.
fn twelve_walkers(period: f64) -> String {
    let mut text = String::from("[scene]\nsize = [1920, 1080]\nfps = 30\nseed = 1\n\n");
    for (k, y) in (0..12).map(|k| (k, if k < 6 { 150 } else { 600 })) {
        text += &format!(
            "[[actor]]\nname = \"walker{k}\"\nposes = [\"{}\", \"{}\"]\nat = [{}, {y}]\n\
             scale = 3\nperiod = {period}\nvariation = 1\n\n",
            POSES[0],
            POSES[1],
            60 + 300 * (k % 6)
        );
    }
    text
}

/// A folder holding the walker's two poses and `scene.toml` with `text`; None (skipped)
/// without the shared data.
fn scene_folder(text: &str, tag: &str) -> Option<TempDir> {
    let data = shared_data()?.join("registry/toon/male_adventurer");
    let dir = TempDir::new(tag).unwrap();
    for pose in POSES {
        std::fs::copy(data.join(pose), dir.path().join(pose)).unwrap();
    }
    std::fs::write(dir.path().join("scene.toml"), text).unwrap();
    Some(dir)
}

/// `scene` with every character's period set to `period` and the scene seed to `seed`.
fn with(scene: &Scene, period: f64, seed: u64) -> Scene {
    let mut out = scene.clone();
    out.seed = seed;
    for actor in &mut out.actors {
        if let ActorKind::Character(c) = &mut actor.kind {
            c.period = period;
        }
    }
    out
}

/// What `play` does with a prepared scene's motions: the phase models (read or fitted, as
/// `check` does, in memory), the motions, and `frames` frames sampled at 30 fps. Returns
/// every layer phase seen, per frame.
fn play_motions(scene: &Scene, prepared: &PreparedScene, frames: u64) -> Vec<Vec<f64>> {
    let model_file = Path::new("/nonexistent/scene.model");
    let models = phase_models(scene, prepared, model_file, false);
    let motions = scene_motions(scene, prepared, &models).expect("the scene's motions");
    let rates = Rates {
        scene: scene.fps,
        play: 30,
    };
    let mut state = MotionState::new(&motions, rates, scene.seed);
    (0..frames)
        .map(|n| state.sample(&motions, n).layers.phases.to_vec())
        .collect()
}

#[test]
fn twelve_walkers_play_at_every_period_and_seed_and_name() {
    let Some(dir) = scene_folder(&twelve_walkers(0.9), "phase-twelve") else {
        return;
    };
    let path = dir.path().join("scene.toml");
    let base = scene::load(&path).unwrap();
    // What `play` prepares, once (the pictures do not depend on the period or seed).
    let playable = Playable::prepare(&base).expect("play prepares the issue's scene");
    let prepared = &playable.prepared;
    assert_eq!(playable.phase_models.iter().flatten().count(), 12);
    let mut plays = 0;
    let seeds = long::pick("seeds per period", 5, 20);
    let names = long::pick("renamings", 10, 50);
    for period in [0.8, 0.9, 1.0, 1.2] {
        for seed in 1..=seeds {
            let phases = play_motions(&with(&base, period, seed), prepared, 300);
            assert_eq!(phases[0].len(), 12, "period {period}, seed {seed}");
            assert!(
                phases.iter().flatten().all(|p| p.is_finite()),
                "period {period}, seed {seed}: a phase that is not a number"
            );
            plays += 1;
        }
    }
    // The walkers' forecasts differ from each other (each its own innovations).
    let phases = play_motions(&base, prepared, 300);
    let spread = phases
        .iter()
        .map(|f| f.iter().copied().fold(f64::MIN, f64::max) - f.iter().copied().fold(1.0, f64::min))
        .fold(0.0, f64::max);
    assert!(spread > 0.01, "all twelve walkers in lockstep ({spread})");
    // Renamed over 50 names (10 short): never refused, and the same shared model.
    let reference = phase_models(&base, prepared, Path::new("/nonexistent/m"), false);
    for round in 0..names {
        let mut renamed = base.clone();
        for (k, actor) in renamed.actors.iter_mut().enumerate() {
            actor.name = format!(
                "{}-{round}-{k}",
                ["ada", "bo", "cy", "dee", "eve"][round % 5]
            );
        }
        let models = phase_models(&renamed, prepared, Path::new("/nonexistent/m"), false);
        assert_eq!(models.len(), 12);
        for (a, b) in models.iter().zip(&reference) {
            assert_eq!(
                a.as_ref().map(|v| v[0].as_ref()),
                b.as_ref().map(|v| v[0].as_ref())
            );
        }
        scene_motions(&renamed, prepared, &models).expect("renamed walkers play");
        plays += 1;
    }
    eprintln!("{plays} plays of the 12-walker scene, none refused");
}

#[test]
fn one_walker_plays_at_every_period_check_accepts() {
    let text = twelve_walkers(0.9);
    let one: String = text
        .split("[[actor]]")
        .take(2)
        .collect::<Vec<_>>()
        .join("[[actor]]");
    let Some(dir) = scene_folder(&one, "phase-one") else {
        return;
    };
    let base = scene::load(&dir.path().join("scene.toml")).unwrap();
    let playable = Playable::prepare(&base).unwrap();
    // The whole range `check` accepts for `period`, ends included.
    for period in [0.05, 0.1, 0.3, 0.4, 0.9, 2.5, 10.0, 60.0, 600.0, 3600.0] {
        let phases = play_motions(&with(&base, period, 3), &playable.prepared, 2000);
        assert!(
            phases.iter().flatten().all(|p| (-0.06..=1.06).contains(p)),
            "period {period}: a phase outside the overshoot"
        );
    }
    // Where a 30 fps clock can count the cycles (6 frames or more each), the mean period
    // is the scene's within 2 %.
    let stored = &playable.phase_models[0].as_ref().unwrap()[0];
    for period in [0.3, 0.9, 2.5, 10.0] {
        let play = PhasePlay {
            period_s: period,
            cycle_frames: PHASE_CYCLE_FRAMES,
            variation: 1.0,
            overshoot: 0.05,
            seed: 9,
        };
        let mut phase = LayerPhase::at_clock(stored, play, 30);
        let frames = (400.0 * period * 30.0) as u64;
        let mut last = phase.sample(0);
        let mut crossings = 0;
        for n in 1..frames {
            let v = phase.sample(n);
            crossings += (last < 0.5 && v >= 0.5) as u64;
            last = v;
        }
        let measured = frames as f64 / crossings as f64 / 30.0;
        eprintln!("period {period} s: mean period {measured:.4} s");
        assert!(
            (measured / period - 1.0).abs() < 0.02,
            "period {period}: {measured}"
        );
    }
}

#[test]
fn the_shared_phase_fit_is_within_its_cpu_budget() {
    let before = thread_cpu_ns();
    let fitted = fit_phase(&PhaseSettings::default());
    let cpu = before
        .zip(thread_cpu_ns())
        .map(|(a, b)| (b - a) as f64 * 1e-9);
    eprintln!(
        "phase fit: {cpu:?} s CPU, {} kernels, fallback {:?}",
        fitted.stored.model.kernels.len(),
        fitted.fallback
    );
    assert!(fitted.stored.problem().is_none());
    if let Some(cpu) = cpu {
        // One fit for every character at every period: at most 1 s CPU.
        assert!(cpu <= 1.0, "phase fit took {cpu:.2} s CPU");
    }
}
