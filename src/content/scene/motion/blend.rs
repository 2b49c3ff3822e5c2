//! Blend state: the sources playing each actor's pose, layer phases and path, and at a
//! retarget swap the blend of every changed one from its old source into the new one
//! ([`MotionState`]).

use glam::Vec2;

use crate::motion::MotionSource;
use crate::render::{LayerPoses, PreparedSway};
use crate::trajectory::join_phase;

use super::actor::{ActorMotion, JOINED_LAYER_BOUND};
use super::model::Rates;

/// One value a retarget can change while it plays (an actor's pose, a layer's phase, a
/// path's value): its source and, after a change, the old source it blends out of with
/// what the old value came with (`T`: a prop's sway geometry, whether a layer was held by
/// its join, a path's far end).
struct Channel<T> {
    source: Option<Box<dyn MotionSource>>,
    fade: Option<Fade<T>>,
}

/// A changed value blending out of its old source since frame `start`.
struct Fade<T> {
    source: Option<Box<dyn MotionSource>>,
    with: T,
    start: u64,
}

/// One frame of a [`Channel`]: the new source's value and, while a blend runs, the old
/// one's, what it came with and the new value's weight.
#[derive(Clone, Copy)]
struct Sampled<T> {
    now: f64,
    was: Option<(f64, T, f64)>,
}

impl<T: Copy> Channel<T> {
    fn new(source: Option<Box<dyn MotionSource>>) -> Self {
        Channel { source, fade: None }
    }

    /// Starts a blend at frame `n` from the playing source (whose value came `with` this)
    /// into `source`.
    fn switch(&mut self, source: Option<Box<dyn MotionSource>>, with: T, n: u64) {
        let old = std::mem::replace(&mut self.source, source);
        self.fade = Some(Fade {
            source: old,
            with,
            start: n,
        });
    }

    /// Samples frame `n` of a channel whose blends last `blend_frames` (a finished blend
    /// frees its old source). No allocation.
    fn sample(&mut self, n: u64, blend_frames: u64) -> Sampled<T> {
        let now = self.source.as_mut().map_or(0.0, |s| s.sample(n));
        let fade = self
            .fade
            .as_mut()
            .filter(|f| n >= f.start && n - f.start < blend_frames);
        let was = match fade {
            Some(f) => {
                let old = f.source.as_mut().map_or(0.0, |s| s.sample(n));
                Some((old, f.with, blend_weight(n - f.start, blend_frames)))
            }
            None => {
                self.fade = None;
                None
            }
        };
        Sampled { now, was }
    }
}

/// Per-playback motion state: one channel per actor (its pose), per character layer (its
/// phase) and per actor with a path, and the poses, layer phases, offsets and sway geometry
/// of the current frame.
pub struct MotionState {
    seed: u64,
    rates: Rates,
    actors: Vec<Channel<Option<PreparedSway>>>,
    poses: Vec<f64>,
    sways: Vec<Option<PreparedSway>>,
    /// Every character layer's phase, characters in scene order; a blend remembers whether
    /// the old phase was held by the layer's join.
    layers: Vec<Channel<bool>>,
    /// Every character layer's phase this frame (what the renderer reads).
    layer_phases: Vec<f64>,
    /// Each layer's own source's phase this frame and, while it blends, the old source's
    /// (whether its join held it, the new phase's weight): before the joins are applied.
    layer_raw: Vec<Sampled<bool>>,
    /// Each actor's path value; a blend remembers the old path's far end.
    paths: Vec<Channel<Vec2>>,
    /// Each actor's canvas offset this frame.
    offsets: Vec<Vec2>,
}

/// One frame of motion: per actor a pose and sway geometry, per character layer a phase.
pub struct FrameMotion<'a> {
    /// One pose per actor (a character's cycle phase, a prop's sway angle).
    pub poses: &'a [f64],
    /// A prop's sway geometry (a retarget's), per actor.
    pub sways: &'a [Option<PreparedSway>],
    /// Every character layer's phase and every actor's offset along its path.
    pub layers: LayerPoses<'a>,
}

impl MotionState {
    /// Fresh sources for `motions` at `rates` under the playback `seed`.
    pub fn new(motions: &[ActorMotion], rates: Rates, seed: u64) -> MotionState {
        let layer_count = motions.iter().map(|m| m.layers.len()).sum();
        MotionState {
            seed,
            rates,
            actors: motions
                .iter()
                .map(|m| Channel::new(m.source(rates, seed)))
                .collect(),
            poses: vec![0.0; motions.len()],
            sways: motions.iter().map(|m| m.sway).collect(),
            layers: layer_channels(motions, rates, seed),
            layer_phases: vec![0.0; layer_count],
            layer_raw: vec![
                Sampled {
                    now: 0.0,
                    was: None
                };
                layer_count
            ],
            paths: motions
                .iter()
                .map(|m| Channel::new(m.path_source(rates, seed)))
                .collect(),
            offsets: vec![Vec2::ZERO; motions.len()],
        }
    }

    /// Switches from `old` to `new` motions (same actors) at frame `n`: unchanged poses,
    /// layer phases and paths keep their running source, changed ones start a blend.
    /// Returns false (changing nothing) when the actor lists or their layers differ.
    pub fn retarget(&mut self, old: &[ActorMotion], new: &[ActorMotion], n: u64) -> bool {
        if old.len() != new.len()
            || new.len() != self.actors.len()
            || old
                .iter()
                .zip(new)
                .any(|(a, b)| a.layers.len() != b.layers.len() || a.joins != b.joins)
        {
            return false;
        }
        let (rates, seed) = (self.rates, self.seed);
        let mut first = 0;
        for (i, (was, now)) in old.iter().zip(new).enumerate() {
            if !was.same_pose(now) {
                self.actors[i].switch(now.source(rates, seed), was.sway, n);
            }
            for l in 0..now.layers.len() {
                if was.layers[l] != now.layers[l] {
                    let held = was.layers[l].drive.is_none();
                    self.layers[first + l].switch(now.layer_source(l, rates, seed), held, n);
                }
            }
            first += now.layers.len();
            if was.path != now.path {
                let to = was.path.as_ref().map_or(Vec2::ZERO, |p| p.to);
                self.paths[i].switch(now.path_source(rates, seed), to, n);
            }
        }
        true
    }

    /// Samples every actor, character layer and path at frame `n` under `motions`: the
    /// poses, layer phases, offsets and sway geometry to draw them with. No allocation (a
    /// finished blend frees its old source).
    pub fn sample(&mut self, motions: &[ActorMotion], n: u64) -> FrameMotion<'_> {
        let blend_frames = self.rates.blend_frames();
        for (i, channel) in self.actors.iter_mut().enumerate() {
            let target = motions.get(i).and_then(|m| m.sway);
            let Sampled { now, was } = channel.sample(n, blend_frames);
            (self.poses[i], self.sways[i]) = match was {
                Some((old, sway, w)) => (old + (now - old) * w, blend_sway(sway, target, w as f32)),
                None => (now, target),
            };
        }
        let mut first = 0;
        for m in motions {
            let layers = first..first + m.layers.len();
            first = layers.end;
            self.sample_layers(m, layers, n, blend_frames);
        }
        for (i, channel) in self.paths.iter_mut().enumerate() {
            let to = motions
                .get(i)
                .and_then(|m| m.path.as_ref())
                .map_or(Vec2::ZERO, |p| p.to);
            let Sampled { now, was } = channel.sample(n, blend_frames);
            let offset = to * now as f32;
            self.offsets[i] = match was {
                Some((old, old_to, w)) => (old_to * old as f32).lerp(offset, w as f32),
                None => offset,
            };
        }
        FrameMotion {
            poses: &self.poses,
            sways: &self.sways,
            layers: LayerPoses {
                phases: &self.layer_phases,
                offsets: &self.offsets,
            },
        }
    }

    /// The phases of `m`'s layers (at `range` of every layer) at frame `n`: each its own
    /// source's, a joined layer held near the layer it hangs on unless a retarget drives
    /// it, a blend mixing the old and the new phase each after its own join.
    fn sample_layers(
        &mut self,
        m: &ActorMotion,
        range: std::ops::Range<usize>,
        n: u64,
        blend_frames: u64,
    ) {
        for l in range.clone() {
            self.layer_raw[l] = self.layers[l].sample(n, blend_frames);
        }
        let mix = |now: f64, was: Option<(f64, bool, f64)>| match was {
            Some((old, _, w)) => old + (now - old) * w,
            None => now,
        };
        let raw = &self.layer_raw[range.clone()];
        let phases = &mut self.layer_phases[range];
        for (phase, &Sampled { now, was }) in phases.iter_mut().zip(raw) {
            *phase = mix(now, was);
        }
        // Parents come before the layers joined to them, so each parent's phase is final.
        for &(layer, parent) in &m.joins {
            let held_now = m.layers.get(layer).is_some_and(|l| l.drive.is_none());
            let base = phases[parent];
            let hold = |own: f64, held: bool| {
                if held {
                    join_phase(base, own, JOINED_LAYER_BOUND)
                } else {
                    own
                }
            };
            let Sampled { now, was } = raw[layer];
            let was = was.map(|(v, held, w)| (hold(v, held), held, w));
            phases[layer] = mix(hold(now, held_now), was);
        }
    }
}

/// A fresh phase channel for every character layer of `motions`, in order.
fn layer_channels(motions: &[ActorMotion], rates: Rates, seed: u64) -> Vec<Channel<bool>> {
    motions
        .iter()
        .flat_map(|m| {
            (0..m.layers.len()).map(move |l| Channel::new(m.layer_source(l, rates, seed)))
        })
        .collect()
}

/// Weight of the new motion `k` frames into a blend of `frames`: a smoothstep from just
/// above 0 to just below 1 (the next frame is all new).
fn blend_weight(k: u64, frames: u64) -> f64 {
    let t = (k + 1) as f64 / (frames + 1) as f64;
    t * t * (3.0 - 2.0 * t)
}

/// Sway geometry part way (`w`) from `old` to `new`.
fn blend_sway(
    old: Option<PreparedSway>,
    new: Option<PreparedSway>,
    w: f32,
) -> Option<PreparedSway> {
    match (old, new) {
        (Some(a), Some(b)) => Some(PreparedSway {
            pivot: a.pivot.lerp(b.pivot, w),
            reach: a.reach + (b.reach - a.reach) * w,
            bend: a.bend + (b.bend - a.bend) * w,
        }),
        (a, b) => b.or(a),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::SwaySettings;

    use super::super::model::Motion;

    fn sway(amplitude_deg: f64) -> ActorMotion {
        ActorMotion {
            motion: Motion::Sway(SwaySettings {
                amplitude_rad: amplitude_deg.to_radians(),
                ..SwaySettings::default()
            }),
            sway: Some(PreparedSway {
                pivot: Vec2::new(10.0, 100.0),
                reach: 100.0,
                bend: 1.5,
            }),
            seed_stream: Some(1),
            layers: Vec::new(),
            joins: Vec::new(),
            path: None,
        }
    }

    #[test]
    fn a_retarget_blends_the_changed_actor_and_keeps_the_others() {
        let still = ActorMotion {
            motion: Motion::Cycle { period: 1.0 },
            sway: None,
            seed_stream: Some(0),
            layers: Vec::new(),
            joins: Vec::new(),
            path: None,
        };
        let old = vec![still.clone(), sway(4.0)];
        let mut new = vec![still, sway(12.0)];
        new[1].sway.as_mut().unwrap().pivot = Vec2::new(30.0, 100.0);
        let rates = Rates {
            scene: 30,
            play: 30,
        };
        let blend = rates.blend_frames();
        let mut state = MotionState::new(&old, rates, 7);
        let mut reference_old = MotionState::new(&old, rates, 7);
        let mut reference_new = MotionState::new(&new, rates, 7);
        let swap_at = 100;
        for n in 0..swap_at {
            state.sample(&old, n);
        }
        assert!(state.retarget(&old, &new, swap_at));
        for n in swap_at..swap_at + blend + 5 {
            let frame = state.sample(&new, n);
            let (poses, sways) = (frame.poses.to_vec(), frame.sways.to_vec());
            let a = reference_old.sample(&old, n).poses.to_vec();
            let b = reference_new.sample(&new, n).poses;
            assert_eq!(poses[0], b[0], "the character's source kept running");
            let k = n - swap_at;
            if k < blend {
                let w = blend_weight(k, blend);
                assert!((poses[1] - (a[1] + (b[1] - a[1]) * w)).abs() < 1e-12);
                let x = sways[1].unwrap().pivot.x;
                assert!(x > 10.0 && x < 30.0, "the pivot moves over: {x}");
            } else {
                assert_eq!(poses[1], b[1], "after the blend: the new source alone");
                assert_eq!(sways[1], new[1].sway);
            }
        }
        assert!(blend_weight(0, blend) > 0.0 && blend_weight(blend - 1, blend) < 1.0);
    }
}
