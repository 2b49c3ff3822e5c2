//! The scene file as the editor changes it: a format-preserving TOML document
//! (`toml_edit`), so every comment, the key order and the spacing the user wrote survive
//! an edit; only the value that changed is rewritten, keeping the comment after it.
//!
//! Every change is validated before it is saved (the text it would write is parsed as
//! `play` parses it, plus a check the caller gives: the motions), and saved atomically
//! (temporary file + rename), so a player watching the file reloads each save once and
//! never sees half of one. Undo and redo step through the texts saved in this session.
//!
//! Another program may change the file meanwhile (a text editor, a second `edit`): every
//! save first reads the file, and when it is not what this document last saved it takes
//! the file as it is now (if it validates) and applies the change to that, so nothing
//! written elsewhere is lost; undo then starts from there. A file changed into something
//! that does not validate (half-way through someone's edit) is never written over.

use std::path::{Path, PathBuf};

use glam::Vec2;
use toml_edit::{DocumentMut, Item, TableLike, Value};

use crate::error::InputError;
use crate::scene::{self, Scene};

use super::skeleton_table::add_found_skeleton;
use crate::atomic_file::write_atomically;

/// A value of a prop's sway the editor changes by keys.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SwayKey {
    /// `amplitude_deg`: how far it swings, degrees.
    Amplitude,
    /// `length_m`: the pendulum's length, metres (longer swings slower).
    Length,
    /// `damping`: per second.
    Damping,
}

impl SwayKey {
    /// The key in the scene file's `sway` table.
    pub fn key(self) -> &'static str {
        match self {
            SwayKey::Amplitude => "amplitude_deg",
            SwayKey::Length => "length_m",
            SwayKey::Damping => "damping",
        }
    }

    /// The value of this key in `sway`.
    pub fn of(self, sway: &scene::SwaySpec) -> f64 {
        match self {
            SwayKey::Amplitude => sway.amplitude_deg,
            SwayKey::Length => sway.length_m,
            SwayKey::Damping => sway.damping,
        }
    }
}

/// One change to one actor, in the units of the scene file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Edit {
    /// Its `at` (canvas pixels, written as whole numbers).
    At(usize, Vec2),
    /// Its `scale` (written with two decimals).
    Scale(usize, f32),
    /// A prop's `sway.pivot` (picture pixels, whole numbers).
    Pivot(usize, Vec2),
    /// One of a prop's sway values.
    Sway(usize, SwayKey, f64),
    /// A character's skeleton joint (index into its sorted joints) in pose A (0) or pose B
    /// (1), in that pose's picture pixels (whole numbers).
    Joint {
        /// The character.
        actor: usize,
        /// The joint, as [`crate::scene::SkeletonSpec::joints`] orders them.
        joint: usize,
        /// 0: pose A, 1: pose B.
        pose: usize,
        /// The new position.
        at: Vec2,
    },
    /// The rectangle of an actor's automatic matte (`matte.rect`, `x, y, w, h` in picture
    /// pixels); adds `matte = { rect = [...] }` when the actor has no matte yet.
    MatteRect(usize, [u32; 4]),
}

impl Edit {
    /// The actor it changes.
    pub fn actor(self) -> usize {
        match self {
            Edit::At(i, _)
            | Edit::Scale(i, _)
            | Edit::Pivot(i, _)
            | Edit::Sway(i, _, _)
            | Edit::Joint { actor: i, .. }
            | Edit::MatteRect(i, _) => i,
        }
    }

    /// Whether the change needs the actor's pictures prepared again (a new matte, new
    /// correspondences), not just drawn with other parameters.
    pub fn prepares(self) -> bool {
        matches!(self, Edit::Joint { .. } | Edit::MatteRect(..))
    }
}

/// A scene file open for editing: its document, the scene it validates to, and the texts
/// to undo to and redo.
#[derive(Debug)]
pub struct SceneDocument {
    path: PathBuf,
    doc: DocumentMut,
    text: String,
    scene: Scene,
    undo: Vec<String>,
    redo: Vec<String>,
    /// How many times the file was found changed by another program and taken as it was.
    outside_changes: u64,
    /// The rig found for a character the file gives no `[actor.skeleton]` (the actor and
    /// its skeleton): a joint edit on that actor writes it whole, with the joint moved.
    found: Option<(usize, scene::SkeletonSpec)>,
}

/// A number as the scene file writes it: whole numbers without a fraction, others rounded
/// to `decimals` places.
fn number(v: f64, decimals: i32) -> Value {
    let k = 10f64.powi(decimals);
    let r = (v * k).round() / k;
    if r.fract() == 0.0 && r.abs() < 1e15 {
        Value::from(r as i64)
    } else {
        Value::from(r)
    }
}

fn pair(p: Vec2) -> Value {
    Value::Array(toml_edit::Array::from_iter([
        number(p.x as f64, 0),
        number(p.y as f64, 0),
    ]))
}

/// Sets `key` of `table` to `value`, keeping the old value's surrounding spaces and
/// trailing comment, or adds the key when it is absent.
fn set(table: &mut dyn TableLike, key: &str, mut value: Value) {
    match table.get_mut(key) {
        Some(Item::Value(old)) => {
            *value.decor_mut() = old.decor().clone();
            *old = value;
        }
        _ => {
            table.insert(key, Item::Value(value));
        }
    }
}

/// Sets `matte.rect` of an actor's table, adding `matte = { rect = [...] }` when absent.
fn set_matte_rect(table: &mut dyn TableLike, rect: [u32; 4]) {
    let value = Value::Array(toml_edit::Array::from_iter(
        rect.map(|v| Value::from(i64::from(v))),
    ));
    match table.get_mut("matte").and_then(Item::as_table_like_mut) {
        Some(matte) => set(matte, "rect", value),
        None => {
            let mut matte = toml_edit::InlineTable::new();
            matte.insert("rect", value);
            table.insert("matte", Item::Value(Value::InlineTable(matte)));
        }
    }
}

impl SceneDocument {
    /// Reads the scene file at `path` and validates it as `play` does (errors name the
    /// file and the key).
    pub fn open(path: &Path) -> Result<Self, InputError> {
        let text = crate::input_file::read_text(path)?;
        let scene = scene::parse(path, &text)?;
        let doc = text
            .parse::<DocumentMut>()
            .map_err(|e| InputError::file(path, format!("cannot edit: {e}")))?;
        Ok(SceneDocument {
            path: path.to_path_buf(),
            doc,
            text,
            scene,
            undo: Vec::new(),
            redo: Vec::new(),
            outside_changes: 0,
            found: None,
        })
    }

    /// The scene file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The scene as last saved (or opened).
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The text last saved (or opened).
    pub fn text(&self) -> &str {
        &self.text
    }

    /// How many times the file was found changed by another program (and taken as it
    /// was) before a save.
    pub fn outside_changes(&self) -> u64 {
        self.outside_changes
    }

    /// Takes the file as it is on disk when another program changed it since this
    /// document last read or saved it: it becomes the document (undo and redo start from
    /// it). Errors, with nothing changed, when it cannot be read or does not validate.
    fn adopt_outside_change(&mut self) -> Result<(), InputError> {
        let on_disk = crate::input_file::read_text(&self.path)?;
        if on_disk == self.text {
            return Ok(());
        }
        let not_taken = |e: InputError| {
            InputError::file(
                &self.path,
                format!(
                    "was changed by another program and does not validate now, so the editor \
                     does not write over it ({e})"
                ),
            )
        };
        let scene = scene::parse(&self.path, &on_disk).map_err(not_taken)?;
        let doc = on_disk
            .parse::<DocumentMut>()
            .map_err(|e| InputError::file(&self.path, format!("cannot edit: {e}")))?;
        self.text = on_disk;
        self.doc = doc;
        self.scene = scene;
        self.undo.clear();
        self.redo.clear();
        // A rig found in the file as it was may now belong to another actor, or none.
        self.found = None;
        self.outside_changes += 1;
        Ok(())
    }

    /// Offers the rig found for character `actor` (which the file gives no skeleton): an
    /// [`Edit::Joint`] on it then adds the whole rig as its `[actor.skeleton]`, the joint
    /// moved ([`add_found_skeleton`]). Replaces any rig offered before.
    pub fn offer_found_skeleton(&mut self, actor: usize, skeleton: scene::SkeletonSpec) {
        self.found = Some((actor, skeleton));
    }

    /// Whether there is a save to undo, and one to redo.
    pub fn history(&self) -> (usize, usize) {
        (self.undo.len(), self.redo.len())
    }

    /// The actor table `i` (the `i`th `[[actor]]`).
    fn actor_table<'a>(
        doc: &'a mut DocumentMut,
        path: &Path,
        i: usize,
    ) -> Result<&'a mut dyn TableLike, InputError> {
        let key = format!("actor[{i}]");
        match doc.get_mut("actor") {
            Some(Item::ArrayOfTables(a)) => a
                .get_mut(i)
                .map(|t| t as &mut dyn TableLike)
                .ok_or_else(|| InputError::key(path, key, "no such actor")),
            Some(Item::Value(Value::Array(a))) => a
                .get_mut(i)
                .and_then(Value::as_inline_table_mut)
                .map(|t| t as &mut dyn TableLike)
                .ok_or_else(|| InputError::key(path, key, "no such actor")),
            _ => Err(InputError::key(
                path,
                "actor",
                "the scene has no actors to edit",
            )),
        }
    }

    /// The text `edit` makes of the current document, and the scene it validates to, or
    /// why it does not validate. Changes nothing.
    pub fn preview(&self, edit: Edit) -> Result<(DocumentMut, String, Scene), InputError> {
        let mut doc = self.doc.clone();
        let table = Self::actor_table(&mut doc, &self.path, edit.actor())?;
        let sway = |table: &mut dyn TableLike| -> Result<(), InputError> {
            match table.get_mut("sway") {
                Some(Item::Value(Value::InlineTable(_))) | Some(Item::Table(_)) => Ok(()),
                _ => Err(InputError::key(
                    &self.path,
                    format!("actor[{}].sway", edit.actor()),
                    "this actor does not sway",
                )),
            }
        };
        match edit {
            Edit::Joint {
                actor,
                joint,
                pose,
                at,
            } => self.set_joint(table, actor, joint, pose, at)?,
            Edit::MatteRect(_, rect) => set_matte_rect(table, rect),
            Edit::At(_, at) => set(table, "at", pair(at)),
            Edit::Scale(_, s) => set(table, "scale", number(s as f64, 2)),
            Edit::Pivot(_, p) => {
                sway(table)?;
                let t = table.get_mut("sway").and_then(Item::as_table_like_mut);
                set(t.expect("checked above"), "pivot", pair(p));
            }
            Edit::Sway(_, key, v) => {
                sway(table)?;
                let decimals = if key == SwayKey::Damping { 3 } else { 2 };
                let t = table.get_mut("sway").and_then(Item::as_table_like_mut);
                set(t.expect("checked above"), key.key(), number(v, decimals));
            }
        }
        let text = doc.to_string();
        let scene = scene::parse(&self.path, &text)?;
        Ok((doc, text, scene))
    }

    /// Writes joint `joint` of actor `actor` in `pose` into its `[actor.skeleton]` table.
    fn set_joint(
        &self,
        table: &mut dyn TableLike,
        actor: usize,
        joint: usize,
        pose: usize,
        at: Vec2,
    ) -> Result<(), InputError> {
        let key = format!("actor[{actor}].skeleton");
        let written = match self.scene.actors.get(actor).map(|a| &a.kind) {
            Some(scene::ActorKind::Character(c)) => c.skeleton.as_ref(),
            _ => None,
        };
        if let (None, Some((_, found))) = (written, self.found.as_ref().filter(|f| f.0 == actor))
            && table.get("skeleton").is_none()
            && joint < found.joints.len()
            && pose < 2
        {
            add_found_skeleton(table, found, (joint, pose, at));
            return Ok(());
        }
        let name = written
            .and_then(|s| s.joints.get(joint))
            .map(|(name, _)| name.as_str());
        let (Some(name), Some(poses)) = (
            name,
            table
                .get_mut("skeleton")
                .and_then(Item::as_table_like_mut)
                .and_then(|s| s.get_mut("joints"))
                .and_then(Item::as_table_like_mut),
        ) else {
            return Err(InputError::key(
                &self.path,
                key,
                "this actor has no `[actor.skeleton]` joints to move",
            ));
        };
        let Some(Item::Value(Value::Array(both))) = poses.get_mut(name) else {
            return Err(InputError::key(
                &self.path,
                format!("{key}.joints.{name}"),
                "is not a pair of positions",
            ));
        };
        match both.get_mut(pose) {
            Some(old) => {
                let mut value = pair(at);
                *value.decor_mut() = old.decor().clone();
                *old = value;
                Ok(())
            }
            None => Err(InputError::key(
                &self.path,
                format!("{key}.joints.{name}"),
                "has no position for this pose",
            )),
        }
    }

    /// Applies `edit` when its scene validates and passes `check` too: saves the new text
    /// atomically and makes it undoable. A file another program changed meanwhile is taken
    /// as it is first, and the edit applied to it. On any error the file is not written.
    pub fn apply(
        &mut self,
        edit: Edit,
        check: impl FnOnce(&Scene) -> Result<(), InputError>,
    ) -> Result<&Scene, InputError> {
        self.adopt_outside_change()?;
        let (doc, text, scene) = self.preview(edit)?;
        check(&scene)?;
        if text == self.text {
            return Ok(&self.scene);
        }
        self.save(&text)?;
        self.undo.push(std::mem::replace(&mut self.text, text));
        self.redo.clear();
        self.doc = doc;
        self.scene = scene;
        Ok(&self.scene)
    }

    /// Goes back to the text before the last change (saving it); `None` when there is
    /// nothing to undo.
    pub fn undo(&mut self) -> Option<Result<&Scene, InputError>> {
        let text = self.undo.pop()?;
        Some(self.restore(text, true))
    }

    /// Redoes the change last undone (saving it); `None` when there is nothing to redo.
    pub fn redo(&mut self) -> Option<Result<&Scene, InputError>> {
        let text = self.redo.pop()?;
        Some(self.restore(text, false))
    }

    fn restore(&mut self, text: String, undoing: bool) -> Result<&Scene, InputError> {
        let seen = self.outside_changes;
        if let Err(e) = self.adopt_outside_change() {
            (if undoing {
                &mut self.undo
            } else {
                &mut self.redo
            })
            .push(text);
            return Err(e);
        }
        if self.outside_changes != seen {
            return Err(InputError::file(
                &self.path,
                "was changed by another program: the editor now shows it as it is, and undo \
                 starts from there",
            ));
        }
        let (stack_back, stack_keep) = if undoing {
            (&mut self.undo, &mut self.redo)
        } else {
            (&mut self.redo, &mut self.undo)
        };
        // Texts on the stacks were valid when saved; a picture deleted since may make one
        // invalid now: then it goes back on its stack and nothing changes.
        let parsed = scene::parse(&self.path, &text).and_then(|scene| {
            let doc = text
                .parse::<DocumentMut>()
                .map_err(|e| InputError::file(&self.path, format!("cannot edit: {e}")))?;
            Ok((scene, doc))
        });
        let (scene, doc) = match parsed {
            Ok(v) => v,
            Err(e) => {
                stack_back.push(text);
                return Err(e);
            }
        };
        if let Err(e) = write_atomically(&self.path, text.as_bytes()) {
            stack_back.push(text);
            return Err(InputError::file(&self.path, format!("cannot save: {e}")));
        }
        stack_keep.push(std::mem::replace(&mut self.text, text));
        self.doc = doc;
        self.scene = scene;
        Ok(&self.scene)
    }

    fn save(&self, text: &str) -> Result<(), InputError> {
        write_atomically(&self.path, text.as_bytes())
            .map(drop)
            .map_err(|e| InputError::file(&self.path, format!("cannot save: {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::ActorKind;

    fn demo_copy() -> testkit::TempDir {
        testkit::scene_copy("demo", "document").unwrap()
    }

    #[test]
    fn edits_rewrite_only_their_value_and_keep_every_comment() {
        let dir = demo_copy();
        let file = dir.path().join("scene.toml");
        let original = std::fs::read_to_string(&file).unwrap();
        let mut doc = SceneDocument::open(&file).unwrap();
        doc.apply(Edit::At(2, Vec2::new(236.0, 96.0)), |_| Ok(()))
            .unwrap();
        doc.apply(Edit::Pivot(0, Vec2::new(54.0, 120.0)), |_| Ok(()))
            .unwrap();
        doc.apply(Edit::Sway(0, SwayKey::Amplitude, 8.0), |_| Ok(()))
            .unwrap();
        doc.apply(Edit::Sway(1, SwayKey::Damping, 0.06000000001), |_| Ok(()))
            .unwrap();
        doc.apply(Edit::Scale(2, 1.2345), |_| Ok(())).unwrap();
        let saved = std::fs::read_to_string(&file).unwrap();
        let expected = original
            .replace("at = [196, 96]", "at = [236, 96]")
            .replace(
                "pivot = [64, 128], amplitude_deg = 5,",
                "pivot = [54, 120], amplitude_deg = 8,",
            )
            .replace(
                "amplitude_deg = 9, length_m = 0.6, damping = 0.05",
                "amplitude_deg = 9, length_m = 0.6, damping = 0.06",
            )
            .replace("scale = 1.15", "scale = 1.23");
        assert_eq!(saved, expected);
        let scene = crate::scene::load(&file).unwrap();
        assert_eq!(scene.actors[2].at, Vec2::new(236.0, 96.0));
        // Undo twice, redo once: the file follows.
        doc.undo().unwrap().unwrap();
        doc.undo().unwrap().unwrap();
        doc.redo().unwrap().unwrap();
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(
            text.contains("damping = 0.06") && text.contains("scale = 1.15"),
            "{text}"
        );
        assert_eq!(doc.history(), (4, 1));
    }

    #[test]
    fn a_value_that_does_not_validate_is_not_saved() {
        let dir = demo_copy();
        let file = dir.path().join("scene.toml");
        let original = std::fs::read_to_string(&file).unwrap();
        let mut doc = SceneDocument::open(&file).unwrap();
        let err = doc
            .apply(Edit::Scale(2, 0.0), |_| Ok(()))
            .unwrap_err()
            .to_string();
        assert!(err.contains("actor[2].scale"), "{err}");
        let err = doc
            .apply(Edit::Sway(0, SwayKey::Damping, -1.0), |_| {
                Err(InputError::key(
                    &file,
                    "actor[0].sway",
                    "damping must be positive",
                ))
            })
            .unwrap_err()
            .to_string();
        assert!(err.contains("damping"), "{err}");
        let err = doc
            .apply(Edit::Pivot(2, Vec2::ZERO), |_| Ok(()))
            .unwrap_err()
            .to_string();
        assert!(err.contains("does not sway"), "{err}");
        assert_eq!(std::fs::read_to_string(&file).unwrap(), original);
        assert_eq!(doc.history(), (0, 0));
        assert!(doc.undo().is_none());
    }

    #[test]
    fn joints_and_matte_rectangles_are_written_in_place_or_added() {
        let dir = demo_copy();
        let file = dir.path().join("scene.toml");
        let original = std::fs::read_to_string(&file).unwrap()
            + "[actor.skeleton]   # the robot's bones\n\
               joints = { neck = [[48, 40], [50, 40]], hip = [[48, 84], [50, 84]] }   # A, B\n\
               bones = [[\"neck\", \"hip\"]]\n";
        std::fs::write(&file, &original).unwrap();
        let mut doc = SceneDocument::open(&file).unwrap();
        // Joints sort by name: hip is 0, neck is 1.
        let joint = |joint, pose, x, y| Edit::Joint {
            actor: 2,
            joint,
            pose,
            at: Vec2::new(x, y),
        };
        doc.apply(joint(1, 1, 52.0, 38.0), |_| Ok(())).unwrap();
        doc.apply(joint(0, 0, 47.4, 90.6), |_| Ok(())).unwrap();
        doc.apply(Edit::MatteRect(0, [4, 5, 60, 70]), |_| Ok(()))
            .unwrap();
        let saved = std::fs::read_to_string(&file).unwrap();
        let expected = original
            .replace(
                "neck = [[48, 40], [50, 40]], hip = [[48, 84], [50, 84]] }",
                "neck = [[48, 40], [52, 38]], hip = [[47, 91], [50, 84]] }",
            )
            .replace(
                "sway = { pivot = [64, 128], amplitude_deg = 5, length_m = 1.5, damping = 0.05 }\n",
                "sway = { pivot = [64, 128], amplitude_deg = 5, length_m = 1.5, damping = 0.05 }\n\
                 matte = { rect = [4, 5, 60, 70] }\n",
            );
        assert_eq!(saved, expected);
        let ActorKind::Prop(bush) = &doc.scene().actors[0].kind else {
            panic!("the bush is a prop")
        };
        assert_eq!(bush.matte.as_ref().unwrap().rect, Some([4, 5, 60, 70]));
        // A second rectangle replaces the first in place.
        doc.apply(Edit::MatteRect(0, [1, 2, 30, 40]), |_| Ok(()))
            .unwrap();
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(text.contains("matte = { rect = [1, 2, 30, 40] }"), "{text}");
        // A prop has no joints to move: refused, nothing written.
        let err = doc
            .apply(
                Edit::Joint {
                    actor: 0,
                    joint: 0,
                    pose: 0,
                    at: Vec2::ZERO,
                },
                |_| Ok(()),
            )
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("actor[0].skeleton") && err.contains("no"),
            "{err}"
        );
        assert_eq!(std::fs::read_to_string(&file).unwrap(), text);
    }

    #[test]
    fn a_joint_moved_on_a_found_rig_writes_the_whole_rig_under_its_own_actor() {
        let dir = demo_copy();
        let file = dir.path().join("scene.toml");
        // A prop after the robot: the robot's new table must stay under the robot.
        let original = std::fs::read_to_string(&file).unwrap()
            + "\n[[actor]]\nname = \"rock\"\npicture = \"bush.png\"\nat = [0, 126]\n";
        std::fs::write(&file, &original).unwrap();
        let mut doc = SceneDocument::open(&file).unwrap();
        let found = scene::SkeletonSpec {
            joints: vec![
                ("hip".into(), [Vec2::new(48.2, 84.0), Vec2::new(50.0, 84.4)]),
                (
                    "neck".into(),
                    [Vec2::new(48.0, 40.0), Vec2::new(50.0, 40.0)],
                ),
            ],
            bones: vec![[1, 0]],
            attach: vec![(0, 0)],
        };
        let edit = Edit::Joint {
            actor: 2,
            joint: 1,
            pose: 1,
            at: Vec2::new(53.0, 37.0),
        };
        let err = doc.apply(edit, |_| Ok(())).unwrap_err().to_string();
        assert!(err.contains("no `[actor.skeleton]`"), "{err}");
        doc.offer_found_skeleton(2, found.clone());
        doc.apply(edit, |_| Ok(())).unwrap();
        let saved = std::fs::read_to_string(&file).unwrap();
        assert!(
            saved.starts_with(&original[..original.find("\n[[actor]]\nname = \"rock\"").unwrap()]),
            "everything before is kept:\n{saved}"
        );
        assert!(
            saved.contains("# The rig `inbetween` found"),
            "the table says where it came from:\n{saved}"
        );
        let robot_at = saved.find("name = \"robot\"").unwrap();
        let table_at = saved.find("[actor.skeleton]").unwrap();
        let rock_at = saved.find("name = \"rock\"").unwrap();
        assert!(robot_at < table_at && table_at < rock_at, "{saved}");
        let ActorKind::Character(robot) = &doc.scene().actors[2].kind else {
            panic!("the robot is a character")
        };
        let written = robot
            .skeleton
            .as_ref()
            .expect("the rig is the robot's skeleton now");
        assert_eq!(
            written.joints,
            vec![
                (
                    "hip".to_string(),
                    [Vec2::new(48.0, 84.0), Vec2::new(50.0, 84.0)]
                ),
                (
                    "neck".to_string(),
                    [Vec2::new(48.0, 40.0), Vec2::new(53.0, 37.0)]
                ),
            ]
        );
        assert_eq!(written.bones, vec![[1, 0]]);
        assert_eq!(doc.scene().actors.len(), 4);
        // From then on a joint edit moves the written joint in place.
        doc.apply(
            Edit::Joint {
                actor: 2,
                joint: 0,
                pose: 0,
                at: Vec2::new(47.0, 88.0),
            },
            |_| Ok(()),
        )
        .unwrap();
        let text = std::fs::read_to_string(&file).unwrap();
        assert_eq!(
            text,
            saved.replace("hip = [[48, 84], [50, 84]]", "hip = [[47, 88], [50, 84]]")
        );
        // Undo takes the table out again.
        doc.undo().unwrap().unwrap();
        doc.undo().unwrap().unwrap();
        assert_eq!(std::fs::read_to_string(&file).unwrap(), original);
    }

    #[test]
    fn a_file_changed_by_another_program_is_taken_as_it_is_and_never_written_over() {
        let dir = demo_copy();
        let file = dir.path().join("scene.toml");
        let original = std::fs::read_to_string(&file).unwrap();
        let mut doc = SceneDocument::open(&file).unwrap();
        doc.apply(Edit::Scale(2, 1.2), |_| Ok(())).unwrap();
        // A text editor changes the flower's amplitude and adds a comment meanwhile.
        let outside = std::fs::read_to_string(&file)
            .unwrap()
            .replace("amplitude_deg = 9,", "amplitude_deg = 12,")
            .replace(
                "[[actor]]\nname = \"robot\"",
                "# moved by hand\n[[actor]]\nname = \"robot\"",
            );
        std::fs::write(&file, &outside).unwrap();
        doc.apply(Edit::At(2, Vec2::new(200.0, 90.0)), |_| Ok(()))
            .unwrap();
        let saved = std::fs::read_to_string(&file).unwrap();
        assert_eq!(saved, outside.replace("at = [196, 96]", "at = [200, 90]"));
        assert_eq!(doc.outside_changes(), 1);
        assert_eq!(doc.history(), (1, 0), "undo starts from the file as taken");
        doc.undo().unwrap().unwrap();
        assert_eq!(std::fs::read_to_string(&file).unwrap(), outside);
        // Half-way through someone's edit the file does not validate: nothing is written
        // over it, by a change or by an undo.
        let broken = outside.replace("size = [480, 270]", "size = [480,");
        std::fs::write(&file, &broken).unwrap();
        let err = doc
            .apply(Edit::Scale(2, 1.3), |_| Ok(()))
            .unwrap_err()
            .to_string();
        assert!(err.contains("another program"), "{err}");
        assert!(doc.redo().unwrap().is_err());
        assert_eq!(std::fs::read_to_string(&file).unwrap(), broken);
        assert_ne!(original, broken);
    }

    #[cfg(unix)]
    #[test]
    fn a_scene_file_that_is_a_symlink_is_saved_through_it_and_stays_a_link() {
        let dir = demo_copy();
        let kept = dir.path().join("kept.toml");
        let file = dir.path().join("scene.toml");
        std::fs::rename(&file, &kept).unwrap();
        std::os::unix::fs::symlink("kept.toml", &file).unwrap();
        let mut doc = SceneDocument::open(&file).unwrap();
        doc.apply(Edit::At(2, Vec2::new(236.0, 96.0)), |_| Ok(()))
            .unwrap();
        let meta = std::fs::symlink_metadata(&file).unwrap();
        assert!(meta.file_type().is_symlink(), "the link is kept");
        let text = std::fs::read_to_string(&kept).unwrap();
        assert!(text.contains("at = [236, 96]"), "{text}");
        // A link that points nowhere is refused, naming the reason; nothing is written.
        std::fs::remove_file(&kept).unwrap();
        std::fs::write(&kept, &text).unwrap();
        let doc = SceneDocument::open(&file).unwrap();
        std::fs::remove_file(&kept).unwrap();
        let err = doc.save(&text).unwrap_err().to_string();
        assert!(err.contains("refusing to write through it"), "{err}");
        assert!(!kept.exists());
    }
}
