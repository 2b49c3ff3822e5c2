//! A character's keys, validated: its key poses and how they cycle, its parts (label
//! images, components, layers), its skeleton, and its timing. The rest of the scene is
//! checked in [`super::load`], what every actor shares in [`super::checks`].

use std::collections::BTreeMap;

use glam::Vec2;

use super::checks::{Ctx, parse_color};
use super::format::{RawActor, RawSkeleton};
use super::{Character, CorrespondenceMode, Cycle, SkeletonSpec};
use crate::error::InputError;

/// How far past pose A or B a forecast phase may go unless the scene says otherwise.
pub const DEFAULT_OVERSHOOT: f64 = 0.05;

/// The most overshoot a scene may ask for: beyond half the way again the extrapolated
/// key-motions stop looking like the character.
pub const MAX_OVERSHOOT: f64 = 0.5;

/// The most key poses a character may have: each step between two of them is prepared
/// like a two-pose character (tens of milliseconds, a few megabytes, and a fit of its own),
/// and 64 is longer than any drawn cycle (a walk is 8 to 12, a run 6 to 8).
pub const MAX_POSES: usize = 64;

impl Ctx<'_> {
    /// A character's keys: its poses and cycle, label images and components, layers,
    /// skeleton or matte template, correspondence mode and timing.
    pub(super) fn character(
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

    /// The `components` table: names to distinct opaque label colours.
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

    /// The `layers` list: every component in exactly one layer, in painter's order.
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

    /// The `[actor.skeleton]` table: joints in both poses, bones of non-zero length, and
    /// which component hangs on which bone.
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

#[cfg(test)]
mod tests {
    use super::super::parse;
    use super::super::test_scene::{GOOD, error_of, scene_dir, write_png};
    use super::*;
    use crate::scene::ActorKind;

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
}
