//! Pictures without alpha in a scene: the actors' automatic mattes and the clean plate
//! behind them, built once at prepare time (the scene file's `matte` key).
//!
//! In: a validated [`Scene`]. Out: [`MattedPictures`], each matted actor's cut-out (one per
//! pose), a skeleton aligned to a character's mattes when the scene asks for one, and the
//! background picture with every moving actor that was cut from it inpainted away. The
//! renderer then treats cut-outs like any picture with alpha.

use std::path::Path;

use glam::Vec2;

use super::components::{Components, NO_COMPONENT};
use super::inpaint::{clean_plate, dilate};
use super::skeleton::{FittedSkeleton, align};
use super::{ColorImage, Matte, MatteParams, Rect, extract_matte};
use crate::error::InputError;
use crate::raster::{Pixmap, load_picture};
use crate::reuse::{Key, Reuse};
use crate::scene::{ActorKind, MatteSpec, Scene, SkeletonSpec, SkeletonTemplate};

/// Pixels the clean plate's hole grows beyond a cut-out's footprint, so the soft edge's
/// halo and resampling at the layer's edge never show the subject's ghost.
const PLATE_MARGIN: usize = 3;
/// Neighbourhood radius of the inpainting (pixels).
const INPAINT_RADIUS: usize = 5;

/// One matted actor: its cut-out per pose and, for a character, an aligned skeleton.
#[derive(Clone, Debug)]
struct MattedActor {
    poses: Vec<Pixmap>,
    skeleton: Option<SkeletonSpec>,
}

/// Every matted actor of a scene, by actor index.
#[derive(Clone, Debug, Default)]
pub struct MattedPictures {
    actors: Vec<Option<MattedActor>>,
}

impl MattedPictures {
    /// Mattes the pictures of every actor with a `matte` key (a few seconds for a large
    /// painting). Fails with the scene file and key when a rectangle leaves the picture, a
    /// matte finds nothing, or a component number does not exist.
    pub fn build(scene: &Scene) -> Result<Self, InputError> {
        MattedPictures::build_reusing(scene, &mut Reuse::off())
    }

    /// [`MattedPictures::build`], taking each actor's cut-outs from `reuse` when its
    /// pictures' pixels and its `matte` table are those of an earlier preparation.
    pub fn build_reusing(scene: &Scene, reuse: &mut Reuse) -> Result<Self, InputError> {
        let mut actors = Vec::with_capacity(scene.actors.len());
        for (i, actor) in scene.actors.iter().enumerate() {
            let key = format!("actor[{i}].matte");
            let matted = match &actor.kind {
                ActorKind::Prop(p) => match &p.matte {
                    None => None,
                    Some(spec) => {
                        let picture = load_picture(&p.picture)?;
                        let stage = matte_key(std::slice::from_ref(&picture), spec);
                        Some(reuse.get_or_try(stage, || {
                            Ok::<_, InputError>(MattedActor {
                                poses: vec![
                                    matte_picture(&p.picture, picture, spec, &scene.path, &key)?.0,
                                ],
                                skeleton: None,
                            })
                        })?)
                    }
                },
                ActorKind::Character(c) => match &c.matte {
                    None => None,
                    Some(spec) => {
                        let pictures = c
                            .poses
                            .iter()
                            .map(|pose| load_picture(pose))
                            .collect::<Result<Vec<_>, _>>()?;
                        let stage = matte_key(&pictures, spec);
                        Some(reuse.get_or_try(stage, || {
                            matte_character(scene, c, pictures, spec, &key)
                        })?)
                    }
                },
            };
            actors.push(matted);
        }
        Ok(MattedPictures { actors })
    }

    /// Actor `actor`'s cut-out of pose `pose` (0 for a prop), when it was matted.
    pub fn picture(&self, actor: usize, pose: usize) -> Option<&Pixmap> {
        self.actors.get(actor)?.as_ref()?.poses.get(pose)
    }

    /// The skeleton aligned to character `actor`'s mattes, when the scene asked for one.
    pub fn skeleton(&self, actor: usize) -> Option<&SkeletonSpec> {
        self.actors.get(actor)?.as_ref()?.skeleton.as_ref()
    }

    /// The background picture `picture` (read from `path`) with every moving actor that was
    /// cut from the same file inpainted away, as the scene places them (the background
    /// fills the canvas; an actor sits at `at` with `scale`). Unchanged when none was.
    pub fn clean_plate(&self, scene: &Scene, path: &Path, picture: Pixmap) -> Pixmap {
        self.clean_plate_reusing(scene, path, picture, &mut Reuse::off())
    }

    /// [`MattedPictures::clean_plate`], taken from `reuse` when the picture's pixels and the
    /// hole the cut-outs leave in it are those of an earlier preparation.
    pub fn clean_plate_reusing(
        &self,
        scene: &Scene,
        path: &Path,
        picture: Pixmap,
        reuse: &mut Reuse,
    ) -> Pixmap {
        let (w, h) = (picture.width() as usize, picture.height() as usize);
        let mut hole = vec![false; w * h];
        let mut any = false;
        for (i, actor) in scene.actors.iter().enumerate() {
            let moves = match &actor.kind {
                ActorKind::Prop(p) => p.picture == path && p.sway.is_some(),
                ActorKind::Character(c) => c.poses.iter().any(|p| p == path),
            };
            let Some(matted) = self.actors[i].as_ref().filter(|_| moves) else {
                continue;
            };
            // Canvas pixels per background pixel, then into the actor's picture.
            let sx = scene.size[0] as f32 / w as f32;
            let sy = scene.size[1] as f32 / h as f32;
            for cut in &matted.poses {
                let (cw, ch) = (cut.width() as i64, cut.height() as i64);
                for y in 0..h {
                    for x in 0..w {
                        let canvas = Vec2::new((x as f32 + 0.5) * sx, (y as f32 + 0.5) * sy);
                        let p = ((canvas - actor.at) / actor.scale).floor();
                        let (px, py) = (p.x as i64, p.y as i64);
                        if px >= 0
                            && py >= 0
                            && px < cw
                            && py < ch
                            && cut.alpha(px as u32, py as u32) > 0
                        {
                            hole[y * w + x] = true;
                            any = true;
                        }
                    }
                }
            }
        }
        if !any {
            return picture;
        }
        let mut key = Key::new("clean plate");
        key.picture(&picture);
        key.bytes(&hole.iter().map(|&h| h as u8).collect::<Vec<u8>>());
        let plate: Result<Pixmap, std::convert::Infallible> = reuse.get_or_try(key, || {
            let img = ColorImage::from_pixmap(&picture);
            Ok(clean_plate(&img, &hole, PLATE_MARGIN, INPAINT_RADIUS).to_pixmap())
        });
        plate.unwrap_or_else(|never| match never {})
    }
}

/// What a matte reads: the pictures' pixels and the scene's `matte` table (the matte's own
/// parameters are the program's).
fn matte_key(pictures: &[Pixmap], spec: &MatteSpec) -> Key {
    let mut key = Key::new("matte");
    for picture in pictures {
        key.picture(picture);
    }
    key.debug(spec);
    key
}

/// Character `c`'s poses (`pictures`, read from its pose files) cut out by `spec`, with
/// the skeleton the spec asks for aligned to the mattes (the loader allows a skeleton
/// template on two poses only).
fn matte_character(
    scene: &Scene,
    c: &crate::scene::Character,
    pictures: Vec<Pixmap>,
    spec: &MatteSpec,
    key: &str,
) -> Result<MattedActor, InputError> {
    let mut cuts = Vec::with_capacity(pictures.len());
    let mut mattes = Vec::with_capacity(pictures.len());
    for (pose, picture) in c.poses.iter().zip(pictures) {
        let (cut, matte) = matte_picture(pose, picture, spec, &scene.path, key)?;
        cuts.push(cut);
        mattes.push(matte);
    }
    let skeleton = spec.skeleton.filter(|_| mattes.len() == 2).and_then(|t| {
        let s = aligned_skeleton(t, [&mattes[0], &mattes[1]]);
        if s.is_none() {
            tracing::warn!(
                "{}: key `{key}.skeleton`: the {} template did not fit both \
                 mattes (two joints met); correspondences are automatic",
                scene.path.display(),
                t.name()
            );
        }
        s
    });
    Ok(MattedActor {
        poses: cuts,
        skeleton,
    })
}

/// Cuts the subject of `picture` (read from `path`) out by the automatic matte `spec` (its
/// own alpha, if any, is ignored). Returns the cut-out and the matte; errors name `scene`
/// and `key`.
fn matte_picture(
    path: &Path,
    picture: Pixmap,
    spec: &MatteSpec,
    scene: &Path,
    key: &str,
) -> Result<(Pixmap, Matte), InputError> {
    let img = ColorImage::from_pixmap(&picture);
    let (w, h) = (img.width(), img.height());
    let rect = match spec.rect {
        None => Rect::inside_border(w, h),
        Some([x, y, rw, rh]) => {
            if x as usize + rw as usize > w || y as usize + rh as usize > h {
                return Err(InputError::key(
                    scene,
                    format!("{key}.rect"),
                    format!(
                        "rectangle {x},{y},{rw},{rh} reaches outside {} ({w} x {h})",
                        path.display()
                    ),
                ));
            }
            Rect { x, y, w: rw, h: rh }
        }
    };
    let outcome = extract_matte(&img, rect, &MatteParams::default(), &mut |t| {
        tracing::debug!(
            "matte of {}: {} {:.3} s {}",
            path.display(),
            t.stage,
            t.seconds,
            t.note
        );
    })
    .map_err(|e| {
        let what = match e {
            InputError::Value { what, .. } => what,
            other => other.to_string(),
        };
        InputError::key(scene, key, format!("{}: {what}", path.display()))
    })?;
    let mut matte = outcome.matte;
    if !spec.components.is_empty() {
        let partition = outcome
            .partition
            .as_ref()
            .expect("the default method runs the level set");
        let comps = Components::of_subject(partition, &matte);
        let n = comps.parts().len() as u32;
        if let Some(bad) = spec.components.iter().find(|&&c| c >= n) {
            return Err(InputError::key(
                scene,
                format!("{key}.components"),
                format!(
                    "{} has {n} components (0..={}), no component {bad}; \
                     `inbetween matte --components` lists them",
                    path.display(),
                    n.saturating_sub(1)
                ),
            ));
        }
        matte = keep_components(&matte, &comps, &spec.components);
    }
    Ok((matte.cut_out(&img), matte))
}

/// The matte restricted to the components `keep`, with the soft edge around them (edge
/// pixels belong to no component, so they follow the kept components within a few pixels).
fn keep_components(matte: &Matte, comps: &Components, keep: &[u32]) -> Matte {
    let (w, h) = (matte.width(), matte.height());
    let kept: Vec<bool> = comps.labels().iter().map(|l| keep.contains(l)).collect();
    let near = dilate(&kept, w, h, 3);
    let alpha = matte
        .alpha()
        .iter()
        .zip(comps.labels())
        .zip(kept.iter().zip(&near))
        .map(|((&a, &l), (&k, &n))| if k || (n && l == NO_COMPONENT) { a } else { 0 })
        .collect();
    Matte::new(w, h, alpha).expect("same size")
}

/// `template` aligned to both poses' mattes, as a scene skeleton (joints by name, bones
/// between them). `None` when a matte is empty or a bone comes out of zero length.
fn aligned_skeleton(template: SkeletonTemplate, mattes: [&Matte; 2]) -> Option<SkeletonSpec> {
    let fitted: Vec<FittedSkeleton> = mattes
        .iter()
        .map(|m| align(template, &m.mask(128), m.width(), m.height()))
        .collect::<Option<_>>()?;
    let [a, b] = [&fitted[0], &fitted[1]];
    let mut joints: Vec<(String, [Vec2; 2])> = a
        .joints
        .iter()
        .map(|j| Some((j.name.clone(), [Vec2::from(j.at), b.joint(&j.name)?])))
        .collect::<Option<_>>()?;
    joints.sort_by(|x, y| x.0.cmp(&y.0));
    let index = |name: &str| joints.iter().position(|(n, _)| n == name);
    let mut bones = Vec::with_capacity(a.bones.len());
    for bone in &a.bones {
        let (i, j) = (index(&bone.from)?, index(&bone.to)?);
        if (0..2).any(|p| joints[i].1[p].distance(joints[j].1[p]) < 1e-3) {
            return None;
        }
        bones.push([i, j]);
    }
    Some(SkeletonSpec {
        joints,
        bones,
        attach: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kept_components_keep_their_soft_edge_and_drop_the_rest() {
        // Two components side by side with a soft column at the outer edge of each.
        let (w, h) = (12, 4);
        let labels: Vec<u32> = (0..w * h)
            .map(|i| match i % w {
                1..=4 => 0,
                7..=10 => 1,
                _ => NO_COMPONENT,
            })
            .collect();
        let alpha: Vec<u8> = (0..w * h)
            .map(|i| match i % w {
                0 | 11 => 90,
                1..=4 | 7..=10 => 255,
                _ => 0,
            })
            .collect();
        let matte = Matte::new(w, h, alpha).unwrap();
        let comps = Components::from_labels(w, h, labels);
        let kept = keep_components(&matte, &comps, &[1]);
        let row = &kept.alpha()[w..2 * w];
        assert_eq!(&row[..5], &[0, 0, 0, 0, 0]);
        assert_eq!(&row[7..], &[255, 255, 255, 255, 90]);
    }

    #[test]
    fn a_skeleton_aligned_to_two_mattes_names_the_same_joints() {
        // A plus-shaped figure in both poses, the second shifted right.
        let (w, h) = (60, 80);
        let figure = |dx: usize| {
            let alpha = (0..w * h)
                .map(|i| {
                    let (x, y) = (i % w, i / w);
                    let body = (25 + dx..35 + dx).contains(&x) && (5..75).contains(&y);
                    let arms = (10 + dx..50).contains(&x) && (20..28).contains(&y);
                    if body || arms { 255 } else { 0 }
                })
                .collect();
            Matte::new(w, h, alpha).unwrap()
        };
        let (a, b) = (figure(0), figure(4));
        let s = aligned_skeleton(SkeletonTemplate::Stem, [&a, &b]).expect("a stem fits");
        assert!(s.joints.windows(2).all(|p| p[0].0 < p[1].0), "sorted");
        assert!(!s.bones.is_empty());
        for (name, [ja, jb]) in &s.joints {
            assert!(
                a.alpha()[ja.y as usize * w + ja.x as usize] > 0,
                "{name} on A"
            );
            assert!(jb.x > ja.x - 1.0, "{name} follows the shift");
        }
    }
}
