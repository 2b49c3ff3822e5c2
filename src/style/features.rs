//! Pose features: each frame becomes the root's height plus every joint's rotation as an
//! exponential map, with the root's heading (yaw) and horizontal position removed, so the
//! features say how the body is posed, not where the performer stands or faces.
//!
//! Frames in ([`Pose`]s), feature rows out; [`FeatureCodec::decode`] turns a feature row back
//! into a pose standing at the origin and facing +z.

use std::f64::consts::TAU;

use nalgebra::{UnitQuaternion, Vector3};

use super::bvh::{Motion, Skeleton};
use super::fk::{Figure, Pose};

/// Encodes poses as feature rows and decodes them back.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct FeatureCodec {
    /// Number of joints (each gives 3 exponential-map values).
    pub joints: usize,
    /// The root height is divided by this length (the rest pose's root height above its
    /// lowest joint: about a leg), so it is unitless like the rotations in radians and does
    /// not swamp the PCA in files measured in centimetres.
    pub height_scale: f64,
}

impl FeatureCodec {
    /// A codec for `skeleton`.
    pub fn new(skeleton: &Skeleton) -> Self {
        let mut figure = Figure::new(skeleton);
        figure.solve(skeleton, &Pose::rest(skeleton));
        let lowest = figure
            .joints
            .iter()
            .chain(figure.tips.iter().map(|(_, p)| p))
            .map(|p| p.y)
            .fold(f64::INFINITY, f64::min);
        let leg = figure.joints[0].y - lowest;
        FeatureCodec {
            joints: skeleton.joints.len(),
            height_scale: if leg.is_finite() && leg > 1e-9 {
                leg
            } else {
                1.0
            },
        }
    }

    /// Length of a feature row: the root height, then 3 values per joint.
    pub fn dims(&self) -> usize {
        1 + 3 * self.joints
    }

    /// Feature rows of every frame, frame-major (`frames * dims`). Exponential maps are kept
    /// continuous across frames: each is the equivalent vector nearest the previous frame's.
    pub fn encode_motion(&self, motion: &Motion) -> Vec<f64> {
        let dims = self.dims();
        let mut rows = vec![0.0; motion.frame_count() * dims];
        let mut pose = Pose::rest(&motion.skeleton);
        let mut previous = vec![0.0; dims];
        for (n, row) in rows.chunks_exact_mut(dims).enumerate() {
            pose.set_frame(&motion.skeleton, motion.frame(n));
            self.encode(&pose, &previous, row);
            previous.copy_from_slice(row);
        }
        rows
    }

    /// One pose's feature row, with exponential maps chosen nearest to those in `previous`.
    pub fn encode(&self, pose: &Pose, previous: &[f64], row: &mut [f64]) {
        let root = remove_heading(&pose.rotations[0]);
        row[0] = pose.translations[0].y / self.height_scale;
        for j in 0..self.joints {
            let q = if j == 0 { root } else { pose.rotations[j] };
            let near = Vector3::new(
                previous[1 + 3 * j],
                previous[2 + 3 * j],
                previous[3 + 3 * j],
            );
            let v = continuous_log(&q, &near);
            row[1 + 3 * j..4 + 3 * j].copy_from_slice(v.as_slice());
        }
    }

    /// Overwrites `pose` with the pose of a feature row: root at `(0, height, 0)`, heading
    /// removed, other joints at their rest offsets. Allocates nothing.
    pub fn decode(&self, skeleton: &Skeleton, row: &[f64], pose: &mut Pose) {
        for j in 0..self.joints {
            let v = Vector3::new(row[1 + 3 * j], row[2 + 3 * j], row[3 + 3 * j]);
            pose.rotations[j] = UnitQuaternion::from_scaled_axis(v);
            pose.translations[j] = skeleton.joints[j].offset;
        }
        pose.translations[0] = Vector3::new(0.0, row[0] * self.height_scale, 0.0);
    }
}

/// The rotation about +y (up) that turns +z toward where `q` faces: the heading.
pub fn heading(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let forward = q * Vector3::z();
    let yaw = if forward.x.hypot(forward.z) > 1e-6 {
        forward.x.atan2(forward.z)
    } else {
        let right = q * Vector3::x();
        (-right.z).atan2(right.x)
    };
    UnitQuaternion::from_axis_angle(&Vector3::y_axis(), yaw)
}

/// `q` with its heading removed by composing with the inverse yaw rotation (no angle
/// unwrapping needed: each frame is handled on its own).
pub fn remove_heading(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    heading(q).inverse() * q
}

/// The exponential map of `q` (axis times angle) among its equivalents `v + 2 pi k axis`
/// nearest to `near`, so a joint turning through pi does not flip its vector.
pub fn continuous_log(q: &UnitQuaternion<f64>, near: &Vector3<f64>) -> Vector3<f64> {
    let v = q.scaled_axis();
    let angle = v.norm();
    let axis = if angle > 1e-12 {
        v / angle
    } else if near.norm() > 1e-12 {
        near.normalize()
    } else {
        return v;
    };
    (-2..=2)
        .map(|k| v + axis * (TAU * f64::from(k)))
        .min_by(|a, b| {
            (a - near)
                .norm_squared()
                .total_cmp(&(b - near).norm_squared())
        })
        .unwrap_or(v)
}

/// Joint positions of `pose` relative to the root, with the root's heading removed: the
/// space in which poses are compared (error, plausibility, smoothness). Writes `out`.
pub fn canonical_positions(
    skeleton: &Skeleton,
    pose: &Pose,
    figure: &mut Figure,
    out: &mut [Vector3<f64>],
) {
    figure.solve(skeleton, pose);
    let unturn = heading(&pose.rotations[0]).inverse();
    let root = figure.joints[0];
    for (o, p) in out.iter_mut().zip(&figure.joints) {
        *o = unturn * (p - root);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn continuous_log_picks_the_equivalent_nearest_the_previous_vector() {
        let axis = Vector3::new(0.0, 0.6, 0.8);
        // Angle just past pi: the principal log flips to the opposite axis.
        let q = UnitQuaternion::from_scaled_axis(axis * 3.3);
        let previous = axis * 3.1;
        let v = continuous_log(&q, &previous);
        assert!((v - axis * 3.3).norm() < 1e-9, "{v:?}");
        assert!((UnitQuaternion::from_scaled_axis(v).angle_to(&q)) < 1e-9);
    }

    #[test]
    fn removing_heading_leaves_no_yaw_but_keeps_tilt() {
        let tilt = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.3);
        let yaw = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 2.5);
        let q = yaw * tilt;
        let r = remove_heading(&q);
        assert!(r.angle_to(&tilt) < 1e-9, "{r:?}");
        assert!(heading(&r).angle() < 1e-9);
    }
}
