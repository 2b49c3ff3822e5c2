//! From a validated scene to everything rendering needs: pictures read, layers cut out,
//! contours traced, correspondences found, warp grids and BLOESS coefficients built.

use std::path::Path;

use glam::Vec2;

use crate::error::InputError;
use crate::raster::{Pixmap, load_picture};
use crate::scene::{ActorKind, Character, CorrespondenceMode, Scene, SkeletonSpec};
use crate::shape::{self, AnchorSpacing, Component};
use crate::warp::{BloessParams, BloessWeights, Grid};

use super::character::{Blend, PoseSide, PreparedCharacter, PreparedLayer};
use super::reach;

/// Knobs of preparation; the defaults are what scenes get.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrepareSettings {
    /// Cells per side of each layer's warp grid.
    pub grid_cells: u32,
    /// Arc-length spacing of anchor points along contours, in picture pixels.
    pub anchor_spacing: f32,
    /// BLOESS localisation.
    pub bloess: BloessParams,
    /// How the two poses are blended.
    pub blend: Blend,
}

impl Default for PrepareSettings {
    fn default() -> Self {
        PrepareSettings {
            grid_cells: Grid::DEFAULT_CELLS,
            anchor_spacing: 2.0,
            bloess: BloessParams::default(),
            blend: Blend::TwoSource,
        }
    }
}

/// A scene ready to render: immutable, shareable between threads.
#[derive(Clone, Debug)]
pub struct PreparedScene {
    /// Canvas size in pixels.
    pub size: [u32; 2],
    /// Frames per second of playback.
    pub fps: u32,
    /// Seed for playback randomness.
    pub seed: u64,
    /// Background picture, scaled to the canvas when drawn.
    pub background: Option<Pixmap>,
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
    /// The picture.
    pub picture: Pixmap,
    /// Its warp grid (over the opaque area).
    pub grid: Grid,
    /// Sway pivot and reach, when it sways.
    pub sway: Option<PreparedSway>,
}

/// A prop's sway geometry in picture coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreparedSway {
    /// The point that stays put.
    pub pivot: Vec2,
    /// Distance from the pivot to the farthest grid vertex.
    pub reach: f32,
}

impl PreparedScene {
    /// Reads every picture of `scene` and prepares it for rendering.
    pub fn prepare(scene: &Scene, settings: &PrepareSettings) -> Result<Self, InputError> {
        let background = scene.background.as_deref().map(load_picture).transpose()?;
        let mut actors = Vec::with_capacity(scene.actors.len());
        for actor in &scene.actors {
            actors.push(match &actor.kind {
                ActorKind::Character(c) => PreparedActor::Character(prepare_character(
                    c, actor.at, actor.scale, settings,
                )?),
                ActorKind::Prop(p) => {
                    let picture = load_picture(&p.picture)?;
                    let grid = layer_grid(&picture, settings, &p.picture)?;
                    let sway = p.sway.as_ref().map(|s| {
                        let rest: Vec<Vec2> = grid.vertices().collect();
                        PreparedSway {
                            pivot: s.pivot,
                            reach: reach(&rest, s.pivot),
                        }
                    });
                    PreparedActor::Prop(PreparedProp {
                        at: actor.at,
                        scale: actor.scale,
                        picture,
                        grid,
                        sway,
                    })
                }
            });
        }
        Ok(PreparedScene {
            size: scene.size,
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
        let size = [a.1.width().max(b.1.width()), a.1.height().max(b.1.height())];
        let at = Vec2::new(
            ((size[0] - a.1.width()) / 2) as f32,
            (size[1] - a.1.height()) as f32,
        );
        let pair = PosePair {
            paths: [a.0, b.0],
            pictures: [a.1, b.1],
            labels: None,
            components: &[],
            layers: &[vec![0]],
            skeleton: None,
            mode: CorrespondenceMode::Automatic,
        };
        let character = PreparedCharacter {
            at,
            scale: 1.0,
            layers: pair.prepare(settings)?,
            period: 1.0,
            blend: settings.blend,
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
                    let pairs: usize = c.layers.iter().map(|l| l.sides[0].points.len()).sum();
                    format!(
                        "{} layer(s), {pairs} anchor correspondences, {} x {} grid",
                        c.layers.len(),
                        c.layers[0].sides[0].grid.cols(),
                        c.layers[0].sides[0].grid.rows()
                    )
                }
                PreparedActor::Prop(p) => format!(
                    "{} x {} picture, {} x {} grid",
                    p.picture.width(),
                    p.picture.height(),
                    p.grid.cols(),
                    p.grid.rows()
                ),
            })
            .collect()
    }
}

fn layer_grid(picture: &Pixmap, settings: &PrepareSettings, path: &Path) -> Result<Grid, InputError> {
    Grid::over_alpha(
        picture,
        settings.grid_cells,
        settings.grid_cells,
        Grid::DEFAULT_MARGIN,
    )
    .ok_or_else(|| InputError::file(path, "picture is fully transparent: nothing to draw"))
}

fn prepare_character(
    c: &Character,
    at: Vec2,
    scale: f32,
    settings: &PrepareSettings,
) -> Result<PreparedCharacter, InputError> {
    let labels = match &c.labels {
        Some([la, lb]) => Some(([la.as_path(), lb.as_path()], [load_picture(la)?, load_picture(lb)?])),
        None => None,
    };
    let pair = PosePair {
        paths: [&c.poses[0], &c.poses[1]],
        pictures: [load_picture(&c.poses[0])?, load_picture(&c.poses[1])?],
        labels,
        components: &c.components,
        layers: &c.layers,
        skeleton: c.skeleton.as_ref(),
        mode: c.correspondence,
    };
    Ok(PreparedCharacter {
        at,
        scale,
        layers: pair.prepare(settings)?,
        period: c.period,
        blend: settings.blend,
    })
}

/// The two poses of a character with everything needed to relate them.
struct PosePair<'a> {
    paths: [&'a Path; 2],
    pictures: [Pixmap; 2],
    /// Label image paths and pictures, one per pose.
    labels: Option<([&'a Path; 2], [Pixmap; 2])>,
    /// Component names and label colours; empty means the whole picture is one.
    components: &'a [(String, [u8; 3])],
    /// Layers as lists of component indices (index 0 is "all" without labels).
    layers: &'a [Vec<usize>],
    skeleton: Option<&'a SkeletonSpec>,
    mode: CorrespondenceMode,
}

impl PosePair<'_> {
    fn prepare(&self, settings: &PrepareSettings) -> Result<Vec<PreparedLayer>, InputError> {
        let [pa, pb] = &self.pictures;
        // Pose B stands where pose A stands: bottom centres aligned.
        let origin_b = Vec2::new(
            (pa.width() as f32 - pb.width() as f32) * 0.5,
            pa.height() as f32 - pb.height() as f32,
        )
        .floor();
        let origins = [Vec2::ZERO, origin_b];
        let comps: [Vec<Component>; 2] = [0, 1].map(|p| {
            let labels = self.labels.as_ref().map(|(_, l)| &l[p]);
            shape::extract_components(&self.pictures[p], labels).map_err(|e| {
                e.into_input_error(self.paths[p], self.labels.as_ref().map(|(lp, _)| lp[p]))
            })
        })
        .try_map_all()?;
        // Per scene component: its contour pairs (points on A, points on B, picture coords).
        let n_comp = self.components.len().max(1);
        let mut pairs: Vec<(Vec<Vec2>, Vec<Vec2>)> = Vec::with_capacity(n_comp);
        for ci in 0..n_comp {
            let [ca, cb] = [0, 1].map(|p| self.find_component(&comps[p], ci, p)).try_map_all()?;
            let (a, b) = self.correspond(ci, ca, cb, origin_b, settings)?;
            pairs.push((a, b));
        }
        let mut layers = Vec::with_capacity(self.layers.len());
        for (li, members) in self.layers.iter().enumerate() {
            let names = members
                .iter()
                .map(|&ci| {
                    self.components
                        .get(ci)
                        .map_or("all".to_string(), |(n, _)| n.clone())
                })
                .collect();
            let sides = [0, 1]
                .map(|p| {
                    let texture = self.layer_texture(p, members, li == 0);
                    let grid = layer_grid(&texture, settings, self.paths[p])?;
                    let (mut points, mut disp) = (Vec::new(), Vec::new());
                    for &ci in members {
                        let (a, b) = &pairs[ci];
                        let (mine, theirs) = if p == 0 { (a, b) } else { (b, a) };
                        for (m, t) in mine.iter().zip(theirs) {
                            let here = origins[p] + *m;
                            let there = origins[1 - p] + *t;
                            points.push(*m);
                            disp.push(there - here);
                        }
                    }
                    let weights = BloessWeights::build(&grid, &points, &settings.bloess);
                    Ok(PoseSide {
                        texture,
                        grid,
                        weights,
                        points,
                        disp,
                        origin: origins[p],
                    })
                })
                .try_map_all()?;
            layers.push(PreparedLayer {
                components: names,
                sides,
            });
        }
        Ok(layers)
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
            let path = self.labels.as_ref().map_or(self.paths[p], |(lp, _)| lp[p]);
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
    /// unlabelled pixels go to the back layer so nothing drawn is lost).
    fn layer_texture(&self, p: usize, members: &[usize], back: bool) -> Pixmap {
        let picture = &self.pictures[p];
        let Some((_, labels)) = &self.labels else {
            return picture.clone();
        };
        let labels = &labels[p];
        let colours: Vec<[u8; 3]> = members.iter().map(|&ci| self.components[ci].1).collect();
        let known: Vec<[u8; 3]> = self.components.iter().map(|c| c.1).collect();
        let mut out = picture.clone();
        for (px, lab) in out.data_mut().chunks_exact_mut(4).zip(labels.data().chunks_exact(4)) {
            let keep = if lab[3] >= 128 {
                // Labels are flat opaque colours, so premultiplied equals straight here.
                let c = [lab[0], lab[1], lab[2]];
                colours.contains(&c) || (back && !known.contains(&c))
            } else {
                back
            };
            if !keep {
                px.fill(0);
            }
        }
        out
    }

    /// Anchor correspondences of one component: matched points on A and on B, each in its
    /// own picture's coordinates.
    fn correspond(
        &self,
        ci: usize,
        a: &Component,
        b: &Component,
        origin_b: Vec2,
        settings: &PrepareSettings,
    ) -> Result<(Vec<Vec2>, Vec<Vec2>), InputError> {
        todo_integrate_correspond(self, ci, a, b, origin_b, settings)
    }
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
