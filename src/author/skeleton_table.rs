//! A skeleton the editor found (not one the scene file gives) written into the scene as
//! its actor's `[actor.skeleton]` table: the first joint dragged on a found rig turns the
//! whole rig into the file's own skeleton, which the user then edits like one written by
//! hand.

use glam::Vec2;
use toml_edit::{Array, InlineTable, Item, Table, TableLike, Value};

use crate::scene::SkeletonSpec;

/// The comment written above a found skeleton's table.
const FOUND_COMMENT: &str = "\n# The rig `inbetween` found in the two poses, corrected in `inbetween edit`: each joint\n\
# is [pose A, pose B], in that pose's picture pixels. A skeleton here makes the bones\n\
# decide the correspondences; delete the table to go back to automatic ones.\n";

/// A position as the scene file writes joints: whole picture pixels.
fn pair(p: Vec2) -> Value {
    Value::Array(Array::from_iter([
        Value::from(p.x.round() as i64),
        Value::from(p.y.round() as i64),
    ]))
}

/// `skeleton`'s joints (as an inline table: one line, as `new` comments it) and bones,
/// with joint `joint` in pose `pose` moved to `at`.
fn joints_and_bones(skeleton: &SkeletonSpec, joint: usize, pose: usize, at: Vec2) -> [Value; 2] {
    let mut joints = InlineTable::new();
    for (j, (name, both)) in skeleton.joints.iter().enumerate() {
        let mut both = *both;
        if j == joint
            && let Some(p) = both.get_mut(pose)
        {
            *p = at;
        }
        joints.insert(name, Value::Array(Array::from_iter(both.map(pair))));
    }
    let bones = Array::from_iter(skeleton.bones.iter().map(|&[a, b]| {
        Value::Array(Array::from_iter([
            Value::from(skeleton.joints[a].0.as_str()),
            Value::from(skeleton.joints[b].0.as_str()),
        ]))
    }));
    [Value::InlineTable(joints), Value::Array(bones)]
}

/// Adds `skeleton` (with joint `joint` of pose `pose` at `at`) to an actor's table as its
/// `skeleton` key: a commented `[actor.skeleton]` table under `[[actor]]` (an actor written
/// inline, `actor = [{ ... }]`, gets it as an inline table, which `toml_edit` converts it
/// to). `attach` is left out: it names label components, which a found rig's parts are not.
pub fn add_found_skeleton(
    actor: &mut dyn TableLike,
    skeleton: &SkeletonSpec,
    (joint, pose, at): (usize, usize, Vec2),
) {
    let [joints, bones] = joints_and_bones(skeleton, joint, pose, at);
    let mut t = Table::new();
    t.insert("joints", Item::Value(joints));
    t.insert("bones", Item::Value(bones));
    t.decor_mut().set_prefix(FOUND_COMMENT);
    actor.insert("skeleton", Item::Table(t));
}
