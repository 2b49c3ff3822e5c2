//! Between a prepared scene and the regression: the inputs each character's components
//! hand the fit (their anchors, correspondences, contour pieces and bone), and the fitted
//! key-motions attached back to the layers, so the renderer draws the regression's
//! in-between contours instead of straight-line anchor paths.

use std::path::Path;

use glam::Vec2;
use nalgebra::Point2;

use crate::error::InputError;
use crate::keymotion::file::KeyMotionModel;
use crate::keymotion::fit::ComponentInput;
use crate::keymotion::{ClosedSpline, KEY_MOTIONS, key_phase};
use crate::render::{ComponentPairs, PointPaths, PreparedActor, PreparedCharacter, PreparedScene};

impl PreparedScene {
    /// The regression inputs of every character's components, in scene order; a
    /// component's name is `actor/component`.
    pub fn fit_inputs(&self) -> Vec<ComponentInput> {
        self.characters()
            .flat_map(|c| {
                (0..c.sequence.steps()).flat_map(move |k| {
                    step_components(c, k).iter().map(move |comp| {
                        let point = |v: &Vec2| Point2::new(v.x as f64, v.y as f64);
                        let mut pieces: Vec<Vec<Vec2>> = Vec::new();
                        for (i, p) in comp.a.iter().enumerate() {
                            if i == 0 || comp.pieces[i] != comp.pieces[i - 1] {
                                pieces.push(Vec::new());
                            }
                            if let Some(piece) = pieces.last_mut() {
                                piece.push(*p);
                            }
                        }
                        ComponentInput {
                            name: fitted_name(c, k, &comp.name),
                            anchors: comp.a.iter().map(point).collect(),
                            targets: comp.b.iter().map(point).collect(),
                            pieces,
                            bone: comp.bone.clone(),
                        }
                    })
                })
            })
            .collect()
    }

    /// Makes every layer follow the fitted key-motions of `model` (fitted from this scene's
    /// [`fit_inputs`](Self::fit_inputs)); `path` names the model in errors.
    ///
    /// Pose B's side is re-anchored on the regression's end contour: its texture is sampled
    /// where the smooth field says each anchor of A went (`a + f(a)`), not at the raw
    /// correspondence, so both warps follow one smooth correspondence (this is what lifts
    /// PSNR against real in-between frames), and at `s = 1` pose B is drawn unwarped.
    pub fn attach_model(&mut self, model: &KeyMotionModel, path: &Path) -> Result<(), InputError> {
        let mismatch = |what: String| {
            InputError::file(
                path,
                format!("does not fit this scene ({what}); run `inbetween fit` to rebuild it"),
            )
        };
        let expected: usize = self
            .characters()
            .flat_map(|c| (0..c.sequence.steps()).map(|k| step_components(c, k).len()))
            .sum();
        if model.components.len() != expected {
            return Err(mismatch(format!(
                "{} components, the scene has {expected}",
                model.components.len()
            )));
        }
        let phases: Vec<f32> = std::iter::once(0.0)
            .chain((1..=KEY_MOTIONS).map(|i| key_phase(i) as f32))
            .chain(std::iter::once(1.0))
            .collect();
        let mut fitted = model.components.iter();
        for actor in &mut self.actors {
            let PreparedActor::Character(c) = actor else {
                continue;
            };
            for k in 0..c.sequence.steps() {
                let mut knots_per_component = Vec::new();
                for comp in step_components(c, k) {
                    let Some(f) = fitted.next() else {
                        return Err(mismatch("too few components".into()));
                    };
                    let name = fitted_name(c, k, &comp.name);
                    if f.name != name {
                        return Err(mismatch(format!(
                            "`{}` where `{name}` was expected",
                            f.name
                        )));
                    }
                    let km = &f.key_motions;
                    if km.phases.len() != KEY_MOTIONS
                        || km.phases.len() != km.contours.len()
                        || km
                            .phases
                            .iter()
                            .enumerate()
                            .any(|(i, &p)| (p - key_phase(i + 1)).abs() > 1e-9)
                    {
                        return Err(mismatch(format!("`{name}` has other key-motion phases")));
                    }
                    let mut knots = vec![comp.a.clone()];
                    knots.extend(km.contours.iter().map(|pieces| flatten(pieces)));
                    knots.push(flatten(&km.end));
                    if knots.iter().any(|k| k.len() != comp.a.len()) {
                        return Err(mismatch(format!("`{name}` has another number of anchors")));
                    }
                    knots_per_component.push(knots);
                }
                let bloess = c.bloess;
                let layers = match k {
                    0 => &mut c.layers,
                    _ => &mut c.later_steps[k - 1].layers,
                };
                for layer in layers {
                    let b_smooth: Vec<Vec2> = layer
                        .members
                        .iter()
                        .flat_map(|&ci| knots_per_component[ci][KEY_MOTIONS + 1].iter().copied())
                        .collect();
                    let knots: Vec<Vec<Vec2>> = (0..phases.len())
                        .map(|k| {
                            layer
                                .members
                                .iter()
                                .flat_map(|&ci| knots_per_component[ci][k].iter().copied())
                                .collect()
                        })
                        .collect();
                    let paths = PointPaths::through(&phases, &knots)
                        .ok_or_else(|| mismatch("its key-motions differ in shape".into()))?;
                    layer.follow(paths, &b_smooth, &bloess);
                }
            }
        }
        Ok(())
    }

    pub(super) fn characters(&self) -> impl Iterator<Item = &PreparedCharacter> {
        self.actors.iter().filter_map(|a| match a {
            PreparedActor::Character(c) => Some(c),
            PreparedActor::Prop(_) => None,
        })
    }
}

/// Step `k`'s components of `c` (0: the first step's, [`PreparedCharacter::components`]).
fn step_components(c: &PreparedCharacter, k: usize) -> &[ComponentPairs] {
    match k {
        0 => &c.components,
        _ => &c.later_steps[k - 1].components,
    }
}

/// The name a component of step `k` of `c` is fitted and stored under: `actor/component`
/// for the first step (as for every two-pose character), `actor/step K/component` after.
fn fitted_name(c: &PreparedCharacter, k: usize, component: &str) -> String {
    match k {
        0 => format!("{}/{component}", c.name),
        _ => format!("{}/step {k}/{component}", c.name),
    }
}

fn flatten(pieces: &[ClosedSpline]) -> Vec<Vec2> {
    pieces
        .iter()
        .flat_map(|s| (0..s.len()).map(move |i| s.control(i)))
        .collect()
}
