//! From a validated scene to everything rendering needs: pictures read, layers cut out,
//! contours traced, correspondences found, warp grids and BLOESS coefficients built.

use std::path::Path;

use glam::Vec2;

use crate::correspond::{self, AlignOptions, BoneSpec, Joint, Skeleton2d};
use crate::error::InputError;
use crate::keymotion::{AttachedBone, SkeletonMotion};
use crate::matte::MattedPictures;
use crate::parts::{FoundParts, PartSettings, find_parts};
use crate::raster::{Pixmap, load_cut_out, load_picture, neighbours4};
use crate::reuse::{Key, Reuse};
use crate::rig::{FoundRig, find_rig};
use crate::scene::{ActorKind, Character, CorrespondenceMode, Scene, SkeletonSpec};
use crate::shape::{self, AnchorSpacing, Component};
use crate::trajectory::BEND_EXPONENT;
use crate::warp::{BloessParams, BloessWeights, Edges, Grid, WarpSource};

use super::character::{
    Blend, ComponentPairs, PoseSequence, PoseSide, PoseStep, PreparedCharacter, PreparedLayer,
};
use super::paths::PointPaths;
use super::reach;
use super::step_pace::{pose_change, step_pace};

/// Default [`PrepareSettings::colour_tolerance`]: chosen by leave-one-sequence-out over the
/// five shared walk cycles among 64, 112, 160 and 208 (the tolerances that still switch
/// colours that differ a lot; 255 would mix everything), by mean PSNR of the in-between at
/// phase 0.5 (the outline, and so IoU, does not depend on it): every fold chose 208.
pub const DEFAULT_COLOUR_TOLERANCE: f32 = 208.0;

/// Knobs of preparation; the defaults are what scenes get.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrepareSettings {
    /// Cells per side of each layer's warp grid, at most.
    pub grid_cells: u32,
    /// The smallest side of a grid cell in picture pixels: a small picture gets fewer
    /// cells ([`Grid::MIN_CELL_PX`]).
    pub min_cell_px: f32,
    /// Arc-length spacing of anchor points along contours, in picture pixels.
    pub anchor_spacing: f32,
    /// Radius, in pixels of contour, of the median filter applied to correspondence
    /// displacements before the warp (0 turns it off).
    pub displacement_smoothing: f32,
    /// BLOESS localisation.
    pub bloess: BloessParams,
    /// How the two poses are blended.
    pub blend: Blend,
    /// [`crate::warp::Morph::colour_tolerance`]: colours of the two warps closer than this
    /// are mixed, farther ones switched.
    pub colour_tolerance: f32,
    /// Split characters without label images (and without a skeleton, whose attachments
    /// name scene components) into the moving parts [`crate::parts`] finds; `None` warps
    /// each such character as one piece.
    pub parts: Option<PartSettings>,
    /// Cut characters without label images or a skeleton into the bones of the rig
    /// [`crate::rig`] reads from their two drawings, each on its found bone (before
    /// `parts`; a figure without a rig falls back with one log line).
    pub rig: bool,
}

impl Default for PrepareSettings {
    fn default() -> Self {
        PrepareSettings {
            grid_cells: Grid::DEFAULT_CELLS,
            min_cell_px: Grid::MIN_CELL_PX,
            anchor_spacing: 2.0,
            displacement_smoothing: 24.0,
            bloess: BloessParams::default(),
            blend: Blend::Morph,
            colour_tolerance: DEFAULT_COLOUR_TOLERANCE,
            parts: None,
            rig: false,
        }
    }
}

/// A scene ready to render: immutable, shareable between threads.
#[derive(Clone, Debug)]
pub struct PreparedScene {
    /// Canvas size (width, height) in pixels.
    pub size: (u32, u32),
    /// Frames per second of playback.
    pub fps: u32,
    /// Seed for playback randomness.
    pub seed: u64,
    /// Background picture, scaled to the canvas when drawn.
    pub background: Option<WarpSource>,
    /// Colour under everything (straight RGBA).
    pub background_color: [u8; 4],
    /// Actors in painter's order.
    pub actors: Vec<PreparedActor>,
}

/// One actor ready to draw.
#[derive(Clone, Debug)]
pub enum PreparedActor {
    /// Two poses, in-betweened by phase.
    Character(PreparedCharacter),
    /// One picture, optionally swaying.
    Prop(PreparedProp),
}

/// A prop ready to draw.
#[derive(Clone, Debug)]
pub struct PreparedProp {
    /// Canvas position of the picture's origin.
    pub at: Vec2,
    /// Canvas pixels per picture pixel.
    pub scale: f32,
    /// The picture with its warp grid over the opaque area.
    pub source: WarpSource,
    /// Sway pivot and reach, when it sways.
    pub sway: Option<PreparedSway>,
}

/// A prop's sway geometry in picture coordinates (the scene's, or a retarget's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreparedSway {
    /// The point that stays put.
    pub pivot: Vec2,
    /// Distance from the pivot where the full sway angle is reached (by default the
    /// farthest grid vertex).
    pub reach: f32,
    /// Exponent of the bend profile (see [`super::sway_vertices`]).
    pub bend: f32,
}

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
        let origin_b = bottom_centre_origin(&a.1, &b.1);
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

    /// One line per actor saying what preparation found (for `check` and logs).
    pub fn actor_summaries(&self) -> Vec<String> {
        self.actors
            .iter()
            .map(|a| match a {
                PreparedActor::Character(c) => {
                    let pairs: usize = c.layers.iter().map(|l| l.sides()[0].points.len()).sum();
                    let grid = c.layers[0].sides()[0].source.grid();
                    let steps = match c.sequence.steps() {
                        1 => String::new(),
                        n => format!(" (first of {n} steps, {} poses)", c.sequence.poses),
                    };
                    format!(
                        "{} layer(s), {pairs} anchor correspondences, {} x {} grid{steps}",
                        c.layers.len(),
                        grid.cols(),
                        grid.rows()
                    )
                }
                PreparedActor::Prop(p) => {
                    let grid = p.source.grid();
                    format!("{} x {} grid", grid.cols(), grid.rows())
                }
            })
            .collect()
    }
}

fn layer_grid(
    picture: &Pixmap,
    settings: &PrepareSettings,
    path: &Path,
) -> Result<Grid, InputError> {
    Grid::over_alpha_sized(
        picture,
        settings.grid_cells,
        settings.min_cell_px,
        Grid::DEFAULT_MARGIN,
    )
    .ok_or_else(|| InputError::file(path, "picture is fully transparent: nothing to draw"))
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
        .map(|p| bottom_centre_origin(&pictures[0], p))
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

/// Where picture `b` sits on picture `a` when their bottom centres meet (whole pixels).
fn bottom_centre_origin(a: &Pixmap, b: &Pixmap) -> Vec2 {
    Vec2::new(
        (a.width() as f32 - b.width() as f32) * 0.5,
        a.height() as f32 - b.height() as f32,
    )
    .floor()
}

/// A skeleton in actor coordinates and the scene's (component, bone) attachments.
struct AttachedSkeleton {
    motion: SkeletonMotion,
    attach: Vec<(usize, usize)>,
}

/// One component's matched anchors, each pose in its own picture's coordinates.
struct Matched {
    a: Vec<Vec2>,
    b: Vec<Vec2>,
    pieces: Vec<usize>,
}

/// The two poses of a character (or of one step of its key poses) with everything needed
/// to relate them.
struct PosePair<'a> {
    paths: [&'a Path; 2],
    pictures: [Pixmap; 2],
    /// Where pose B's picture sits on pose A's (see [`PosePair::origin_b`]).
    origin_b: Vec2,
    /// Label image paths and pictures, one per pose.
    labels: Option<([&'a Path; 2], [Pixmap; 2])>,
    /// Component names and label colours; empty means the whole picture is one.
    components: &'a [(String, [u8; 3])],
    /// Layers as lists of component indices (index 0 is "all" without labels).
    layers: &'a [Vec<usize>],
    skeleton: Option<&'a SkeletonSpec>,
    mode: CorrespondenceMode,
    /// Pixels each layer's texture reaches beyond its own label into its neighbours', so
    /// parts that meet leave no seam between their antialiased edges (0: labels exactly).
    overlap: u32,
}

/// [`PosePair::overlap`] of automatic parts: two pixels, the width of an antialiased edge
/// on both sides of a shared boundary.
const AUTO_PART_OVERLAP: u32 = 2;

/// Layers ready to warp and every component's correspondences, as [`PosePair::prepare`]
/// gives them.
type PreparedPair = (Vec<PreparedLayer>, Vec<ComponentPairs>);

impl PosePair<'_> {
    /// Everything [`PosePair::prepare_with_parts`] reads: both poses' and labels' pixels,
    /// the components, layers, skeleton and correspondence mode, and the settings (the
    /// file names only appear in errors and log lines).
    fn key(&self, settings: &PrepareSettings) -> Key {
        let mut key = Key::new("pose pair");
        for picture in self
            .pictures
            .iter()
            .chain(self.labels.iter().flat_map(|l| &l.1))
        {
            key.picture(picture);
        }
        key.debug(&(
            self.labels.is_some(),
            self.components,
            self.layers,
            self.skeleton,
            self.mode,
            self.overlap,
            self.origin_b,
            settings,
        ));
        key
    }

    /// Where pose B's picture sits on pose A's: bottom centres aligned (for a step of a
    /// sequence, both as they stand on the sequence's first pose).
    fn origin_b(&self) -> Vec2 {
        self.origin_b
    }

    /// [`PosePair::prepare`], on the moving parts [`find_parts`] finds when the settings
    /// ask for them and the scene gives neither labels nor a skeleton. A split that finds
    /// fewer than two parts, or whose parts cannot be traced, falls back to the whole
    /// figure (with a log line), so automatic parts never make a character fail.
    fn prepare_with_parts(&self, settings: &PrepareSettings) -> Result<PreparedPair, InputError> {
        if settings.rig && self.labels.is_none() && self.skeleton.is_none() {
            match find_rig([&self.pictures[0], &self.pictures[1]], self.origin_b()) {
                Ok(rig) => return self.prepare_with_rig(rig, settings),
                Err(e) => tracing::info!(
                    "{}: no rig found ({e}); not cut into bones",
                    self.paths[0].display()
                ),
            }
        }
        let found = match settings.parts {
            Some(parts) if self.labels.is_none() && self.skeleton.is_none() => find_parts(
                [&self.pictures[0], &self.pictures[1]],
                self.origin_b(),
                &parts,
            ),
            _ => None,
        };
        let Some(found) = found else {
            return self.prepare(settings);
        };
        let names: Vec<String> = (0..found.count).map(FoundParts::name).collect();
        self.prepare_labelled(
            &names,
            found.labels,
            &found.order,
            None,
            "automatic parts",
            settings,
        )
    }

    /// [`PosePair::prepare`] on a found rig: one labelled part and layer per bone, each
    /// hanging on its bone.
    fn prepare_with_rig(
        &self,
        rig: FoundRig,
        settings: &PrepareSettings,
    ) -> Result<PreparedPair, InputError> {
        self.prepare_labelled(
            &rig.bones,
            rig.labels,
            &rig.order,
            Some(&rig.skeleton),
            "the rig's parts",
            settings,
        )
    }

    /// [`PosePair::prepare`] on parts found without user input (colour parts or a rig's
    /// bones): part `k` named `names[k]` and painted in `labels` with
    /// [`FoundParts::label_colour`], one layer per part in painter's `order`. Falls back to
    /// the whole figure, with a log line naming `what` failed, when the parts cannot be
    /// traced, so found parts never make a character fail.
    fn prepare_labelled(
        &self,
        names: &[String],
        labels: [Pixmap; 2],
        order: &[usize],
        skeleton: Option<&SkeletonSpec>,
        what: &str,
        settings: &PrepareSettings,
    ) -> Result<PreparedPair, InputError> {
        let components: Vec<(String, [u8; 3])> = names
            .iter()
            .enumerate()
            .map(|(k, name)| (name.clone(), FoundParts::label_colour(k)))
            .collect();
        let layers: Vec<Vec<usize>> = order.iter().map(|&k| vec![k]).collect();
        let labelled = PosePair {
            paths: self.paths,
            pictures: self.pictures.clone(),
            origin_b: self.origin_b,
            labels: Some((self.paths, labels)),
            components: &components,
            layers: &layers,
            skeleton,
            mode: self.mode,
            overlap: AUTO_PART_OVERLAP,
        };
        labelled.prepare(settings).or_else(|e| {
            tracing::warn!(
                "{}: {what} failed ({e}); warping the figure as one piece",
                self.paths[0].display()
            );
            self.prepare(settings)
        })
    }

    /// The layers ready to warp (direct paths) and every component's correspondences.
    fn prepare(&self, settings: &PrepareSettings) -> Result<PreparedPair, InputError> {
        // Pose B stands where pose A stands: bottom centres aligned.
        let origin_b = self.origin_b();
        let origins = [Vec2::ZERO, origin_b];
        let comps: [Vec<Component>; 2] = [0, 1]
            .map(|p| {
                let labels = self.labels.as_ref().map(|(_, l)| &l[p]);
                shape::extract_components(&self.pictures[p], labels)
                    .map_err(|e| e.into_input_error(self.paths[p], self.label_path(p)))
            })
            .try_map_all()?;
        // Pose A's anchors stay within the per-picture budget (coarser beyond it).
        let settings = &PrepareSettings {
            anchor_spacing: shape::budget_spacing(&comps[0], settings.anchor_spacing),
            ..*settings
        };
        let skeleton = self.skeleton_motion(origin_b)?;
        // Per scene component: its contour pairs (points on A, points on B, picture coords).
        let n_comp = self.components.len().max(1);
        let mut pairs: Vec<(Vec<Vec2>, Vec<Vec2>)> = Vec::with_capacity(n_comp);
        let mut components = Vec::with_capacity(n_comp);
        for ci in 0..n_comp {
            let [ca, cb] = [0, 1]
                .map(|p| self.find_component(&comps[p], ci, p))
                .try_map_all()?;
            let Matched { a, b, pieces } = self.correspond(ci, ca, cb, settings)?;
            let bone = skeleton.as_ref().and_then(|s| {
                s.attach
                    .iter()
                    .find(|(c, _)| *c == ci)
                    .map(|&(_, bone)| AttachedBone {
                        skeleton: s.motion.clone(),
                        bone,
                    })
            });
            components.push(ComponentPairs {
                name: self.component_name(ci),
                a: a.clone(),
                b: b.iter().map(|p| origin_b + *p).collect(),
                pieces,
                bone,
            });
            pairs.push((a, b));
        }
        let mut layers = Vec::with_capacity(self.layers.len());
        for (li, members) in self.layers.iter().enumerate() {
            let names = members.iter().map(|&ci| self.component_name(ci)).collect();
            let sides = [0, 1]
                .map(|p| {
                    let texture = self.layer_texture(p, members, li == 0);
                    let grid = layer_grid(&texture, settings, self.paths[p])?;
                    let mut points = Vec::new();
                    for &ci in members {
                        let (a, b) = &pairs[ci];
                        points.extend_from_slice(if p == 0 { a } else { b });
                    }
                    let weights = BloessWeights::build(&grid, &points, &settings.bloess);
                    Ok(PoseSide::new(&texture, grid, weights, points, origins[p]))
                })
                .try_map_all()?;
            let (a, b) = layer_points(&components, members);
            let paths = PointPaths::direct(&a, &b);
            layers.push(PreparedLayer::new(names, members.clone(), sides, paths));
        }
        Ok((layers, components))
    }

    /// Scene component `ci`'s name (`all` without labels).
    fn component_name(&self, ci: usize) -> String {
        self.components
            .get(ci)
            .map_or("all".to_string(), |(n, _)| n.clone())
    }

    /// The skeleton in actor coordinates with the scene's attachments (component, bone), for
    /// per-bone rigid key-motions; `None` without a skeleton, or (with a warning) when its
    /// bones do not form a tree.
    fn skeleton_motion(&self, origin_b: Vec2) -> Result<Option<AttachedSkeleton>, InputError> {
        let Some(spec) = self.skeleton else {
            return Ok(None);
        };
        let skeleton = skeleton_2d(spec)
            .map_err(|e| InputError::file(self.paths[0], format!("skeleton: {e}")))?;
        let point = |v: Vec2| nalgebra::Point2::new(v.x as f64, v.y as f64);
        let joints = skeleton
            .joints()
            .iter()
            .map(|j| [point(j.pose_a), point(origin_b + j.pose_b)])
            .collect();
        let bones = skeleton.bones().iter().map(|b| b.joints).collect();
        match SkeletonMotion::new(joints, bones) {
            Ok(motion) => Ok(Some(AttachedSkeleton {
                motion,
                attach: spec.attach.clone(),
            })),
            Err(e) => {
                tracing::warn!(
                    "{}: {e}; rigid key-motions use each component's global similarity",
                    self.paths[0].display()
                );
                Ok(None)
            }
        }
    }

    /// The label image of pose `p`, when there are label images.
    fn label_path(&self, p: usize) -> Option<&Path> {
        self.labels.as_ref().map(|(lp, _)| lp[p])
    }

    /// The component of pose `p` that scene component `ci` names.
    fn find_component<'c>(
        &self,
        comps: &'c [Component],
        ci: usize,
        p: usize,
    ) -> Result<&'c Component, InputError> {
        let Some((name, colour)) = self.components.get(ci) else {
            return Ok(&comps[0]);
        };
        comps.iter().find(|c| c.label == Some(*colour)).ok_or_else(|| {
            let path = self.label_path(p).unwrap_or(self.paths[p]);
            InputError::file(
                path,
                format!(
                    "component `{name}` (#{:02x}{:02x}{:02x}) has no pixels inside the matte of pose {}",
                    colour[0],
                    colour[1],
                    colour[2],
                    ["A", "B"][p]
                ),
            )
        })
    }

    /// Pose `p`'s pixels that belong to the layer's components (all pixels without labels;
    /// unlabelled pixels go to the back layer so nothing drawn is lost), grown by
    /// [`PosePair::overlap`] pixels.
    fn layer_texture(&self, p: usize, members: &[usize], back: bool) -> Pixmap {
        let picture = &self.pictures[p];
        let Some((_, labels)) = &self.labels else {
            return picture.clone();
        };
        let labels = &labels[p];
        let colours: Vec<[u8; 3]> = members.iter().map(|&ci| self.components[ci].1).collect();
        let known: Vec<[u8; 3]> = self.components.iter().map(|c| c.1).collect();
        let mut keep: Vec<bool> = labels
            .data()
            .chunks_exact(4)
            .map(|lab| {
                // Labels are flat opaque colours, so premultiplied equals straight here.
                let c = [lab[0], lab[1], lab[2]];
                lab[3] >= 128 && (colours.contains(&c) || (back && !known.contains(&c)))
            })
            .collect();
        for _ in 0..self.overlap {
            keep = grow_mask(&keep, picture.width() as usize);
        }
        // The back layer also draws what no label covers; grown, that would reach from the
        // background into every part's outline and carry the whole figure's rim with the
        // back part (a ghost outline wherever it moves), so it is added after the growth.
        if back {
            for (k, lab) in keep.iter_mut().zip(labels.data().chunks_exact(4)) {
                *k |= lab[3] < 128;
            }
        }
        let mut out = picture.clone();
        for (px, keep) in out.data_mut().chunks_exact_mut(4).zip(keep) {
            if !keep {
                px.fill(0);
            }
        }
        out
    }

    /// Anchor correspondences of one component: matched points on A and on B, each in its
    /// own picture's coordinates, and the contour piece of each.
    fn correspond(
        &self,
        ci: usize,
        a: &Component,
        b: &Component,
        settings: &PrepareSettings,
    ) -> Result<Matched, InputError> {
        let anchors =
            shape::component_anchors(a, AnchorSpacing::Pixels(settings.anchor_spacing), ci)
                .map_err(|e| e.into_input_error(self.paths[0], self.label_path(0)))?;
        let pairs = match (self.mode, self.skeleton) {
            (CorrespondenceMode::Skeleton, Some(spec)) => {
                let skeleton = skeleton_2d(spec)
                    .map_err(|e| InputError::file(self.paths[0], format!("skeleton: {e}")))?;
                correspond::skeleton_correspond(&skeleton, ci, &anchors, b)
            }
            _ => correspond::auto_correspond(&anchors, a, b, &AlignOptions::default()),
        };
        let pieces: Vec<usize> = pairs.iter().map(|p| anchors[p.anchor].piece).collect();
        let mut disp: Vec<Vec2> = pairs.iter().map(|p| p.b - p.a).collect();
        let radius = (settings.displacement_smoothing / settings.anchor_spacing).round() as usize;
        median_along_contour(&mut disp, &pieces, radius);
        let (a, b) = pairs
            .iter()
            .zip(&disp)
            .map(|(p, d)| (p.a, p.a + *d))
            .unzip();
        Ok(Matched { a, b, pieces })
    }
}

/// `mask` (row-major, `width` wide) grown by one pixel in the four directions.
fn grow_mask(mask: &[bool], width: usize) -> Vec<bool> {
    let height = mask.len() / width.max(1);
    (0..mask.len())
        .map(|i| mask[i] || neighbours4(i, width, height).any(|j| mask[j]))
        .collect()
}

/// The points of a layer's member components, concatenated in member order: in pose A and
/// in pose B (actor coordinates).
pub(super) fn layer_points(
    components: &[ComponentPairs],
    members: &[usize],
) -> (Vec<Vec2>, Vec<Vec2>) {
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for &ci in members {
        a.extend_from_slice(&components[ci].a);
        b.extend_from_slice(&components[ci].b);
    }
    (a, b)
}

/// Replaces each displacement by the per-axis median of its neighbours within `radius`
/// places along the same closed piece of contour.
///
/// Correspondences of drawn poses have outliers (a toe matched to a heel where a leg hides
/// behind the other); one outlier drags the warp of everything within the BLOESS bandwidth.
/// A median keeps real steps in the displacement (a limb that moves against the body) while
/// dropping isolated wrong matches.
fn median_along_contour(disp: &mut [Vec2], pieces: &[usize], radius: usize) {
    if radius == 0 {
        return;
    }
    let mut xs = Vec::with_capacity(2 * radius + 1);
    let mut ys = Vec::with_capacity(2 * radius + 1);
    let mut start = 0;
    while start < disp.len() {
        let len = pieces[start..]
            .iter()
            .take_while(|&&p| p == pieces[start])
            .count();
        let run: Vec<Vec2> = disp[start..start + len].to_vec();
        let r = radius.min((len - 1) / 2);
        for (i, out) in disp[start..start + len].iter_mut().enumerate() {
            xs.clear();
            ys.clear();
            for j in 0..=2 * r {
                let d = run[(i + len + j - r) % len];
                xs.push(d.x);
                ys.push(d.y);
            }
            xs.sort_by(f32::total_cmp);
            ys.sort_by(f32::total_cmp);
            *out = Vec2::new(xs[r], ys[r]);
        }
        start += len;
    }
}

/// The scene's skeleton in the correspondence stage's terms: bones carry the index of the
/// component attached to them.
fn skeleton_2d(spec: &SkeletonSpec) -> Result<Skeleton2d, correspond::SkeletonError> {
    let joints = spec
        .joints
        .iter()
        .map(|(name, [a, b])| Joint {
            name: name.clone(),
            pose_a: *a,
            pose_b: *b,
        })
        .collect();
    let bones: Vec<BoneSpec> = spec
        .bones
        .iter()
        .enumerate()
        .map(|(bi, [ja, jb])| BoneSpec {
            from: spec.joints[*ja].0.clone(),
            to: spec.joints[*jb].0.clone(),
            component: spec.attach.iter().find(|(_, b)| *b == bi).map(|(c, _)| *c),
        })
        .collect();
    Skeleton2d::new(joints, &bones)
}

/// `[T; 2]` of results into a result of `[T; 2]`.
trait TryMapAll<T> {
    fn try_map_all(self) -> Result<[T; 2], InputError>;
}

impl<T> TryMapAll<T> for [Result<T, InputError>; 2] {
    fn try_map_all(self) -> Result<[T; 2], InputError> {
        let [a, b] = self;
        Ok([a?, b?])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_drops_an_outlier_and_keeps_a_step() {
        let mut d: Vec<Vec2> = (0..20)
            .map(|i| Vec2::new(if i < 10 { 0.0 } else { 5.0 }, 1.0))
            .collect();
        d[4] = Vec2::new(40.0, -30.0);
        let pieces = vec![0; 20];
        median_along_contour(&mut d, &pieces, 2);
        assert_eq!(d[4], Vec2::new(0.0, 1.0), "the outlier is gone");
        assert_eq!(d[8], Vec2::new(0.0, 1.0));
        assert_eq!(d[12], Vec2::new(5.0, 1.0), "the step stays");
    }

    #[test]
    fn median_stays_within_a_piece() {
        let mut d = vec![
            Vec2::ZERO,
            Vec2::ZERO,
            Vec2::ZERO,
            Vec2::ONE,
            Vec2::ONE,
            Vec2::ONE,
        ];
        let pieces = vec![0, 0, 0, 1, 1, 1];
        median_along_contour(&mut d, &pieces, 5);
        assert_eq!(
            d,
            vec![
                Vec2::ZERO,
                Vec2::ZERO,
                Vec2::ZERO,
                Vec2::ONE,
                Vec2::ONE,
                Vec2::ONE
            ]
        );
    }

    #[test]
    fn the_back_layer_of_found_parts_does_not_reach_into_the_figures_rim() {
        // A 20 x 20 square, its left half part 1 (the back layer), its right half part 2;
        // the parts overlap by two pixels where they meet, and the back layer also takes
        // what no label covers (the background), but not the right part's rim.
        let mut picture = Pixmap::new(30, 30);
        picture.fill_rect([5, 5, 25, 25], [200, 40, 40, 255]);
        let mut labels = Pixmap::new(30, 30);
        let [r, g, b] = FoundParts::label_colour(0);
        labels.fill_rect([5, 5, 15, 25], [r, g, b, 255]);
        let [r, g, b] = FoundParts::label_colour(1);
        labels.fill_rect([15, 5, 25, 25], [r, g, b, 255]);
        let path = Path::new("a.png");
        let components = [
            ("part1".to_string(), FoundParts::label_colour(0)),
            ("part2".to_string(), FoundParts::label_colour(1)),
        ];
        let layers = [vec![0], vec![1]];
        let pair = PosePair {
            paths: [path, path],
            pictures: [picture.clone(), picture],
            origin_b: Vec2::ZERO,
            labels: Some(([path, path], [labels.clone(), labels])),
            components: &components,
            layers: &layers,
            skeleton: None,
            mode: CorrespondenceMode::Automatic,
            overlap: AUTO_PART_OVERLAP,
        };
        let back = pair.layer_texture(0, &[0], true);
        let drawn: Vec<(u32, u32)> = (0..30)
            .flat_map(|y| (0..30).map(move |x| (x, y)))
            .filter(|&(x, y)| back.pixel(x, y)[3] > 0)
            .collect();
        // Its own half and two columns into the other, nothing of the right half's rim.
        assert!(
            drawn
                .iter()
                .all(|&(x, y)| (5..17).contains(&x) && (5..25).contains(&y))
        );
        assert_eq!(drawn.len(), 12 * 20);
    }
}
