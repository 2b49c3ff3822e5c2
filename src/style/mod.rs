//! Style space from motion capture (paper B, DESIGN 4.7): a low-dimensional style value with
//! a physical meaning (body height, punch reach, stride) steers a full 3D pose.
//!
//! Offline stage: a BVH file ([`bvh`]) becomes poses ([`fk`]), feature rows ([`features`]:
//! exponential maps, heading and horizontal position removed), PCA coordinates ([`pca`]) and
//! style values ([`values`]), together a [`prepared`] take; a parametric Gaussian mixture
//! ([`pgmm`]) is fitted by EM ([`fit`]), its number of components and covariance form chosen
//! by hv-block cross-validation ([`select`], each fold prepared once by [`folds`], nearest
//! poses found in a [`vptree`]) and kept as a [`model`]; [`eval`] scores it and [`holdout`]
//! measures the choice on blocks it never saw.
//! Synthesis maps a style value back to a pose, allocation-free, for 30 fps playback. A take of
//! another performer with the same joint tree is played on the model's skeleton ([`retarget`]).

pub mod bvh;
pub mod draw;
pub mod eval;
pub mod features;
pub mod fit;
pub mod fk;
pub mod folds;
pub mod holdout;
pub mod model;
pub mod pca;
pub mod pgmm;
pub mod prepared;
pub mod retarget;
pub mod select;
pub mod source;
pub mod values;
pub mod vptree;
