//! Retargets: which trajectory moves which actor (a prop's sway, a character's layers or
//! its path) and from which source. The types only: the file that says so (`retarget.toml`,
//! and a scene character's `path` key) is parsed with the other file formats, in
//! [`crate::scene::retarget_file`]. Resolving sources against a scene (which actor, the
//! CSV's column, the model file's series) happens where the scene is known
//! ([`crate::content::scene`]).

use std::path::PathBuf;

use glam::Vec2;

use super::sources::SwaySettings;

/// Where a driven value comes from (a prop's sway angle, a layer's phase, a position on a
/// path).
#[derive(Debug, Clone, PartialEq)]
pub enum RetargetSource {
    /// A simulated pendulum (its `fps` and `seed` are set when the scene is known).
    Pendulum(SwaySettings),
    /// A BARMA series stored in the model file under this name, forecast with innovations
    /// of `noise` times the fitted innovation scale.
    Barma {
        /// The series' name in the model file.
        name: String,
        /// Innovation scale as a fraction of the fitted `C` (0: deterministic).
        noise: f64,
    },
    /// A column of angles in degrees from a CSV file inside the scene's folder, one row per
    /// frame, looped seamlessly.
    Csv {
        /// The CSV file, resolved beside the retarget file.
        path: PathBuf,
        /// The column's header name.
        column: String,
    },
    /// One style value of a motion-capture performance over time (`style:FILE.bvh:KIND`),
    /// normalised to 0..1 and played forward and back: characters only.
    Style {
        /// The BVH file, resolved beside the retarget file.
        bvh: PathBuf,
        /// The style value's name as written (height, reach, stride or speed; checked
        /// where the file is read).
        kind: String,
    },
}

/// What a retarget moves on the actors it names.
#[derive(Debug, Clone, PartialEq)]
pub enum RetargetDrive {
    /// A prop's sway angle about its pivot.
    Sway,
    /// The phase of these layers of a character, each named by one of its components: the
    /// source's range is mapped onto pose A (its bottom) to pose B (its top).
    Layers(Vec<String>),
    /// A character's position: the bottom of the source's range is where the scene puts
    /// it, the top this many canvas pixels away.
    Path(Vec2),
}

/// One driven actor, or a group of them driven from one source.
#[derive(Debug, Clone, PartialEq)]
pub struct Retarget {
    /// The table's name.
    pub name: String,
    /// The scene actors it drives, all from the same source.
    pub components: Vec<String>,
    /// What it moves on them: a prop's sway, a character's layers or its path.
    pub drives: RetargetDrive,
    /// Pivot in pixels of each component's picture; `None` keeps each one's scene sway
    /// pivot.
    pub pivot: Option<Vec2>,
    /// The angle source.
    pub source: RetargetSource,
    /// Exponent of the bend profile: the angle at distance d from the pivot is
    /// `angle * min(d / reach, 1)^bend` (0 = rigid rotation).
    pub bend: f32,
    /// Distance from the pivot (pixels) where the full angle is reached; `None`: the
    /// farthest point of the picture's grid.
    pub reach: Option<f32>,
    /// Seed of the source's randomness (wind gusts, innovations); `None` derives it from
    /// the scene seed and the actor.
    pub seed: Option<u64>,
}

/// A character's `path` in a scene file: its position follows a trajectory source, from
/// where the scene puts it (the bottom of the source's range) to `to` canvas pixels away
/// (the top).
#[derive(Debug, Clone, PartialEq)]
pub struct PathSpec {
    /// Where the position comes from.
    pub source: RetargetSource,
    /// Canvas pixels from the character's place to the far end of its path.
    pub to: Vec2,
    /// Seed of the source's randomness; `None` derives it from the scene seed.
    pub seed: Option<u64>,
}
