//! What the editor plays: a scene's prepared pictures, phase models and motions, made on
//! opening and again, on a thread of its own, after a change that needs the pictures
//! prepared anew (a skeleton joint moved, a matte rectangle drawn), so the window keeps
//! playing the last scene while the new one is made.

use std::path::Path;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Instant;

use glam::Vec2;

use crate::content::scene::Playable;
use crate::content::scene::motion::ActorMotion;
use crate::error::InputError;
use crate::raster::picture_size;
use crate::render::PreparedScene;
use crate::scene::{ActorKind, Scene};
use crate::trajectory::StoredSeries;

use super::document::Edit;

/// A scene made ready to play in the editor.
pub struct EditorContent {
    /// The prepared pictures (the editor moves actors by changing them in place).
    pub prepared: PreparedScene,
    /// Each character layer's fitted phase series, when its motion is BARMA.
    pub phase_models: Vec<Option<Vec<Arc<StoredSeries>>>>,
    /// Each actor's motion.
    pub motions: Vec<ActorMotion>,
    /// Each actor's picture sizes (pose A and B; a prop's picture twice).
    pub sizes: Vec<[Vec2; 2]>,
}

impl EditorContent {
    /// Prepares `scene` as `play` does: reads and traces its pictures (matting those with
    /// a `matte`), loads the fitted model beside the scene file or fits and saves it, and
    /// sets up every actor's motion.
    pub fn prepare(scene: &Scene) -> Result<EditorContent, InputError> {
        let Playable {
            prepared,
            phase_models,
            motions,
        } = Playable::prepare(scene)?;
        let sizes = scene
            .actors
            .iter()
            .map(|a| {
                let size = |p: &Path| picture_size(p).map(|(w, h)| Vec2::new(w as f32, h as f32));
                Ok(match &a.kind {
                    ActorKind::Character(c) => [size(&c.poses[0])?, size(&c.poses[1])?],
                    ActorKind::Prop(p) => [size(&p.picture)?; 2],
                })
            })
            .collect::<Result<Vec<_>, InputError>>()?;
        Ok(EditorContent {
            prepared,
            phase_models,
            motions,
            sizes,
        })
    }
}

/// A preparation running on its own thread: of a change not yet saved (it is saved when
/// its scene prepares, and refused when it does not), or of the saved scene after an undo
/// or redo changed what is prepared.
pub struct PendingPreparation {
    /// The change this preparation validates, `None` when it refreshes the saved scene.
    pub edit: Option<Edit>,
    /// Gives back the scene it prepared with the result.
    job: JoinHandle<(Result<EditorContent, InputError>, Scene)>,
    started: Instant,
}

impl PendingPreparation {
    /// Starts preparing `scene` for `edit` (or for the saved scene).
    pub fn start(scene: Scene, edit: Option<Edit>) -> Result<PendingPreparation, InputError> {
        let path = scene.path.clone();
        let job = std::thread::Builder::new()
            .name("edit-prepare".into())
            .spawn(move || (EditorContent::prepare(&scene), scene))
            .map_err(|e| InputError::file(&path, format!("cannot start preparing: {e}")))?;
        Ok(PendingPreparation {
            edit,
            job,
            started: Instant::now(),
        })
    }

    /// Whether the preparation has finished (checked every frame; allocates nothing).
    pub fn is_finished(&self) -> bool {
        self.job.is_finished()
    }

    /// Waits for the preparation and gives its result, the scene it prepared and the
    /// seconds it took; `None` when the preparation panicked (a bug).
    pub fn finish(self) -> Option<(Result<EditorContent, InputError>, Scene, f64)> {
        let (result, scene) = self.job.join().ok()?;
        Some((result, scene, self.started.elapsed().as_secs_f64()))
    }
}

/// Whether `a` and `b` prepare differently in what the editor changes: a matte or a
/// skeleton (positions, scales and sway values are drawing parameters).
pub fn prepares_differently(a: &Scene, b: &Scene) -> bool {
    let preparation = |kind: &ActorKind| match kind {
        ActorKind::Character(c) => (c.matte.clone(), c.skeleton.clone()),
        ActorKind::Prop(p) => (p.matte.clone(), None),
    };
    a.actors.len() != b.actors.len()
        || a.actors
            .iter()
            .zip(&b.actors)
            .any(|(x, y)| preparation(&x.kind) != preparation(&y.kind))
}
