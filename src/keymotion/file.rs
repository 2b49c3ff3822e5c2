//! The fitted key-motion model file written by `inbetween fit` and read by `render`,
//! `eval` and `play`, so the RJMCMC runs once per change of its inputs.
//!
//! Layout: one header line, then a JSON body of exactly the announced length:
//!
//! ```text
//! inbetween-keymotions 2 <body bytes> <body FNV-1a 64, hex>\n
//! {"inputs_hash": "...", "components": [...], "series": {...}}
//! ```
//!
//! The header makes every failure specific: another program's file, another version, a
//! truncated body, a corrupted one (checksum). The body records the hash of everything the
//! fit read ([`InputHasher`]: scene text, pictures, settings); a reader refits when it
//! differs (file times are not trusted: a fresh clone resets them). Files are written to a
//! temporary name in the same folder and renamed, so a reader never sees half a file.
//! The body holds no timings, so the same inputs and seed give the same bytes.
//!
//! Growing the format: a new section is a new optional field (`#[serde(default)]`, skipped
//! when empty), which older files lack and older readers ignore, so it needs no version
//! change; [`KeyMotionModel::series`] (named fitted series of other stages) is such a
//! section. The version changes only when an existing field changes meaning.

use std::collections::BTreeMap;
use std::path::Path;

use super::KeyMotions;
use crate::error::InputError;

/// First word of the header.
pub const MAGIC: &str = "inbetween-keymotions";
/// Format version written and accepted (2: key-motions carry their end contour).
pub const VERSION: u32 = 2;

/// What the chain did for one component, as printed by `fit` (no timings: they would make
/// the file differ between identical runs).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FitSummary {
    /// Anchors fitted.
    pub anchors: usize,
    /// Posterior mean number of kernels.
    pub mean_k: f64,
    /// Acceptance rate of births.
    pub birth_rate: f64,
    /// Acceptance rate of deaths.
    pub death_rate: f64,
    /// Acceptance rate of moves.
    pub move_rate: f64,
    /// RMS residual at the anchors, pixels.
    pub residual_rms: f64,
    /// Posterior noise standard deviation, pixels.
    pub noise_sigma: f64,
}

/// One component's fit.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FittedComponent {
    /// The component's name (label colour or character name).
    pub name: String,
    /// Its ten key-motions.
    pub key_motions: KeyMotions,
    /// What the chain did.
    pub summary: FitSummary,
}

/// The whole file's content.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct KeyMotionModel {
    /// [`InputHasher::finish`] over everything the fit read.
    pub inputs_hash: String,
    /// Every component, in scene order.
    pub components: Vec<FittedComponent>,
    /// Named fitted series of other stages (the trajectory stage's BARMA fits, which a
    /// retarget names as `barma:NAME`), each in its owner's own serde form so this format
    /// does not depend on theirs. Optional: absent in files without any.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub series: BTreeMap<String, serde_json::Value>,
}

/// A stable 64-bit FNV-1a hash for change detection (not for security).
#[derive(Debug, Clone)]
pub struct InputHasher {
    state: u64,
}

impl Default for InputHasher {
    fn default() -> Self {
        InputHasher {
            state: 0xcbf2_9ce4_8422_2325,
        }
    }
}

impl InputHasher {
    /// Add one named input (its length is hashed too, so boundaries between inputs count).
    pub fn add(&mut self, name: &str, bytes: &[u8]) -> &mut Self {
        for part in [name.as_bytes(), &(bytes.len() as u64).to_le_bytes(), bytes] {
            for &b in part {
                self.state ^= b as u64;
                self.state = self.state.wrapping_mul(0x0100_0000_01b3);
            }
        }
        self
    }

    /// The hash as 16 hex digits.
    pub fn finish(&self) -> String {
        format!("{:016x}", self.state)
    }
}

impl From<&crate::regress::FieldDiagnostics> for FitSummary {
    fn from(d: &crate::regress::FieldDiagnostics) -> Self {
        FitSummary {
            anchors: d.anchors,
            mean_k: d.sampler.mean_k,
            birth_rate: d.sampler.birth.rate(),
            death_rate: d.sampler.death.rate(),
            move_rate: d.sampler.movement.rate(),
            residual_rms: d.residual_rms,
            noise_sigma: d.sampler.noise_sigma,
        }
    }
}

fn checksum(bytes: &[u8]) -> String {
    InputHasher::default().add("body", bytes).finish()
}

impl KeyMotionModel {
    /// The file's bytes: header line and JSON body.
    pub fn to_bytes(&self) -> Result<Vec<u8>, serde_json::Error> {
        let body = serde_json::to_vec(self)?;
        let mut out =
            format!("{MAGIC} {VERSION} {} {}\n", body.len(), checksum(&body)).into_bytes();
        out.extend_from_slice(&body);
        Ok(out)
    }

    /// Parse a file's bytes; `path` only names the file in errors.
    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Result<Self, InputError> {
        let refit = "; run `inbetween fit` to rebuild it";
        let bad = |what: String| InputError::file(path, format!("{what}{refit}"));
        let newline = bytes
            .iter()
            .position(|&b| b == b'\n')
            .ok_or_else(|| bad("not a key-motion model file (no header line)".into()))?;
        let header = std::str::from_utf8(&bytes[..newline])
            .map_err(|_| bad("not a key-motion model file (header is not text)".into()))?;
        let fields: Vec<&str> = header.split(' ').collect();
        if fields.first() != Some(&MAGIC) || fields.len() != 4 {
            return Err(bad(format!(
                "not a key-motion model file (header `{}`)",
                header.chars().take(60).collect::<String>()
            )));
        }
        let version: u32 = fields[1]
            .parse()
            .map_err(|_| bad(format!("unreadable format version `{}`", fields[1])))?;
        if version != VERSION {
            return Err(bad(format!(
                "format version {version}, this program reads version {VERSION}"
            )));
        }
        let length: usize = fields[2]
            .parse()
            .map_err(|_| bad(format!("unreadable body length `{}`", fields[2])))?;
        let body = &bytes[newline + 1..];
        if body.len() != length {
            return Err(bad(format!(
                "truncated or padded: the body should be {length} bytes, found {}",
                body.len()
            )));
        }
        if checksum(body) != fields[3] {
            return Err(bad("corrupt: the body's checksum does not match".into()));
        }
        serde_json::from_slice(body).map_err(|e| bad(format!("corrupt body: {e}")))
    }

    /// Write to `path` atomically, through the one safe path for replacing a user's file
    /// ([`crate::atomic_file::write_atomically`]).
    pub fn save(&self, path: &Path) -> Result<(), InputError> {
        let bytes = self
            .to_bytes()
            .map_err(|e| InputError::file(path, format!("cannot encode the model: {e}")))?;
        crate::atomic_file::write_atomically(path, &bytes)
            .map(drop)
            .map_err(|e| InputError::file(path, format!("cannot write the model file: {e}")))
    }

    /// Read and check the file at `path`.
    pub fn load(path: &Path) -> Result<Self, InputError> {
        let bytes = crate::input_file::read_bytes(path, crate::input_file::MAX_TEXT_BYTES)?;
        Self::from_bytes(path, &bytes)
    }

    /// The model at `path` if it exists and was fitted from inputs hashing to
    /// `inputs_hash`; `Ok(None)` when it is absent or stale (refit), an error when it is
    /// unreadable, of another version or corrupt.
    pub fn load_if_current(path: &Path, inputs_hash: &str) -> Result<Option<Self>, InputError> {
        if !path.exists() {
            return Ok(None);
        }
        let model = Self::load(path)?;
        Ok((model.inputs_hash == inputs_hash).then_some(model))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::keymotion::{ClosedSpline, Interpolation};
    use glam::Vec2;
    use proptest::prelude::*;

    fn model() -> KeyMotionModel {
        let spline = ClosedSpline::new(&[
            Vec2::new(1.0, 2.0),
            Vec2::new(5.5, 2.25),
            Vec2::new(3.0, 7.0),
        ]);
        KeyMotionModel {
            inputs_hash: InputHasher::default().add("scene", b"x = 1").finish(),
            components: vec![FittedComponent {
                name: "body".into(),
                key_motions: KeyMotions {
                    mode: Interpolation::Linear,
                    phases: vec![1.0 / 11.0, 2.0 / 11.0],
                    contours: vec![vec![spline.clone()], vec![spline.clone()]],
                    end: vec![spline],
                },
                summary: FitSummary {
                    anchors: 300,
                    mean_k: 12.5,
                    birth_rate: 0.2,
                    death_rate: 0.21,
                    move_rate: 0.1,
                    residual_rms: 0.7,
                    noise_sigma: 0.5,
                },
            }],
            series: BTreeMap::from([(
                "sway".to_string(),
                serde_json::json!({"p": 2, "phi": [0.5, -0.25]}),
            )]),
        }
    }

    #[test]
    fn round_trips_through_a_file() {
        let dir = std::env::temp_dir().join(format!("inbetween-model-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("robot.model");
        let m = model();
        m.save(&path).unwrap();
        assert_eq!(KeyMotionModel::load(&path).unwrap(), m);
        assert_eq!(
            KeyMotionModel::load_if_current(&path, &m.inputs_hash).unwrap(),
            Some(m.clone())
        );
        assert_eq!(
            KeyMotionModel::load_if_current(&path, "0000000000000000").unwrap(),
            None
        );
        assert_eq!(
            KeyMotionModel::load_if_current(&dir.join("absent.model"), "x").unwrap(),
            None
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn another_version_is_named() {
        let bytes = model().to_bytes().unwrap();
        let text = String::from_utf8(bytes).unwrap().replacen(" 2 ", " 3 ", 1);
        let err = KeyMotionModel::from_bytes(Path::new("m.model"), text.as_bytes()).unwrap_err();
        assert!(err.to_string().contains("format version 3"), "{err}");
    }

    #[test]
    fn a_new_optional_section_needs_no_version_change() {
        // A newer writer adds a section this reader does not know; an older file lacks
        // `series`. Both read at the same version.
        let m = model();
        let mut body = serde_json::to_value(&m).unwrap();
        body["added_later"] = serde_json::json!({"anything": [1, 2, 3]});
        let frame = |body: &serde_json::Value| {
            let body = serde_json::to_vec(body).unwrap();
            let mut out =
                format!("{MAGIC} {VERSION} {} {}\n", body.len(), checksum(&body)).into_bytes();
            out.extend_from_slice(&body);
            out
        };
        let read = KeyMotionModel::from_bytes(Path::new("m.model"), &frame(&body)).unwrap();
        assert_eq!(read, m);
        body.as_object_mut().unwrap().remove("series");
        let read = KeyMotionModel::from_bytes(Path::new("m.model"), &frame(&body)).unwrap();
        assert!(read.series.is_empty());
        assert_eq!(read.components, m.components);
    }

    #[test]
    fn input_hash_depends_on_boundaries_and_content() {
        let h = |parts: &[(&str, &[u8])]| {
            let mut hasher = InputHasher::default();
            for (name, bytes) in parts {
                hasher.add(name, bytes);
            }
            hasher.finish()
        };
        assert_ne!(h(&[("a", b"xy")]), h(&[("a", b"xz")]));
        assert_ne!(
            h(&[("a", b"x"), ("b", b"y")]),
            h(&[("a", b"xy"), ("b", b"")])
        );
        assert_eq!(h(&[("a", b"xy")]), h(&[("a", b"xy")]));
    }

    proptest! {
        #[test]
        fn truncated_at_any_byte_is_a_clear_error(cut in 0usize..10_000) {
            let bytes = model().to_bytes().unwrap();
            let cut = cut % bytes.len();
            let err = KeyMotionModel::from_bytes(Path::new("scene.model"), &bytes[..cut])
                .unwrap_err();
            let text = err.to_string();
            prop_assert!(text.starts_with("scene.model: "), "{}", text);
            prop_assert!(text.contains("inbetween fit"), "{}", text);
        }

        #[test]
        fn a_flipped_byte_is_a_clear_error(at in 0usize..10_000, bit in 0u8..8) {
            let mut bytes = model().to_bytes().unwrap();
            let at = at % bytes.len();
            bytes[at] ^= 1 << bit;
            match KeyMotionModel::from_bytes(Path::new("scene.model"), &bytes) {
                Err(e) => prop_assert!(e.to_string().contains("inbetween fit")),
                // Each FNV-1a step is a bijection of its state, so a changed body byte
                // always changes the checksum: nothing corrupted may pass.
                Ok(m) => prop_assert!(false, "accepted a corrupted file: {:?}", m.inputs_hash),
            }
        }
    }
}
