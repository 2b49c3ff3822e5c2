//! The checks every actor's keys share, with the scene file and its folder at hand: an
//! error naming file and key, a picture path resolved inside the scene's folder, a
//! position in range, the `matte` table, a colour.

use std::path::{Path, PathBuf};

use super::MatteSpec;
use super::SkeletonTemplate;
use super::format::RawMatte;
use crate::error::InputError;

/// The farthest a position in pixels (an actor's place, a joint, a pivot) may be from the
/// origin: four times the largest canvas or picture side.
pub const MAX_COORDINATE: f32 = 65_536.0;

/// What every check needs: the scene file (named in each error) and its folder (which
/// paths resolve against).
pub(super) struct Ctx<'a> {
    pub(super) path: &'a Path,
    dir: &'a Path,
}

impl<'a> Ctx<'a> {
    /// The checks for the scene file at `path` (paths resolve against its folder).
    pub(super) fn new(path: &'a Path) -> Self {
        let dir = path.parent().unwrap_or(Path::new("."));
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        Ctx { path, dir }
    }

    /// An error naming the scene file, `key` and the problem.
    pub(super) fn key(&self, key: impl Into<String>, what: impl Into<String>) -> InputError {
        InputError::key(self.path, key, what)
    }

    /// Resolves a picture path: relative, inside the scene folder, a regular file.
    pub(super) fn picture(&self, key: &str, rel: &str) -> Result<PathBuf, InputError> {
        crate::input_file::resolve_inside(self.dir, rel, "pictures")
            .map_err(|what| self.key(key, what))
    }

    /// A position in pixels: finite and within [`MAX_COORDINATE`] of the origin, so every
    /// later stage (correspondences, the fit, the sway) computes with ordinary numbers.
    pub(super) fn coordinates(&self, key: &str, p: [f32; 2]) -> Result<(), InputError> {
        if p.iter().all(|v| v.is_finite() && v.abs() <= MAX_COORDINATE) {
            return Ok(());
        }
        let what = if p.iter().all(|v| v.is_finite()) {
            format!(
                "[{}, {}] is too far out: positions are pixels within {MAX_COORDINATE} of the origin",
                p[0], p[1]
            )
        } else {
            "must be finite numbers (found NaN or infinity)".to_string()
        };
        Err(self.key(key, what))
    }

    /// The actor's `matte` table; `character` says whether the actor has two poses.
    pub(super) fn matte(
        &self,
        key: &str,
        m: &RawMatte,
        character: bool,
    ) -> Result<MatteSpec, InputError> {
        let mkey = format!("{key}.matte");
        if let Some([_, _, w, h]) = m.rect
            && (w < 3 || h < 3)
        {
            return Err(self.key(
                format!("{mkey}.rect"),
                format!("rectangle {w} x {h} is too small (at least 3 x 3 pixels)"),
            ));
        }
        let components = match &m.components {
            None => Vec::new(),
            Some(_) if character => {
                return Err(self.key(
                    format!("{mkey}.components"),
                    "selecting matte components is for props; a character's components come \
                     from label images (`labels` and `components`)",
                ));
            }
            Some(c) if c.is_empty() => {
                return Err(self.key(
                    format!("{mkey}.components"),
                    "is empty; leave it out to keep the whole matte",
                ));
            }
            Some(c) => c.clone(),
        };
        let skeleton = match m.skeleton.as_deref() {
            None => None,
            Some(_) if !character => {
                return Err(self.key(
                    format!("{mkey}.skeleton"),
                    "only characters (actors with `poses`) take a skeleton",
                ));
            }
            Some(name) => Some(SkeletonTemplate::parse(name).ok_or_else(|| {
                self.key(
                    format!("{mkey}.skeleton"),
                    format!("`{name}` is not a template (use biped, quadruped or stem)"),
                )
            })?),
        };
        Ok(MatteSpec {
            rect: m.rect,
            components,
            skeleton,
        })
    }
}

/// `#rrggbb` or `#rrggbbaa` to straight RGBA.
pub(super) fn parse_color(s: &str) -> Option<[u8; 4]> {
    let hex = s.strip_prefix('#')?;
    if !(hex.len() == 6 || hex.len() == 8) || !hex.is_ascii() {
        return None;
    }
    let byte = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).ok();
    let a = if hex.len() == 8 { byte(6)? } else { 255 };
    Some([byte(0)?, byte(2)?, byte(4)?, a])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_parse() {
        assert_eq!(parse_color("#ff8000"), Some([255, 128, 0, 255]));
        assert_eq!(parse_color("#ff800080"), Some([255, 128, 0, 128]));
        assert_eq!(parse_color("ff8000"), None);
        assert_eq!(parse_color("#ff80"), None);
    }
}
