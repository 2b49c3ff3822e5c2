//! From scene text to a validated [`Scene`]: parse, check every value, resolve every path.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::Vec2;

use super::SkeletonTemplate;
use super::format::{RawActor, RawMatte, RawScene, RawSkeleton};
use super::{
    Actor, ActorKind, Character, CorrespondenceMode, Cycle, MatteSpec, Prop, Scene, SkeletonSpec,
    SwaySpec,
};
use crate::error::InputError;
use crate::trajectory::SwaySettings;

/// How far past pose A or B a forecast phase may go unless the scene says otherwise.
pub const DEFAULT_OVERSHOOT: f64 = 0.05;

/// The most overshoot a scene may ask for: beyond half the way again the extrapolated
/// key-motions stop looking like the character.
pub const MAX_OVERSHOOT: f64 = 0.5;

/// The largest canvas side we accept (a 16K wall is still inside).
const MAX_CANVAS_SIDE: u32 = 16_384;

/// The most actors a scene may have: preparing one takes tens of milliseconds and a few
/// megabytes, so 256 is a few seconds and about a gigabyte.
pub const MAX_ACTORS: usize = 256;

/// The most key poses a character may have: each step between two of them is prepared
/// like a two-pose character (tens of milliseconds, a few megabytes, and a fit of its own),
/// and 64 is longer than any drawn cycle (a walk is 8 to 12, a run 6 to 8).
pub const MAX_POSES: usize = 64;

/// The farthest a position in pixels (an actor's place, a joint, a pivot) may be from the
/// origin: four times the largest canvas or picture side.
pub const MAX_COORDINATE: f32 = 65_536.0;

/// Reads and validates the scene file at `path`.
pub fn load(path: &Path) -> Result<Scene, InputError> {
    let text = crate::input_file::read_text(path)?;
    parse(path, &text)
}

/// Validates scene text as if it were read from `path` (paths resolve against its folder).
pub fn parse(path: &Path, text: &str) -> Result<Scene, InputError> {
    let raw: RawScene = toml::from_str(text)
        .map_err(|e| crate::toml_error::input_error(path, text, &e, "scene TOML"))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let ctx = Ctx { path, dir };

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

struct Ctx<'a> {
    path: &'a Path,
    dir: &'a Path,
}

impl Ctx<'_> {
    fn key(&self, key: impl Into<String>, what: impl Into<String>) -> InputError {
        InputError::key(self.path, key, what)
    }

    /// Resolves a picture path: relative, inside the scene folder, a regular file.
    fn picture(&self, key: &str, rel: &str) -> Result<PathBuf, InputError> {
        crate::input_file::resolve_inside(self.dir, rel, "pictures")
            .map_err(|what| self.key(key, what))
    }

    /// A position in pixels: finite and within [`MAX_COORDINATE`] of the origin, so every
    /// later stage (correspondences, the fit, the sway) computes with ordinary numbers.
    fn coordinates(&self, key: &str, p: [f32; 2]) -> Result<(), InputError> {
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

    fn character(
        &self,
        key: &str,
        a: &RawActor,
        poses: &[String],
    ) -> Result<Character, InputError> {
        if a.sway.is_some() {
            return Err(self.key(
                format!("{key}.sway"),
                "only props (actors with `picture`) sway",
            ));
        }
        if !(2..=MAX_POSES).contains(&poses.len()) {
            return Err(self.key(
                format!("{key}.poses"),
                format!(
                    "needs two to {MAX_POSES} pictures (the key poses in order), found {}",
                    poses.len()
                ),
            ));
        }
        let poses = poses
            .iter()
            .enumerate()
            .map(|(i, p)| self.picture(&format!("{key}.poses[{i}]"), p))
            .collect::<Result<Vec<_>, _>>()?;
        let cycle = match a.cycle.as_deref() {
            None => Cycle::PingPong,
            Some(name) => Cycle::parse(name).ok_or_else(|| {
                self.key(
                    format!("{key}.cycle"),
                    format!("`{name}` is not a cycle (use \"pingpong\" or \"loop\")"),
                )
            })?,
        };
        let labels = match &a.labels {
            None => None,
            Some(l) if l.len() != poses.len() => {
                return Err(self.key(
                    format!("{key}.labels"),
                    format!(
                        "needs one label image per pose ({}), found {}",
                        poses.len(),
                        l.len()
                    ),
                ));
            }
            Some(l) => Some(
                l.iter()
                    .enumerate()
                    .map(|(i, p)| self.picture(&format!("{key}.labels[{i}]"), p))
                    .collect::<Result<Vec<_>, _>>()?,
            ),
        };
        let components = match (&labels, &a.components) {
            (Some(_), None) => {
                return Err(self.key(
                    format!("{key}.components"),
                    "label images need `components = { name = \"#rrggbb\", ... }`",
                ));
            }
            (None, Some(_)) => {
                return Err(self.key(
                    format!("{key}.components"),
                    "components need label images (`labels = [A, B, ...]`, one per pose)",
                ));
            }
            (None, None) => Vec::new(),
            (Some(_), Some(map)) => self.components(key, map)?,
        };
        let names: Vec<&str> = if components.is_empty() {
            vec!["all"]
        } else {
            components.iter().map(|(n, _)| n.as_str()).collect()
        };
        let layers = match &a.layers {
            None => vec![(0..names.len()).collect()],
            Some(layers) => self.layers(key, layers, &names)?,
        };
        let skeleton = a
            .skeleton
            .as_ref()
            .map(|s| self.skeleton(key, s, &names))
            .transpose()?;
        let matte = a
            .matte
            .as_ref()
            .map(|m| self.matte(key, m, true))
            .transpose()?;
        if skeleton.is_some() && matte.as_ref().is_some_and(|m| m.skeleton.is_some()) {
            return Err(self.key(
                format!("{key}.matte.skeleton"),
                "the actor already has an `[actor.skeleton]` table; give one or the other",
            ));
        }
        let auto_skeleton = matte.as_ref().is_some_and(|m| m.skeleton.is_some());
        if (skeleton.is_some() || auto_skeleton) && poses.len() > 2 {
            let what = if auto_skeleton {
                "matte.skeleton"
            } else {
                "skeleton"
            };
            return Err(self.key(
                format!("{key}.{what}"),
                format!(
                    "a skeleton gives joints in two poses; this character has {} (leave the \
                     skeleton out: its steps find their correspondences automatically)",
                    poses.len()
                ),
            ));
        }
        let has_skeleton = skeleton.is_some() || auto_skeleton;
        let correspondence = match a.correspondence.as_deref() {
            None if has_skeleton => CorrespondenceMode::Skeleton,
            None | Some("auto") => CorrespondenceMode::Automatic,
            Some("skeleton") if has_skeleton => CorrespondenceMode::Skeleton,
            Some("skeleton") => {
                return Err(self.key(
                    format!("{key}.correspondence"),
                    "`skeleton` needs a `[actor.skeleton]` table or `matte.skeleton`",
                ));
            }
            Some(other) => {
                return Err(self.key(
                    format!("{key}.correspondence"),
                    format!("`{other}` is not a mode (use \"auto\" or \"skeleton\")"),
                ));
            }
        };
        let period = a.period.unwrap_or(1.0);
        if !(period.is_finite() && (0.05..=3600.0).contains(&period)) {
            return Err(self.key(
                format!("{key}.period"),
                "must be between 0.05 and 3600 seconds",
            ));
        }
        let variation = a.variation.unwrap_or(0.0);
        if !(variation.is_finite() && (0.0..=1.0).contains(&variation)) {
            return Err(self.key(
                format!("{key}.variation"),
                format!(
                    "{variation}: must be between 0 (the exact cycle) and 1 (the fitted innovations)"
                ),
            ));
        }
        let overshoot = a.overshoot.unwrap_or(DEFAULT_OVERSHOOT);
        if !(overshoot.is_finite() && (0.0..=MAX_OVERSHOOT).contains(&overshoot)) {
            return Err(self.key(
                format!("{key}.overshoot"),
                format!(
                    "{overshoot}: must be between 0 and {MAX_OVERSHOOT} (a share of the way from pose A to pose B)"
                ),
            ));
        }
        let path = a
            .path
            .as_ref()
            .map(|p| super::retarget_file::parse_path(self.path, &format!("{key}.path"), p))
            .transpose()?
            .map(Box::new);
        Ok(Character {
            poses,
            cycle,
            labels,
            components,
            layers,
            skeleton,
            period,
            variation,
            overshoot,
            path,
            correspondence,
            matte,
        })
    }

    /// The actor's `matte` table; `character` says whether the actor has two poses.
    fn matte(&self, key: &str, m: &RawMatte, character: bool) -> Result<MatteSpec, InputError> {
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

    fn components(
        &self,
        key: &str,
        map: &BTreeMap<String, String>,
    ) -> Result<Vec<(String, [u8; 3])>, InputError> {
        if map.is_empty() {
            return Err(self.key(format!("{key}.components"), "is empty"));
        }
        let mut out: Vec<(String, [u8; 3])> = Vec::with_capacity(map.len());
        for (name, colour) in map {
            let ckey = format!("{key}.components.{name}");
            let [r, g, b, a] = parse_color(colour)
                .ok_or_else(|| self.key(&ckey, format!("`{colour}` is not a colour (#rrggbb)")))?;
            if a != 255 {
                return Err(self.key(&ckey, "label colours are opaque (#rrggbb)"));
            }
            if let Some((other, _)) = out.iter().find(|(_, c)| *c == [r, g, b]) {
                return Err(self.key(&ckey, format!("same colour as component `{other}`")));
            }
            out.push((name.clone(), [r, g, b]));
        }
        Ok(out)
    }

    fn layers(
        &self,
        key: &str,
        layers: &[Vec<String>],
        names: &[&str],
    ) -> Result<Vec<Vec<usize>>, InputError> {
        let mut seen = vec![false; names.len()];
        let mut out = Vec::with_capacity(layers.len());
        for (li, layer) in layers.iter().enumerate() {
            let lkey = format!("{key}.layers[{li}]");
            if layer.is_empty() {
                return Err(self.key(lkey, "a layer needs at least one component"));
            }
            let mut idx = Vec::with_capacity(layer.len());
            for name in layer {
                let Some(i) = names.iter().position(|n| n == name) else {
                    return Err(self.key(
                        &lkey,
                        format!("no component `{name}` (known: {})", names.join(", ")),
                    ));
                };
                if std::mem::replace(&mut seen[i], true) {
                    return Err(self.key(&lkey, format!("component `{name}` is in two layers")));
                }
                idx.push(i);
            }
            out.push(idx);
        }
        if let Some(i) = seen.iter().position(|s| !s) {
            return Err(self.key(
                format!("{key}.layers"),
                format!("component `{}` is in no layer", names[i]),
            ));
        }
        Ok(out)
    }

    fn skeleton(
        &self,
        key: &str,
        s: &RawSkeleton,
        names: &[&str],
    ) -> Result<SkeletonSpec, InputError> {
        let skey = format!("{key}.skeleton");
        if s.joints.is_empty() || s.bones.is_empty() {
            return Err(self.key(&skey, "needs `joints` and at least one bone in `bones`"));
        }
        let joints: Vec<(String, [Vec2; 2])> = s
            .joints
            .iter()
            .map(|(n, [a, b])| (n.clone(), [Vec2::from(*a), Vec2::from(*b)]))
            .collect();
        for (n, [a, b]) in &joints {
            for p in [a, b] {
                self.coordinates(&format!("{skey}.joints.{n}"), p.to_array())?;
            }
        }
        let joint = |name: &str, bkey: &str| {
            joints.iter().position(|(n, _)| n == name).ok_or_else(|| {
                self.key(
                    bkey,
                    format!("bone names joint `{name}`, which is not in `joints`"),
                )
            })
        };
        let mut bones = Vec::with_capacity(s.bones.len());
        for (bi, [ja, jb]) in s.bones.iter().enumerate() {
            let bkey = format!("{skey}.bones[{bi}]");
            let (a, b) = (joint(ja, &bkey)?, joint(jb, &bkey)?);
            for pose in 0..2 {
                if joints[a].1[pose].distance(joints[b].1[pose]) < 1e-3 {
                    return Err(self.key(
                        &bkey,
                        format!(
                            "bone `{ja}-{jb}` has zero length in pose {}",
                            ["A", "B"][pose]
                        ),
                    ));
                }
            }
            bones.push([a, b]);
        }
        let mut attach = Vec::with_capacity(s.attach.len());
        for (comp, bone) in &s.attach {
            let akey = format!("{skey}.attach.{comp}");
            let Some(ci) = names.iter().position(|n| n == comp) else {
                return Err(self.key(
                    &akey,
                    format!("no component `{comp}` (known: {})", names.join(", ")),
                ));
            };
            let Some((ja, jb)) = bone.split_once('-') else {
                return Err(self.key(&akey, "name a bone as `joint-joint`"));
            };
            let (a, b) = (joint(ja, &akey)?, joint(jb, &akey)?);
            let Some(bi) = bones
                .iter()
                .position(|&[x, y]| [x, y] == [a, b] || [x, y] == [b, a])
            else {
                return Err(self.key(&akey, format!("`{bone}` is not one of the bones")));
            };
            attach.push((ci, bi));
        }
        Ok(SkeletonSpec {
            joints,
            bones,
            attach,
        })
    }
}

/// `#rrggbb` or `#rrggbbaa` to straight RGBA.
fn parse_color(s: &str) -> Option<[u8; 4]> {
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

    fn scene_dir() -> testkit::TempDir {
        testkit::TempDir::new("scene").unwrap()
    }

    fn write_png(path: &Path) {
        image::save_buffer(path, &[255u8; 4 * 4], 2, 2, image::ColorType::Rgba8).unwrap();
    }

    const GOOD: &str = r##"
[scene]
size = [320, 200]
background_color = "#102030"

[[actor]]
name = "robot"
poses = ["a.png", "b.png"]
at = [10, 20]
period = 1.5
"##;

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
    fn a_pose_sequence_parses_with_its_cycle() {
        let d = scene_dir();
        for name in ["a.png", "b.png", "c.png"] {
            write_png(&d.path().join(name));
        }
        let three = GOOD.replace(
            "[\"a.png\", \"b.png\"]",
            "[\"a.png\", \"b.png\", \"c.png\"]",
        );
        let character = |text: &str| match parse(&d.path().join("scene.toml"), text) {
            Ok(s) => match s.actors[0].kind.clone() {
                ActorKind::Character(c) => c,
                ActorKind::Prop(_) => panic!("a character"),
            },
            Err(e) => panic!("{e}"),
        };
        let c = character(&three);
        assert_eq!(c.poses.len(), 3);
        assert!(c.poses[2].ends_with("c.png"));
        assert_eq!(c.cycle, Cycle::PingPong, "there and back unless told");
        let round = character(&three.replace("period = 1.5", "period = 1.5\ncycle = \"loop\""));
        assert_eq!(round.cycle, Cycle::Loop);
        assert_eq!(Cycle::Loop.pairs(3), vec![[0, 1], [1, 2], [2, 0]]);
        assert_eq!(Cycle::PingPong.pairs(3), vec![[0, 1], [1, 2]]);
        assert_eq!(
            Cycle::PingPong.pairs(2),
            vec![[0, 1]],
            "two poses: today's pair"
        );
    }

    #[test]
    fn pose_sequence_mistakes_are_named() {
        let e = error_of(&GOOD.replace("[\"a.png\", \"b.png\"]", "[\"a.png\"]"));
        assert!(e.contains("actor[0].poses") && e.contains("found 1"), "{e}");
        let many = format!("[{}]", vec!["\"a.png\""; MAX_POSES + 1].join(", "));
        let e = error_of(&GOOD.replace("[\"a.png\", \"b.png\"]", &many));
        assert!(e.contains("two to 64"), "{e}");
        let e = error_of(&GOOD.replace("period = 1.5", "cycle = \"round\""));
        assert!(e.contains("actor[0].cycle") && e.contains("`round`"), "{e}");
        let e = error_of(&GOOD.replace(
            "[\"a.png\", \"b.png\"]",
            "[\"a.png\", \"b.png\", \"a.png\"]\nlabels = [\"a.png\", \"b.png\"]\ncomponents = { body = \"#ffffff\" }",
        ));
        assert!(
            e.contains("actor[0].labels") && e.contains("one label image per pose (3)"),
            "{e}"
        );
        let three_with_skeleton = format!(
            "{}\n[actor.skeleton]\njoints = {{ hip = [[1, 2], [1, 2]], knee = [[1, 5], [1, 9]] }}\nbones = [[\"hip\", \"knee\"]]\n",
            GOOD.replace(
                "[\"a.png\", \"b.png\"]",
                "[\"a.png\", \"b.png\", \"a.png\"]"
            )
        );
        let e = error_of(&three_with_skeleton);
        assert!(
            e.contains("actor[0].skeleton") && e.contains("has 3"),
            "{e}"
        );
    }

    fn error_of(text: &str) -> String {
        let d = scene_dir();
        write_png(&d.path().join("a.png"));
        write_png(&d.path().join("b.png"));
        parse(&d.path().join("scene.toml"), text)
            .unwrap_err()
            .to_string()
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
    fn skeleton_values_are_checked() {
        let with_skel = format!(
            "{GOOD}\n[actor.skeleton]\njoints = {{ hip = [[1, 2], [1, 2]], knee = [[1, nan], [1, 9]] }}\nbones = [[\"hip\", \"knee\"]]\n"
        );
        let e = error_of(&with_skel);
        assert!(e.contains("actor[0].skeleton.joints.knee"), "{e}");
        assert!(e.contains("NaN"), "{e}");
        let bad_bone = with_skel
            .replace("nan", "5")
            .replace("[\"hip\", \"knee\"]", "[\"hip\", \"ankle\"]");
        let e = error_of(&bad_bone);
        assert!(e.contains("ankle"), "{e}");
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

    #[test]
    fn colours_parse() {
        assert_eq!(parse_color("#ff8000"), Some([255, 128, 0, 255]));
        assert_eq!(parse_color("#ff800080"), Some([255, 128, 0, 128]));
        assert_eq!(parse_color("ff8000"), None);
        assert_eq!(parse_color("#ff80"), None);
    }
}
