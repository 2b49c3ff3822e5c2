//! Preparation: everything before the frame loop, done once per scene (and again, stage by
//! stage, only for what a reload changed). Pictures are read and cut out (automatic mattes
//! and clean plates), characters are split into parts or the bones of their rig, anchor
//! correspondences are found between each pair of key poses, every layer gets its warp
//! grid and BLOESS weights, and the key-motions are fitted (or loaded from the model file)
//! and attached. The result is a [`PreparedScene`](crate::render::PreparedScene): immutable
//! data the renderer draws and the runtime shares between threads.
//!
//! What it may import: the offline algorithms ([`crate::matte`], [`crate::parts`],
//! [`crate::rig`], [`crate::correspond`], [`crate::regress`] through [`crate::keymotion`]'s
//! fit), the data stages below them ([`crate::raster`], [`crate::shape`], [`crate::warp`],
//! [`crate::scene`], [`crate::trajectory`], [`crate::reuse`]), and [`crate::render`]'s
//! prepared types, which it builds. Nothing under [`crate::render`] imports this module, so
//! drawing never reaches an offline algorithm.
//!
//! - `settings`: the knobs of preparation and their defaults.
//! - `scene`: a scene to its prepared actors (`PreparedScene::prepare`).
//! - `pose_pair`: one pair of key poses to layers and correspondences.
//! - `step_pace`: each step's share of a key-pose sequence's cycle.
//! - `key_motions`: what each component hands the fit, and the fitted key-motions
//!   attached back to the layers.
//! - `fit`: the key-motion fit (reusing unchanged components) and the model file.

mod fit;
mod key_motions;
mod pose_pair;
mod scene;
mod settings;
mod step_pace;

pub use fit::{
    FitOptions, ModelOutcome, Motion, default_model_path, fit_in_place, fit_model, hash_settings,
    prepare_fitted, prepare_fitted_reusing, scene_inputs_hash,
};
pub use settings::{DEFAULT_COLOUR_TOLERANCE, PrepareSettings};
