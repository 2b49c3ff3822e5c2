//! The scene file as written by people: serde structures mirroring the TOML, nothing more.
//! Unknown keys are errors (`deny_unknown_fields`), so a misspelt key never silently does
//! nothing. Validation and path resolution happen in `load.rs`.

use std::collections::BTreeMap;

use serde::Deserialize;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawScene {
    pub scene: RawCanvas,
    #[serde(default)]
    pub actor: Vec<RawActor>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCanvas {
    pub size: [u32; 2],
    #[serde(default = "default_fps")]
    pub fps: u32,
    #[serde(default)]
    pub seed: u64,
    pub background: Option<String>,
    pub background_color: Option<String>,
}

fn default_fps() -> u32 {
    30
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawActor {
    pub name: String,
    /// A character: its key poses, two or more pictures.
    pub poses: Option<Vec<String>>,
    /// A character's cycle through its poses: `pingpong` or `loop`.
    pub cycle: Option<String>,
    /// A prop: one picture.
    pub picture: Option<String>,
    pub at: [f32; 2],
    pub scale: Option<f32>,
    pub labels: Option<Vec<String>>,
    pub components: Option<BTreeMap<String, String>>,
    pub layers: Option<Vec<Vec<String>>>,
    pub period: Option<f64>,
    pub variation: Option<f64>,
    pub overshoot: Option<f64>,
    /// A character's path: checked by [`super::retarget_file::parse_path`], which shares the
    /// retarget file's source keys.
    pub path: Option<toml::Value>,
    pub correspondence: Option<String>,
    pub skeleton: Option<RawSkeleton>,
    pub sway: Option<RawSway>,
    pub matte: Option<RawMatte>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawMatte {
    pub rect: Option<[u32; 4]>,
    pub components: Option<Vec<u32>>,
    pub skeleton: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSkeleton {
    pub joints: BTreeMap<String, [[f32; 2]; 2]>,
    pub bones: Vec<[String; 2]>,
    #[serde(default)]
    pub attach: BTreeMap<String, String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSway {
    pub pivot: [f32; 2],
    pub amplitude_deg: Option<f64>,
    pub length_m: Option<f64>,
    pub damping: Option<f64>,
}
