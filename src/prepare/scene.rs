//! From a validated scene to the [`PreparedScene`] the renderer draws: mattes and clean
//! plates for pictures without alpha, each prop's warp grid and sway, and each character's
//! key poses prepared step by step (a [`PosePair`] per step), paced by how much each step
//! changes the picture.

use std::path::Path;

use glam::Vec2;

use crate::error::InputError;
use crate::matte::MattedPictures;
use crate::raster::{Pixmap, load_cut_out, load_picture};
use crate::render::{
    PoseSequence, PoseStep, PreparedActor, PreparedCharacter, PreparedProp, PreparedScene,
    PreparedSway, reach,
};
use crate::reuse::{Key, Reuse};
use crate::scene::{ActorKind, Character, CorrespondenceMode, Scene};
use crate::trajectory::BEND_EXPONENT;
use crate::warp::{Edges, WarpSource};

use super::PrepareSettings;
use super::pose_pair::{PosePair, layer_grid};
use super::step_pace::{pose_change, step_pace};

impl PreparedScene {
    /// Reads every picture of `scene` and prepares it for rendering.
    pub fn prepare(scene: &Scene, settings: &PrepareSettings) -> Result<Self, InputError> {
        PreparedScene::prepare_reusing(scene, settings, &mut Reuse::off())
    }

    /// [`PreparedScene::prepare`], taking every matte, clean plate, pose pair and prop grid
    /// whose inputs are unchanged from `reuse` (the same result, computed once).
    pub fn prepare_reusing(
        scene: &Scene,
        settings: &PrepareSettings,
        reuse: &mut Reuse,
    ) -> Result<Self, InputError> {
        // Pictures without alpha: automatic mattes, and the clean plate behind them.
        let matted = MattedPictures::build_reusing(scene, reuse)?;
        let background = match scene.background.as_deref() {
            Some(path) => {
                let plate = matted.clean_plate_reusing(scene, path, load_picture(path)?, reuse);
                Some(WarpSource::whole(&plate, Edges::Extend))
            }
            None => None,
        };
        let mut actors = Vec::with_capacity(scene.actors.len());
        for (i, actor) in scene.actors.iter().enumerate() {
            actors.push(match &actor.kind {
                ActorKind::Character(c) => PreparedActor::Character(prepare_character(
                    &actor.name,
                    c,
                    (&matted, i),
                    actor.at,
                    actor.scale,
                    settings,
                    reuse,
                )?),
                ActorKind::Prop(p) => {
                    let picture = match matted.picture(i, 0) {
                        Some(cut) => cut.clone(),
                        None => load_cut_out(&p.picture)?,
                    };
                    let mut key = Key::new("prop");
                    key.picture(&picture).debug(settings);
                    let source = reuse.get_or_try(key, || {
                        let grid = layer_grid(&picture, settings, &p.picture)?;
                        Ok::<_, InputError>(WarpSource::new(&picture, grid, Edges::Transparent))
                    })?;
                    let sway = p.sway.as_ref().map(|s| {
                        let rest: Vec<Vec2> = source.grid().vertices().collect();
                        PreparedSway {
                            pivot: s.pivot,
                            reach: reach(&rest, s.pivot),
                            bend: BEND_EXPONENT,
                        }
                    });
                    PreparedActor::Prop(PreparedProp {
                        at: actor.at,
                        scale: actor.scale,
                        source,
                        sway,
                    })
                }
            });
        }
        Ok(PreparedScene {
            size: (scene.size[0], scene.size[1]),
            fps: scene.fps,
            seed: scene.seed,
            background,
            background_color: scene.background_color,
            actors,
        })
    }

    /// Prepares an in-between of two pictures with no scene file: one character at the
    /// origin of a canvas the size of the larger picture, nothing behind it.
    pub fn from_two_pictures(
        a: (&Path, Pixmap),
        b: (&Path, Pixmap),
        settings: &PrepareSettings,
    ) -> Result<Self, InputError> {
        let size = (a.1.width().max(b.1.width()), a.1.height().max(b.1.height()));
        let at = Vec2::new(
            ((size.0 - a.1.width()) / 2) as f32,
            (size.1 - a.1.height()) as f32,
        );
        let origin_b = a.1.bottom_centre_origin_of(&b.1);
        let pair = PosePair {
            paths: [a.0, b.0],
            pictures: [a.1, b.1],
            origin_b,
            labels: None,
            components: &[],
            layers: &[vec![0]],
            skeleton: None,
            mode: CorrespondenceMode::Automatic,
            overlap: 0,
        };
        let (layers, components) = pair.prepare_with_parts(settings)?;
        let character = PreparedCharacter {
            name: "character".into(),
            at,
            scale: 1.0,
            layers,
            components,
            bloess: settings.bloess,
            period: 1.0,
            blend: settings.blend,
            colour_tolerance: settings.colour_tolerance,
            later_steps: Vec::new(),
            sequence: PoseSequence::PAIR,
            step_pace: step_pace(&[1.0]),
        };
        Ok(PreparedScene {
            size,
            fps: 30,
            seed: 0,
            background: None,
            background_color: [0; 4],
            actors: vec![PreparedActor::Character(character)],
        })
    }
}

/// Prepares character `c` (actor `index` of the scene, cut out by `matted` when it has a
/// matte): every step of its key poses is a [`PosePair`] of two consecutive poses prepared
/// as a two-pose character is, each pose standing with its bottom centre on the first's.
fn prepare_character(
    name: &str,
    c: &Character,
    (matted, index): (&MattedPictures, usize),
    at: Vec2,
    scale: f32,
    settings: &PrepareSettings,
    reuse: &mut Reuse,
) -> Result<PreparedCharacter, InputError> {
    let labels = match &c.labels {
        Some(paths) => Some(
            paths
                .iter()
                .map(|p| load_picture(p))
                .collect::<Result<Vec<_>, _>>()?,
        ),
        None => None,
    };
    let pictures = (0..c.poses.len())
        .map(|p| match matted.picture(index, p) {
            Some(cut) => Ok(cut.clone()),
            None => load_cut_out(&c.poses[p]),
        })
        .collect::<Result<Vec<_>, _>>()?;
    // Where each pose's picture origin sits in the first pose's picture.
    let origins: Vec<Vec2> = pictures
        .iter()
        .map(|p| pictures[0].bottom_centre_origin_of(p))
        .collect();
    let mut steps = Vec::new();
    let mut changes = Vec::new();
    let pairs = c.cycle.pairs(c.poses.len());
    for &[from, to] in &pairs {
        // Only a sequence of more than one step has a pace to share out.
        let change = match pairs.len() {
            1 => 1.0,
            _ => pose_change(&pictures[from], origins[from], &pictures[to], origins[to]),
        };
        changes.push(change);
        let pair = PosePair {
            paths: [&c.poses[from], &c.poses[to]],
            pictures: [pictures[from].clone(), pictures[to].clone()],
            origin_b: origins[to] - origins[from],
            labels: match (&c.labels, &labels) {
                (Some(paths), Some(read)) => Some((
                    [paths[from].as_path(), paths[to].as_path()],
                    [read[from].clone(), read[to].clone()],
                )),
                _ => None,
            },
            components: &c.components,
            layers: &c.layers,
            skeleton: c.skeleton.as_ref().or(matted.skeleton(index)),
            mode: c.correspondence,
            overlap: 0,
        };
        let (layers, components) =
            reuse.get_or_try(pair.key(settings), || pair.prepare_with_parts(settings))?;
        steps.push(PoseStep {
            layers,
            components,
            origin: origins[from],
        });
    }
    let mut steps = steps.into_iter();
    let Some(first) = steps.next() else {
        return Err(InputError::file(&c.poses[0], "a character needs two poses"));
    };
    Ok(PreparedCharacter {
        name: name.to_string(),
        at,
        scale,
        layers: first.layers,
        components: first.components,
        bloess: settings.bloess,
        period: c.period,
        blend: settings.blend,
        colour_tolerance: settings.colour_tolerance,
        later_steps: steps.collect(),
        sequence: PoseSequence {
            poses: c.poses.len(),
            cycle: c.cycle,
        },
        step_pace: step_pace(&changes),
    })
}
