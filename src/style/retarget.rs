//! Takes of other performers: a motion whose skeleton has the model's joint names and
//! hierarchy but other bone lengths is played on the model's own skeleton.
//!
//! In: a parsed [`Motion`] and the skeleton a style model was fitted on. Out: the same
//! motion with the model's offsets, its translations scaled by the ratio of the two legs, so
//! that style values (lengths in file units) and joint positions are measured on one body;
//! or a [`SkeletonMismatch`] saying which joint differs and how.

use super::bvh::{Motion, Skeleton};
use super::features::FeatureCodec;

/// Why a take's skeleton cannot be played on a model's.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SkeletonMismatch {
    /// The two skeletons have different numbers of joints.
    #[error(
        "its skeleton has {take} joints, the model's {model}{}",
        first_difference.as_ref().map_or(String::new(), |d| format!("; first difference: {d}"))
    )]
    JointCount {
        /// Joints of the take.
        take: usize,
        /// Joints of the model.
        model: usize,
        /// The first joint (in file order) whose name differs, if any.
        first_difference: Option<String>,
    },
    /// A joint has another name than the model's joint at the same place in the tree.
    #[error("joint {index} is `{take}` in this file but `{model}` in the model")]
    Renamed {
        /// Position of the joint in file order.
        index: usize,
        /// Its name in the take.
        take: String,
        /// The name the model expects.
        model: String,
    },
    /// A joint hangs under another parent than in the model.
    #[error("joint `{joint}` hangs under `{take}` in this file but under `{model}` in the model")]
    Reparented {
        /// The joint's name.
        joint: String,
        /// Its parent in the take (`none` for a root).
        take: String,
        /// Its parent in the model.
        model: String,
    },
}

fn parent_name(sk: &Skeleton, parent: Option<usize>) -> String {
    parent.map_or_else(|| "none".into(), |p| sk.joints[p].name.clone())
}

/// Checks that `take` has `model`'s joint names (in file order) and hierarchy.
pub fn check(take: &Skeleton, model: &Skeleton) -> Result<(), SkeletonMismatch> {
    let renamed = take
        .joints
        .iter()
        .zip(&model.joints)
        .enumerate()
        .find(|(_, (t, m))| t.name != m.name);
    if take.joints.len() != model.joints.len() {
        return Err(SkeletonMismatch::JointCount {
            take: take.joints.len(),
            model: model.joints.len(),
            first_difference: renamed.map(|(i, (t, m))| {
                format!("joint {i} is `{}` here, `{}` in the model", t.name, m.name)
            }),
        });
    }
    if let Some((index, (t, m))) = renamed {
        return Err(SkeletonMismatch::Renamed {
            index,
            take: t.name.clone(),
            model: m.name.clone(),
        });
    }
    for (t, m) in take.joints.iter().zip(&model.joints) {
        if t.parent != m.parent {
            return Err(SkeletonMismatch::Reparented {
                joint: t.name.clone(),
                take: parent_name(take, t.parent),
                model: parent_name(model, m.parent),
            });
        }
    }
    Ok(())
}

/// The take played on the model's skeleton: the model's offsets and end sites, the take's
/// rotations, and its translations (root travel and height) scaled by the model's leg over
/// the take's, so a taller performer's walk becomes the model's body walking.
pub fn onto_model(take: &Motion, model: &Skeleton) -> Result<Motion, SkeletonMismatch> {
    check(&take.skeleton, model)?;
    let scale =
        FeatureCodec::new(model).height_scale / FeatureCodec::new(&take.skeleton).height_scale;
    let mut out = take.clone();
    for (j, m) in out.skeleton.joints.iter_mut().zip(&model.joints) {
        j.offset = m.offset;
        j.end_sites.clone_from(&m.end_sites);
    }
    let per_frame = out.skeleton.values_per_frame.max(1);
    let positions: Vec<usize> = out
        .skeleton
        .joints
        .iter()
        .flat_map(|j| {
            j.channels
                .iter()
                .enumerate()
                .filter(|(_, c)| matches!(c, super::bvh::Channel::Position(_)))
                .map(|(k, _)| j.first_value + k)
                .collect::<Vec<_>>()
        })
        .collect();
    for frame in out.values.chunks_exact_mut(per_frame) {
        for &k in &positions {
            frame[k] *= scale;
        }
    }
    Ok(out)
}
