//! What moves each actor of a scene, and how a retarget changes it while the scene plays.
//!
//! An actor's motion is immutable data ([`Motion`]: a character's base timing, a pendulum,
//! a recorded series) plus, for a prop, its sway geometry (pivot, reach, bend), and for a
//! character one phase motion per layer and optionally a path ([`PathMotion`]). The
//! scene file gives them; a retarget file ([`crate::trajectory::Retarget`]) replaces the
//! sway of the props it names, or the phase of a character's layers, or its path, resolved
//! here against the prepared scene (actor names, layers, picture grids) on the watcher
//! thread. At the swap the producer keeps every source whose motion did not change and
//! blends each changed pose, layer phase and path from its old source into the new one over
//! [`RETARGET_BLEND_SECONDS`] ([`MotionState`]), without touching the pictures.
//!
//! Its files, each importing only those listed before it:
//!
//! - `model`: the motion model, [`Motion`] and [`Rates`].
//! - `drive`: trajectory sources resolved into a [`Drive`] of a layer's phase or a path.
//! - `actor`: an actor's motion with its layers and path, and the layers' joins.
//! - `from_scene`: the motions the scene file gives ([`scene_motions`]).
//! - `retarget`: a retarget file's motions resolved against the prepared scene
//!   ([`retargeted`]).
//! - `blend`: the per-playback state and its blend at a swap ([`MotionState`]).

mod actor;
mod blend;
mod drive;
mod from_scene;
mod model;
mod retarget;

pub use actor::{ActorMotion, JOINED_LAYER_BOUND, LayerMotion, layer_joins};
pub use blend::{FrameMotion, MotionState};
pub use drive::{Drive, DriveOrigin, PATH_CLAMP, PathMotion};
pub use from_scene::{scene_motions, sequence_shape};
pub use model::{Motion, RETARGET_BLEND_SECONDS, Rates};
pub use retarget::retargeted;
