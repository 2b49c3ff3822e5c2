//! The found rig written into a new scene as a commented `[actor.skeleton]`, so an author
//! sees what was found and can keep or correct it.

use std::fmt::Write;

use glam::Vec2;

use crate::raster::Pixmap;

use super::find_rig;

/// The commented `[actor.skeleton]` of the rig found in `poses` (A, B), or `None` where
/// none is found (one log line says why). Joints are in each pose's picture pixels, as
/// the scene file gives them; `attach` is left out, since it names label components.
pub fn skeleton_comment(poses: [&Pixmap; 2]) -> Option<String> {
    let [a, b] = poses;
    let origin_b = a.bottom_centre_origin_of(b);
    let rig = match find_rig(poses, origin_b) {
        Ok(rig) => rig,
        Err(e) => {
            tracing::info!("no rig found in the two poses ({e}); none written");
            return None;
        }
    };
    let joints = &rig.skeleton.joints;
    let at = |p: Vec2| format!("[{}, {}]", p.x.round(), p.y.round());
    let mut t = String::from(
        "# The rig `inbetween` found in the two poses (joints in each pose's picture pixels),\n\
         # for `render --parts rig` and `--motion rigid`. Uncomment to give it as this actor's\n\
         # skeleton, correcting any joint; `attach` (which label component hangs on which\n\
         # bone) needs label images.\n\
         # [actor.skeleton]\n# joints = { ",
    );
    let listed: Vec<String> = joints
        .iter()
        .map(|(name, [pa, pb])| format!("{name} = [{}, {}]", at(*pa), at(*pb)))
        .collect();
    t.push_str(&listed.join(", "));
    t.push_str(" }\n# bones = [");
    let bones: Vec<String> = rig
        .skeleton
        .bones
        .iter()
        .map(|[from, to]| format!("[\"{}\", \"{}\"]", joints[*from].0, joints[*to].0))
        .collect();
    t.push_str(&bones.join(", "));
    // Writing to a String cannot fail.
    let _ = writeln!(t, "]");
    Some(t)
}
