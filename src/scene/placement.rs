//! Where actors stand on the canvas: an actor placed entirely outside it is valid (a scene
//! may be edited towards it) but never seen, which is almost always a typo in `at` or
//! `scale`, so `check` and `play` warn about it.

use crate::error::InputError;
use crate::raster::picture_size;

use super::{ActorKind, Scene};

/// One warning per actor whose picture rectangle (`at` plus the picture's size times
/// `scale`; the largest pose for a character) does not overlap the canvas at all. Reads only
/// the pictures' headers.
pub fn off_canvas_warnings(scene: &Scene) -> Result<Vec<String>, InputError> {
    let [cw, ch] = scene.size.map(|s| s as f32);
    let mut warnings = Vec::new();
    for actor in &scene.actors {
        let (w, h) = match &actor.kind {
            ActorKind::Character(c) => {
                let mut largest = (0, 0);
                for pose in &c.poses {
                    let (w, h) = picture_size(pose)?;
                    largest = (largest.0.max(w), largest.1.max(h));
                }
                largest
            }
            ActorKind::Prop(p) => picture_size(&p.picture)?,
        };
        let (w, h) = (w as f32 * actor.scale, h as f32 * actor.scale);
        let (x, y) = (actor.at.x, actor.at.y);
        if x >= cw || y >= ch || x + w <= 0.0 || y + h <= 0.0 {
            warnings.push(format!(
                "{}: actor `{}` at [{x}, {y}] ({w:.0} x {h:.0} px) is entirely outside the \
                 {cw} x {ch} canvas and will never be seen",
                scene.path.display(),
                actor.name
            ));
        }
    }
    Ok(warnings)
}
