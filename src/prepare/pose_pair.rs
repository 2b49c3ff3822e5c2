//! One pair of consecutive key poses (a two-pose character, or one step of a longer
//! sequence) to layers ready to warp: the pictures cut into components (label images,
//! parts [`crate::parts`] finds, or the bones of a rig [`crate::rig`] reads), anchor
//! correspondences found between the two poses ([`crate::correspond`]) and smoothed along
//! each contour, and each layer's warp grid and BLOESS weights on both sides.

use std::path::Path;

use glam::Vec2;

use crate::correspond::{self, AlignOptions, BoneSpec, Joint, Skeleton2d};
use crate::error::InputError;
use crate::keymotion::{AttachedBone, SkeletonMotion};
use crate::parts::{FoundParts, find_parts};
use crate::raster::{Pixmap, neighbours4};
use crate::render::{ComponentPairs, PointPaths, PoseSide, PreparedLayer};
use crate::reuse::Key;
use crate::rig::{FoundRig, find_rig};
use crate::scene::{CorrespondenceMode, SkeletonSpec};
use crate::shape::{self, AnchorSpacing, Component};
use crate::warp::{BloessWeights, Grid};

use super::PrepareSettings;

/// The warp grid over `picture`'s opaque area (`path` names it when there is none).
pub(super) fn layer_grid(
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
pub(super) struct PosePair<'a> {
    pub(super) paths: [&'a Path; 2],
    pub(super) pictures: [Pixmap; 2],
    /// Where pose B's picture sits on pose A's (see [`PosePair::origin_b`]).
    pub(super) origin_b: Vec2,
    /// Label image paths and pictures, one per pose.
    pub(super) labels: Option<([&'a Path; 2], [Pixmap; 2])>,
    /// Component names and label colours; empty means the whole picture is one.
    pub(super) components: &'a [(String, [u8; 3])],
    /// Layers as lists of component indices (index 0 is "all" without labels).
    pub(super) layers: &'a [Vec<usize>],
    pub(super) skeleton: Option<&'a SkeletonSpec>,
    pub(super) mode: CorrespondenceMode,
    /// Pixels each layer's texture reaches beyond its own label into its neighbours', so
    /// parts that meet leave no seam between their antialiased edges (0: labels exactly).
    pub(super) overlap: u32,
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
    pub(super) fn key(&self, settings: &PrepareSettings) -> Key {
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
    pub(super) fn prepare_with_parts(
        &self,
        settings: &PrepareSettings,
    ) -> Result<PreparedPair, InputError> {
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
fn layer_points(components: &[ComponentPairs], members: &[usize]) -> (Vec<Vec2>, Vec<Vec2>) {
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
