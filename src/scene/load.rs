//! From scene text to a validated [`Scene`]: parse, check every value, resolve every path.
//! The canvas, the actor list and props are checked here; a character's poses, parts and
//! skeleton in [`super::character`]; what both share (paths, positions, mattes, colours) in
//! [`super::checks`].

use std::path::Path;

use glam::Vec2;

use super::checks::{Ctx, parse_color};
use super::format::{RawActor, RawScene};
use super::{Actor, ActorKind, Prop, Scene, SwaySpec};
use crate::error::InputError;
use crate::trajectory::SwaySettings;

/// The largest canvas side we accept (a 16K wall is still inside).
const MAX_CANVAS_SIDE: u32 = 16_384;

/// The most actors a scene may have: preparing one takes tens of milliseconds and a few
/// megabytes, so 256 is a few seconds and about a gigabyte.
pub const MAX_ACTORS: usize = 256;

/// Reads and validates the scene file at `path`.
pub fn load(path: &Path) -> Result<Scene, InputError> {
    let text = crate::input_file::read_text(path)?;
    parse(path, &text)
}

/// Validates scene text as if it were read from `path` (paths resolve against its folder).
pub fn parse(path: &Path, text: &str) -> Result<Scene, InputError> {
    let raw: RawScene = toml::from_str(text)
        .map_err(|e| crate::toml_error::input_error(path, text, &e, "scene TOML"))?;
    let ctx = Ctx::new(path);

    let [w, h] = raw.scene.size;
    if w == 0 || h == 0 || w > MAX_CANVAS_SIDE || h > MAX_CANVAS_SIDE {
        return Err(ctx.key(
            "scene.size",
            format!("{w} x {h} is not a usable canvas (each side 1..={MAX_CANVAS_SIDE})"),
        ));
    }
    if raw.scene.fps == 0 || raw.scene.fps > 240 {
        return Err(ctx.key("scene.fps", "must be between 1 and 240"));
    }
    let background = raw
        .scene
        .background
        .as_deref()
        .map(|p| ctx.picture("scene.background", p))
        .transpose()?;
    let background_color = match raw.scene.background_color.as_deref() {
        Some(c) => {
            let [r, g, b, a] = parse_color(c).ok_or_else(|| {
                ctx.key(
                    "scene.background_color",
                    format!("`{c}` is not a colour (#rrggbb or #rrggbbaa)"),
                )
            })?;
            [r, g, b, a]
        }
        None => [0, 0, 0, 0],
    };

    if raw.actor.len() > MAX_ACTORS {
        return Err(ctx.key(
            "actor",
            format!(
                "{} actors; a scene has at most {MAX_ACTORS} (each costs preparation time and \
                 memory)",
                raw.actor.len()
            ),
        ));
    }
    let mut actors = Vec::with_capacity(raw.actor.len());
    for (i, a) in raw.actor.iter().enumerate() {
        let key = format!("actor[{i}]");
        if a.name.trim().is_empty() {
            return Err(ctx.key(format!("{key}.name"), "must not be empty"));
        }
        if actors.iter().any(|b: &Actor| b.name == a.name) {
            return Err(ctx.key(
                format!("{key}.name"),
                format!("another actor is already named `{}`", a.name),
            ));
        }
        actors.push(ctx.actor(&key, a)?);
    }
    if actors.is_empty() && background.is_none() {
        return Err(ctx.key(
            "actor",
            "the scene has neither actors nor a background: nothing to show",
        ));
    }
    Ok(Scene {
        path: path.to_path_buf(),
        size: [w, h],
        fps: raw.scene.fps,
        seed: raw.scene.seed,
        background,
        background_color,
        actors,
    })
}

impl Ctx<'_> {
    fn actor(&self, key: &str, a: &RawActor) -> Result<Actor, InputError> {
        let scale = a.scale.unwrap_or(1.0);
        if !(scale.is_finite() && scale > 0.0 && scale <= 64.0) {
            return Err(self.key(format!("{key}.scale"), "must be a number in (0, 64]"));
        }
        self.coordinates(&format!("{key}.at"), a.at)?;
        let kind = match (&a.poses, &a.picture) {
            (Some(_), Some(_)) => {
                return Err(self.key(
                    key,
                    "give either `poses` (a character) or `picture` (a prop), not both",
                ));
            }
            (None, None) => {
                return Err(self.key(
                    key,
                    "needs `poses = [A, B, ...]` (a character) or `picture = ...` (a prop)",
                ));
            }
            (Some(poses), None) => ActorKind::Character(self.character(key, a, poses)?),
            (None, Some(picture)) => ActorKind::Prop(self.prop(key, a, picture)?),
        };
        Ok(Actor {
            name: a.name.clone(),
            at: Vec2::from(a.at),
            scale,
            kind,
        })
    }

    fn prop(&self, key: &str, a: &RawActor, picture: &str) -> Result<Prop, InputError> {
        for (field, present) in [
            ("labels", a.labels.is_some()),
            ("components", a.components.is_some()),
            ("layers", a.layers.is_some()),
            ("skeleton", a.skeleton.is_some()),
            ("period", a.period.is_some()),
            ("variation", a.variation.is_some()),
            ("overshoot", a.overshoot.is_some()),
            ("path", a.path.is_some()),
            ("correspondence", a.correspondence.is_some()),
            ("cycle", a.cycle.is_some()),
        ] {
            if present {
                return Err(self.key(
                    format!("{key}.{field}"),
                    "only characters (actors with `poses`) take this key",
                ));
            }
        }
        let sway = match &a.sway {
            None => None,
            Some(s) => {
                let skey = format!("{key}.sway");
                let amplitude_deg = s.amplitude_deg.unwrap_or(6.0);
                let length_m = s.length_m.unwrap_or(1.0);
                let damping = s.damping.unwrap_or(0.1);
                // The pendulum's own check, which retargets use too: one set of ranges.
                let settings = SwaySettings {
                    amplitude_rad: amplitude_deg.to_radians(),
                    length_m,
                    damping_per_s: damping,
                    ..SwaySettings::default()
                };
                settings.validate().map_err(|e| {
                    let (name, problem) = e.key_and_problem();
                    self.key(format!("{skey}.{name}"), problem)
                })?;
                self.coordinates(&format!("{skey}.pivot"), s.pivot)?;
                Some(SwaySpec {
                    pivot: Vec2::from(s.pivot),
                    amplitude_deg,
                    length_m,
                    damping,
                })
            }
        };
        let matte = a
            .matte
            .as_ref()
            .map(|m| self.matte(key, m, false))
            .transpose()?;
        Ok(Prop {
            picture: self.picture(&format!("{key}.picture"), picture)?,
            sway,
            matte,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_scene::{GOOD, error_of, scene_dir, write_png};
    use super::super::{CorrespondenceMode, SkeletonTemplate};
    use super::*;

    #[test]
    fn a_good_scene_parses_with_defaults() {
        let d = scene_dir();
        write_png(&d.path().join("a.png"));
        write_png(&d.path().join("b.png"));
        let s = parse(&d.path().join("scene.toml"), GOOD).unwrap();
        assert_eq!(s.size, [320, 200]);
        assert_eq!(s.fps, 30);
        assert_eq!(s.background_color, [0x10, 0x20, 0x30, 255]);
        let ActorKind::Character(c) = &s.actors[0].kind else {
            panic!("a character")
        };
        assert_eq!(c.layers, vec![vec![0]]);
        assert_eq!(c.correspondence, CorrespondenceMode::Automatic);
        assert_eq!(c.period, 1.5);
    }

    #[test]
    fn unknown_keys_are_named() {
        let e = error_of(&GOOD.replace("period = 1.5", "perod = 1.5"));
        assert!(e.contains("unknown field `perod`"), "{e}");
        assert!(e.contains("scene.toml"), "{e}");
    }

    #[test]
    fn paths_may_not_leave_the_folder() {
        let e = error_of(&GOOD.replace("\"b.png\"", "\"../b.png\""));
        assert!(e.contains("actor[0].poses[1]"), "{e}");
        assert!(e.contains("leaves the scene's folder"), "{e}");
        let e = error_of(&GOOD.replace("\"b.png\"", "\"/etc/passwd\""));
        assert!(e.contains("absolute"), "{e}");
    }

    #[test]
    fn missing_pictures_are_named() {
        let e = error_of(&GOOD.replace("\"b.png\"", "\"nope.png\""));
        assert!(
            e.contains("actor[0].poses[1]") && e.contains("nope.png"),
            "{e}"
        );
    }

    #[test]
    fn matte_keys_are_checked() {
        let prop = "[scene]\nsize = [64, 64]\n[[actor]]\nname = \"tree\"\npicture = \"a.png\"\nat = [0, 0]\n";
        let d = scene_dir();
        write_png(&d.path().join("a.png"));
        let ok = parse(
            &d.path().join("scene.toml"),
            &format!("{prop}matte = {{ rect = [1, 2, 30, 40], components = [0, 3] }}\n"),
        )
        .unwrap();
        let ActorKind::Prop(p) = &ok.actors[0].kind else {
            panic!("a prop")
        };
        let spec = p.matte.as_ref().unwrap();
        assert_eq!(
            (spec.rect, spec.components.as_slice()),
            (Some([1, 2, 30, 40]), &[0, 3][..])
        );
        let e = error_of(&format!("{prop}matte = {{ rect = [1, 2, 2, 40] }}\n"));
        assert!(
            e.contains("actor[0].matte.rect") && e.contains("too small"),
            "{e}"
        );
        let e = error_of(&format!("{prop}matte = {{ skeleton = \"biped\" }}\n"));
        assert!(
            e.contains("actor[0].matte.skeleton") && e.contains("characters"),
            "{e}"
        );
        let e = error_of(&format!("{prop}matte = {{ rectangle = [1, 2, 3, 4] }}\n"));
        assert!(e.contains("unknown field `rectangle`"), "{e}");
        // Characters: a template by name, no component selection.
        let e = error_of(&format!("{GOOD}matte = {{ skeleton = \"octopus\" }}\n"));
        assert!(e.contains("octopus") && e.contains("biped"), "{e}");
        let e = error_of(&format!("{GOOD}matte = {{ components = [1] }}\n"));
        assert!(e.contains("label images"), "{e}");
        let d = scene_dir();
        write_png(&d.path().join("a.png"));
        write_png(&d.path().join("b.png"));
        let s = parse(
            &d.path().join("scene.toml"),
            &format!("{GOOD}matte = {{ skeleton = \"biped\" }}\n"),
        )
        .unwrap();
        let ActorKind::Character(c) = &s.actors[0].kind else {
            panic!("a character")
        };
        assert_eq!(c.correspondence, CorrespondenceMode::Skeleton);
        assert_eq!(
            c.matte.as_ref().unwrap().skeleton,
            Some(SkeletonTemplate::Biped)
        );
    }
}
