//! Stage `keymotion`: ten in-between contours per component from a fitted displacement
//! field (paper A, 4.2; DESIGN 4.3).
//!
//! In: a component's contour points (one closed polyline per piece) and its
//! [`DisplacementField`]. Out: [`KeyMotions`], the contours at phases `s = i / 11`,
//! `i = 1..=10`, each a [`ClosedSpline`] through the moved points. Two ways to move a point:
//!
//! - [`Interpolation::Linear`]: `u + s f(u)`, straight lines. Shrinks a limb that rotates.
//! - [`Interpolation::Rigid`]: a similarity interpolated along its angle and log-scale, plus
//!   `s` times the residual field. Keeps rotating parts their length. The similarity is the
//!   component's bone's (forward kinematics of the skeleton, [`bones`]) when the component
//!   hangs on a bone, else the component's global least-squares similarity. On a bone, the
//!   residual is corrected to vanish at the bone's two joints, so components that share a
//!   joint stay stitched at it in every key-motion.
//!
//! [`fit::fit_components`] runs regression and key-motions for every component of a
//! character (in parallel); [`file`] is the versioned model file that stores the result.

pub mod bones;
pub mod file;
pub mod fit;
mod spline;

use glam::Vec2;
use nalgebra::{Point2, Rotation2, Vector2};

pub use bones::{BoneTransform, SkeletonMotion};
pub use spline::ClosedSpline;

use crate::regress::{DisplacementField, RegressError};

/// Number of key-motions between two poses (paper A: ten).
pub const KEY_MOTIONS: usize = 10;

/// The phase of key-motion `i` in `1..=KEY_MOTIONS`: `i / 11`.
pub fn key_phase(i: usize) -> f64 {
    i as f64 / (KEY_MOTIONS + 1) as f64
}

/// How a contour point travels from pose A (s = 0) to pose B (s = 1).
///
/// The default is [`Linear`](Interpolation::Linear): on the five real walk cycles
/// (`tests/keymotion_eval.rs`, silhouette IoU of phase 0.5 against the real middle frame)
/// the two modes tie to the third decimal and linear is ahead by about 1e-4 on four of five.
/// A walking body's global similarity is close to the identity; rigid earns its keep per
/// bone, which needs the skeleton.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Interpolation {
    /// `u + s f(u)`.
    #[default]
    Linear,
    /// Interpolated global similarity plus `s` times the residual displacement.
    Rigid,
}

/// A least-squares similarity `v = c_to + scale R(angle) (u - c_from)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity {
    /// Centroid of the source points.
    pub from_centre: Point2<f64>,
    /// Centroid of the target points.
    pub to_centre: Point2<f64>,
    /// Rotation angle, radians, in `(-pi, pi]`.
    pub angle: f64,
    /// Uniform scale factor (> 0).
    pub scale: f64,
}

impl Similarity {
    /// The similarity minimising `sum |to_i - T(from_i)|^2`, or `None` when the source
    /// points coincide (no rotation or scale is determined).
    pub fn fit(from: &[Point2<f64>], to: &[Point2<f64>]) -> Option<Self> {
        let count = from.len().min(to.len());
        if count == 0 {
            return None;
        }
        let centroid = |points: &[Point2<f64>]| {
            Point2::from(
                points[..count]
                    .iter()
                    .fold(Vector2::zeros(), |s, p| s + p.coords)
                    / count as f64,
            )
        };
        let (cf, ct) = (centroid(from), centroid(to));
        let (mut dot, mut cross, mut norm) = (0.0, 0.0, 0.0);
        for (u, v) in from.iter().zip(to) {
            let du = u - cf;
            let dv = v - ct;
            dot += du.dot(&dv);
            cross += du.x * dv.y - du.y * dv.x;
            norm += du.norm_squared();
        }
        let magnitude = dot.hypot(cross);
        if norm <= 0.0 || magnitude <= 0.0 {
            return None;
        }
        Some(Similarity {
            from_centre: cf,
            to_centre: ct,
            angle: cross.atan2(dot),
            scale: magnitude / norm,
        })
    }

    /// Where `u` is at phase `s`: the fraction `s` of the translation, the rotation angle and
    /// the log-scale (`s = 1` is the full similarity, `s = 0` the identity).
    pub fn at(&self, s: f64, u: &Point2<f64>) -> Point2<f64> {
        let centre = self.from_centre + (self.to_centre - self.from_centre) * s;
        centre + Rotation2::new(self.angle * s) * (u - self.from_centre) * self.scale.powf(s)
    }
}

/// A skeleton and the bone a component hangs on.
#[derive(Debug, Clone, PartialEq)]
pub struct AttachedBone {
    /// The character's skeleton in actor coordinates.
    pub skeleton: SkeletonMotion,
    /// Index of the component's bone in it.
    pub bone: usize,
}

/// The similarity part of a rigid motion.
#[derive(Debug, Clone)]
enum RigidPart {
    /// The component's own least-squares similarity.
    Global(Similarity),
    /// The component's bone, moved by forward kinematics.
    Bone(AttachedBone),
}

/// A component's contour points with their displacements, ready to be moved to any phase.
#[derive(Debug, Clone)]
pub struct ContourMotion {
    pieces: Vec<Vec<Point2<f64>>>,
    /// Linear: the full displacement of each point. Rigid: what the similarity at `s = 1`
    /// leaves of it (the residual), added `s` times.
    offsets: Vec<Vec<Vector2<f64>>>,
    rigid: Option<RigidPart>,
}

/// Width of the stitching correction about a joint, as a fraction of the bone's length.
const STITCH_WIDTH: f64 = 0.25;

impl ContourMotion {
    /// Points per piece and their displacement to pose B (same shapes). With
    /// [`Interpolation::Rigid`] the similarity is fitted over all pieces together (the
    /// component moves as one); if it is undetermined the motion is linear.
    pub fn new(
        pieces: Vec<Vec<Point2<f64>>>,
        displacements: Vec<Vec<Vector2<f64>>>,
        mode: Interpolation,
    ) -> Result<Self, RegressError> {
        check_shapes(&pieces, &displacements)?;
        let similarity = match mode {
            Interpolation::Linear => None,
            Interpolation::Rigid => {
                let from: Vec<Point2<f64>> = pieces.iter().flatten().copied().collect();
                let to: Vec<Point2<f64>> = pieces
                    .iter()
                    .flatten()
                    .zip(displacements.iter().flatten())
                    .map(|(u, d)| u + d)
                    .collect();
                Similarity::fit(&from, &to)
            }
        };
        let rigid = similarity.map(RigidPart::Global);
        let offsets = match &rigid {
            None => displacements,
            Some(part) => residuals(&pieces, &displacements, |u| part.at(1.0, u)),
        };
        Ok(ContourMotion {
            pieces,
            offsets,
            rigid,
        })
    }

    /// A rigid motion that follows `bone` (interpolated by forward kinematics), plus `s`
    /// times the residual displacement. `joint_displacements` are the field's displacements
    /// at the bone's two joints (pose A): the residual is corrected by a Gaussian bump about
    /// each joint so that it is zero there, and each joint moves exactly with the skeleton.
    pub fn on_bone(
        pieces: Vec<Vec<Point2<f64>>>,
        displacements: Vec<Vec<Vector2<f64>>>,
        bone: AttachedBone,
        joint_displacements: [Vector2<f64>; 2],
    ) -> Result<Self, RegressError> {
        check_shapes(&pieces, &displacements)?;
        if bone.bone >= bone.skeleton.bone_count() {
            return Err(RegressError::Shape(format!(
                "bone {} of a skeleton with {} bones",
                bone.bone,
                bone.skeleton.bone_count()
            )));
        }
        let end = bone.skeleton.bone_at(bone.bone, 1.0);
        let joints = bone.skeleton.bone_joints_a(bone.bone);
        let at_joint = [0, 1].map(|k| joints[k] + joint_displacements[k] - end.apply(&joints[k]));
        let width = STITCH_WIDTH * (joints[1] - joints[0]).norm();
        let bump = |u: &Point2<f64>, k: usize| {
            (-(u - joints[k]).norm_squared() / (2.0 * width * width)).exp()
        };
        // Bump weights c_k with sum_k c_k bump(J_l, k) = residual(J_l) for both joints.
        let cross = bump(&joints[0], 1);
        let det = 1.0 - cross * cross;
        let weights = [
            (at_joint[0] - at_joint[1] * cross) / det,
            (at_joint[1] - at_joint[0] * cross) / det,
        ];
        let raw = residuals(&pieces, &displacements, |u| end.apply(u));
        let offsets = pieces
            .iter()
            .zip(raw)
            .map(|(points, res)| {
                points
                    .iter()
                    .zip(res)
                    .map(|(u, r)| r - weights[0] * bump(u, 0) - weights[1] * bump(u, 1))
                    .collect()
            })
            .collect();
        Ok(ContourMotion {
            pieces,
            offsets,
            rigid: Some(RigidPart::Bone(bone)),
        })
    }

    /// The fitted global similarity, when the motion is rigid without a bone.
    pub fn similarity(&self) -> Option<&Similarity> {
        match &self.rigid {
            Some(RigidPart::Global(t)) => Some(t),
            _ => None,
        }
    }

    /// Every piece's points at phase `s`.
    pub fn at(&self, s: f64) -> Vec<Vec<Point2<f64>>> {
        let bone = match &self.rigid {
            Some(RigidPart::Bone(b)) => Some(b.skeleton.bone_at(b.bone, s)),
            _ => None,
        };
        self.pieces
            .iter()
            .zip(&self.offsets)
            .map(|(points, offsets)| {
                points
                    .iter()
                    .zip(offsets)
                    .map(|(u, d)| {
                        let moved = match (&self.rigid, &bone) {
                            (None, _) => *u,
                            (_, Some(t)) => t.apply(u),
                            (Some(part), None) => part.at(s, u),
                        };
                        moved + d * s
                    })
                    .collect()
            })
            .collect()
    }
}

impl RigidPart {
    fn at(&self, s: f64, u: &Point2<f64>) -> Point2<f64> {
        match self {
            RigidPart::Global(t) => t.at(s, u),
            RigidPart::Bone(b) => b.skeleton.bone_at(b.bone, s).apply(u),
        }
    }
}

fn check_shapes(
    pieces: &[Vec<Point2<f64>>],
    displacements: &[Vec<Vector2<f64>>],
) -> Result<(), RegressError> {
    if pieces.len() != displacements.len()
        || pieces
            .iter()
            .zip(displacements)
            .any(|(p, d)| p.len() != d.len())
    {
        return Err(RegressError::Shape(
            "contour pieces and displacements differ in shape".into(),
        ));
    }
    Ok(())
}

/// `(u + d) - rigid(u)` for every point.
fn residuals(
    pieces: &[Vec<Point2<f64>>],
    displacements: &[Vec<Vector2<f64>>],
    rigid: impl Fn(&Point2<f64>) -> Point2<f64>,
) -> Vec<Vec<Vector2<f64>>> {
    pieces
        .iter()
        .zip(displacements)
        .map(|(points, ds)| {
            points
                .iter()
                .zip(ds)
                .map(|(u, d)| (u + d) - rigid(u))
                .collect()
        })
        .collect()
}

/// The ten in-between contours of one component.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct KeyMotions {
    /// How the points were moved.
    pub mode: Interpolation,
    /// Phase of each key-motion (`i / 11`).
    pub phases: Vec<f64>,
    /// `contours[i][piece]`: key-motion `i`'s closed spline for each piece.
    pub contours: Vec<Vec<ClosedSpline>>,
    /// Where the key-motions lead: each piece moved by the whole field (`s = 1`), the smooth
    /// stand-in for pose B's contour.
    pub end: Vec<ClosedSpline>,
}

/// Key-motions of a component whose contour pieces (pose A) are `pieces`, moved by the
/// posterior-mean displacement of `field`. In rigid mode a component with a `bone` follows
/// it (per-bone rotation); without one it follows its global similarity.
pub fn key_motions(
    pieces: &[Vec<Vec2>],
    field: &DisplacementField,
    mode: Interpolation,
    bone: Option<&AttachedBone>,
) -> Result<KeyMotions, RegressError> {
    let points: Vec<Vec<Point2<f64>>> = pieces
        .iter()
        .map(|piece| {
            piece
                .iter()
                .map(|p| Point2::new(p.x as f64, p.y as f64))
                .collect()
        })
        .collect();
    let displacements = points
        .iter()
        .map(|piece| field.mean(piece))
        .collect::<Result<Vec<_>, _>>()?;
    let motion = match (mode, bone) {
        (Interpolation::Rigid, Some(bone)) => {
            let joints = bone.skeleton.bone_joints_a(bone.bone);
            let at_joints = field.mean(&joints)?;
            ContourMotion::on_bone(
                points,
                displacements,
                bone.clone(),
                [at_joints[0], at_joints[1]],
            )?
        }
        _ => ContourMotion::new(points, displacements, mode)?,
    };
    let splines = |s: f64| -> Vec<ClosedSpline> {
        motion
            .at(s)
            .iter()
            .map(|piece| {
                let moved: Vec<Vec2> = piece
                    .iter()
                    .map(|p| Vec2::new(p.x as f32, p.y as f32))
                    .collect();
                ClosedSpline::new(&moved)
            })
            .collect()
    };
    let phases: Vec<f64> = (1..=KEY_MOTIONS).map(key_phase).collect();
    let contours = phases.iter().map(|&s| splines(s)).collect();
    Ok(KeyMotions {
        mode,
        phases,
        contours,
        end: splines(1.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(n: usize, centre: Point2<f64>, r: f64) -> Vec<Point2<f64>> {
        (0..n)
            .map(|i| {
                let t = i as f64 / n as f64 * std::f64::consts::TAU;
                centre + Vector2::new(r * t.cos(), r * t.sin())
            })
            .collect()
    }

    #[test]
    fn similarity_fit_recovers_a_known_similarity() {
        let from = ring(20, Point2::new(5.0, 7.0), 10.0);
        let truth = Similarity {
            from_centre: Point2::new(5.0, 7.0),
            to_centre: Point2::new(-3.0, 2.0),
            angle: 0.8,
            scale: 1.3,
        };
        let to: Vec<Point2<f64>> = from.iter().map(|u| truth.at(1.0, u)).collect();
        let fitted = Similarity::fit(&from, &to).unwrap();
        assert!((fitted.angle - 0.8).abs() < 1e-12);
        assert!((fitted.scale - 1.3).abs() < 1e-12);
        assert!((fitted.to_centre - truth.to_centre).norm() < 1e-12);
    }

    #[test]
    fn rigid_keeps_a_rotating_limb_its_length_where_linear_shrinks_it() {
        // A thin limb from the origin, turned a quarter turn about its root.
        let limb: Vec<Point2<f64>> = (0..=10).map(|i| Point2::new(i as f64 * 5.0, 0.0)).collect();
        let turn = Rotation2::new(std::f64::consts::FRAC_PI_2);
        let displacement: Vec<Vector2<f64>> =
            limb.iter().map(|u| turn * u.coords - u.coords).collect();
        let length = |points: &[Point2<f64>]| (points[10] - points[0]).norm();
        let linear = ContourMotion::new(
            vec![limb.clone()],
            vec![displacement.clone()],
            Interpolation::Linear,
        )
        .unwrap()
        .at(0.5);
        let rigid =
            ContourMotion::new(vec![limb.clone()], vec![displacement], Interpolation::Rigid)
                .unwrap()
                .at(0.5);
        assert!((length(&linear[0]) - 50.0 * 0.5f64.sqrt()).abs() < 1e-9);
        assert!((length(&rigid[0]) - 50.0).abs() < 1e-9);
    }

    #[test]
    fn both_modes_start_at_pose_a_and_end_at_pose_b() {
        let points = ring(12, Point2::new(30.0, 40.0), 8.0);
        let displacement: Vec<Vector2<f64>> = points
            .iter()
            .map(|u| {
                Vector2::new(0.1 * u.y, -0.05 * u.x + 2.0) + Vector2::new((u.x * 0.3).sin(), 0.0)
            })
            .collect();
        for mode in [Interpolation::Linear, Interpolation::Rigid] {
            let motion =
                ContourMotion::new(vec![points.clone()], vec![displacement.clone()], mode).unwrap();
            for (i, u) in points.iter().enumerate() {
                assert!((motion.at(0.0)[0][i] - u).norm() < 1e-9);
                assert!((motion.at(1.0)[0][i] - (u + displacement[i])).norm() < 1e-9);
            }
        }
    }

    #[test]
    fn phases_are_eleventh_parts() {
        assert_eq!(key_phase(1), 1.0 / 11.0);
        assert_eq!(key_phase(KEY_MOTIONS), 10.0 / 11.0);
    }
}
