//! The scene file: what is on the canvas, from which pictures, moving how.
//!
//! A scene is a TOML file naming a canvas (size, frame rate, seed, optional background
//! picture or colour) and actors in painter's order (first is drawn first, at the back):
//!
//! - a *character* has two or more key poses (`poses = [A, B, ...]`, RGBA with alpha as the
//!   matte) played as a `cycle` (`pingpong` A -> B -> ... -> A, or `loop` A -> B -> ... ->
//!   A again), a canvas position, optional component label images (one flat colour per
//!   moving component, one image per pose), optional layers (groups of components in
//!   painter's order), an optional 2D skeleton (named joints per pose, bones, which
//!   component hangs on which bone; two poses only), the period of one cycle and optionally
//!   a `path` its position follows (a trajectory source, as in a retarget file);
//! - a *prop* has one picture and may sway about a pivot like a damped pendulum.
//!
//! A picture without alpha (a painting, a photo, a scanned panel) gets its alpha from an
//! automatic matte (`matte = { rect = [x, y, w, h] }` on the actor, see [`MatteSpec`]). When
//! an actor that moves is cut from the scene's background picture, preparation inpaints the
//! background behind it (a clean plate), so the moving layer never reveals a hole.
//!
//! Paths are relative to the scene file and must stay inside the scene's folder. Loading
//! ([`load`]) parses and validates the text and resolves paths; it reads no pictures. Every
//! error names the file, the key and the problem. The retarget file beside a scene, and a
//! character's `path` key, are parsed by [`retarget_file`].

pub mod budget;
mod character;
mod checks;
mod format;
mod load;
mod placement;
pub mod retarget_file;
#[cfg(test)]
mod test_scene;

use std::path::PathBuf;

use glam::Vec2;

use crate::trajectory::PathSpec;

/// The scene file's `cycle` key names one of these (the timing's own type, kept in
/// [`crate::trajectory`] so the math never reads scene types).
pub use crate::trajectory::Cycle;

pub use budget::{DEFAULT_MAX_MEMORY, check_memory, check_pair_memory, parse_memory_size};
pub use character::{DEFAULT_OVERSHOOT, MAX_OVERSHOOT, MAX_POSES};
pub use checks::MAX_COORDINATE;
pub use load::{MAX_ACTORS, load, parse};
pub use placement::off_canvas_warnings;

/// A parsed and validated scene: paths resolved, values checked, pictures not yet read.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// The scene file itself (for error messages and for watching its folder).
    pub path: PathBuf,
    /// Canvas width and height in pixels.
    pub size: [u32; 2],
    /// Frames per second of playback.
    pub fps: u32,
    /// Seed of every random choice in playback, so frame n is reproducible.
    pub seed: u64,
    /// Optional background picture, scaled to fill the canvas.
    pub background: Option<PathBuf>,
    /// Colour under everything (straight RGBA); transparent unless given.
    pub background_color: [u8; 4],
    /// Actors in painter's order: the first is drawn first (at the back).
    pub actors: Vec<Actor>,
}

/// One thing on the canvas.
#[derive(Clone, Debug, PartialEq)]
pub struct Actor {
    /// Unique name within the scene (retargets and messages refer to it).
    pub name: String,
    /// Canvas position of the top-left corner of the (first) picture.
    pub at: Vec2,
    /// Scale from picture pixels to canvas pixels.
    pub scale: f32,
    /// What kind of actor it is, with its kind's data.
    pub kind: ActorKind,
}

/// Characters in-between their key poses; props hold one picture that may sway.
#[derive(Clone, Debug, PartialEq)]
pub enum ActorKind {
    /// Key poses, in-betweened one step after another.
    Character(Character),
    /// One picture.
    Prop(Prop),
}

/// How anchor points of pose A find their partners on pose B.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CorrespondenceMode {
    /// Contour alignment, no skeleton needed (the default without a skeleton).
    Automatic,
    /// Bone projection as in the paper (the default with a skeleton).
    Skeleton,
}

/// A character: its key poses and how their parts correspond.
#[derive(Clone, Debug, PartialEq)]
pub struct Character {
    /// The key pose pictures, at least two (pose A, pose B, ...). Each is placed so its
    /// bottom centre meets the first pose's.
    pub poses: Vec<PathBuf>,
    /// How the poses follow each other over one cycle of `period` seconds.
    pub cycle: Cycle,
    /// Optional component label images, one per pose, each the size of its pose.
    pub labels: Option<Vec<PathBuf>>,
    /// Component names and their flat label colours (straight RGB), sorted by name.
    /// Empty without label images: the whole character is one component.
    pub components: Vec<(String, [u8; 3])>,
    /// Layers in painter's order, each a list of component indices into `components`.
    pub layers: Vec<Vec<usize>>,
    /// Optional skeleton for skeleton-driven correspondences.
    pub skeleton: Option<SkeletonSpec>,
    /// Seconds for one cycle in playback (A -> B -> A with two poses, every step of a
    /// longer sequence once, and back with a ping-pong).
    pub period: f64,
    /// How far each layer's phase may leave the exact cycle: 0 plays the eased cycle
    /// exactly, 1 the BARMA forecast with its fitted innovations (each layer its own).
    pub variation: f64,
    /// How far past pose A (below phase 0) and pose B (above 1) a forecast phase may go.
    pub overshoot: f64,
    /// Where the character's position goes: a trajectory source moving it from `at` to
    /// `at + to` and back (`None`: it stays where it is put).
    pub path: Option<Box<PathSpec>>,
    /// How correspondences are found.
    pub correspondence: CorrespondenceMode,
    /// Automatic matte of every pose, when their pictures have no alpha.
    pub matte: Option<MatteSpec>,
}

/// An automatic matte for a picture without alpha (the actor's `matte` key): the picture's
/// own alpha, if any, is ignored and replaced by the matte of [`crate::matte`].
#[derive(Clone, Debug, PartialEq)]
pub struct MatteSpec {
    /// The rectangle around the subject (`x, y, w, h` in picture pixels; everything outside
    /// is background). `None` (`matte = {}`): the whole picture less a thin frame at its
    /// edges, from which the background is learnt.
    pub rect: Option<[u32; 4]>,
    /// The matte's moving components to keep, merged into the actor's one layer (numbers as
    /// `inbetween matte --components` lists them). Empty: the whole matte. Props only.
    pub components: Vec<u32>,
    /// A predefined skeleton aligned to each pose's matte, for a character without a
    /// `[actor.skeleton]` table.
    pub skeleton: Option<SkeletonTemplate>,
}

/// A predefined skeleton a scene names for an automatic matte (`skeleton = "biped"`). The
/// file format knows only the names; the joint layouts and their alignment to a matte are
/// the matte stage's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SkeletonTemplate {
    /// A standing figure: head, spine, two arms, two legs.
    Biped,
    /// A four-legged animal seen from the side: head, spine, tail, four legs.
    Quadruped,
    /// A plant or tree: base, middle, tip (sways about the base).
    Stem,
}

impl SkeletonTemplate {
    /// Parses a template name as written on the command line or in a scene file.
    pub fn parse(name: &str) -> Option<SkeletonTemplate> {
        match name {
            "biped" => Some(SkeletonTemplate::Biped),
            "quadruped" => Some(SkeletonTemplate::Quadruped),
            "stem" => Some(SkeletonTemplate::Stem),
            _ => None,
        }
    }

    /// The name used in files.
    pub fn name(self) -> &'static str {
        match self {
            SkeletonTemplate::Biped => "biped",
            SkeletonTemplate::Quadruped => "quadruped",
            SkeletonTemplate::Stem => "stem",
        }
    }
}

/// A 2D skeleton as written in the scene: joints per pose, bones, component attachments.
#[derive(Clone, Debug, PartialEq)]
pub struct SkeletonSpec {
    /// Joint names, sorted, with their positions in pose A and pose B (picture pixels).
    pub joints: Vec<(String, [Vec2; 2])>,
    /// Bones as pairs of indices into `joints`.
    pub bones: Vec<[usize; 2]>,
    /// For each component (index into `Character::components`, or 0 for the whole
    /// character), the bone it hangs on, when given.
    pub attach: Vec<(usize, usize)>,
}

/// A prop: one picture, optionally swaying.
#[derive(Clone, Debug, PartialEq)]
pub struct Prop {
    /// The picture.
    pub picture: PathBuf,
    /// Optional pendulum sway.
    pub sway: Option<SwaySpec>,
    /// Automatic matte, when the picture has no alpha.
    pub matte: Option<MatteSpec>,
}

/// A prop's sway: a damped pendulum driving a rotation about a pivot.
#[derive(Clone, Debug, PartialEq)]
pub struct SwaySpec {
    /// Pivot in picture pixels (a stem base, a trunk foot).
    pub pivot: Vec2,
    /// Sway amplitude in degrees.
    pub amplitude_deg: f64,
    /// Pendulum length in metres (sets the period: about 2 pi sqrt(L / g)).
    pub length_m: f64,
    /// Damping per second.
    pub damping: f64,
}
