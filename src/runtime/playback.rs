//! Playback state: the content on screen, its mutable state, and a cross-fade from the
//! content it replaced. Owned by the producer thread; a pure function of what was swapped in
//! and when, so tests can drive it without threads or clocks.

use std::sync::Arc;

use crate::raster::Pixmap;

use super::content::{Content, Rotation, View};

struct FadingOut<C: Content> {
    content: Arc<C>,
    state: C::State,
    view: View,
    start: u64,
}

/// The content being played and how to draw frame `n` of it.
pub struct Playback<C: Content> {
    content: Arc<C>,
    state: C::State,
    view: View,
    seed: Option<u64>,
    out_size: (u32, u32),
    fps: u32,
    rotation: Rotation,
    crossfade_frames: u64,
    fading_out: Option<FadingOut<C>>,
    scratch: Pixmap,
}

impl<C: Content> Playback<C> {
    /// Starts playing `content` with `seed` (`None`: each content's own) into outputs of
    /// `out_size` for a clock at `fps`; swaps cross-fade over `crossfade_frames` frames
    /// (0: cut).
    pub fn new(
        content: Arc<C>,
        seed: Option<u64>,
        out_size: (u32, u32),
        fps: u32,
        rotation: Rotation,
        crossfade_frames: u64,
    ) -> Self {
        let state = content.new_state(seed, out_size, fps);
        let view = View::fit(content.canvas_size(), out_size, rotation);
        let scratch = if crossfade_frames > 0 {
            Pixmap::new(out_size.0, out_size.1)
        } else {
            Pixmap::new(0, 0)
        };
        Playback {
            content,
            state,
            view,
            seed,
            out_size,
            fps,
            rotation,
            crossfade_frames,
            fading_out: None,
            scratch,
        }
    }

    /// The content now playing.
    pub fn content(&self) -> &Arc<C> {
        &self.content
    }

    /// Replaces the content from frame `n` on: in place when the new content can take over
    /// the running state ([`Content::take_over`], a retarget), else with a fresh state,
    /// cross-fading from the old content if configured. May allocate: call at a frame
    /// boundary, not per frame.
    pub fn swap(&mut self, content: Arc<C>, n: u64) {
        if content.take_over(&self.content, &mut self.state, n) {
            self.content = content;
            return;
        }
        let state = content.new_state(self.seed, self.out_size, self.fps);
        let view = View::fit(content.canvas_size(), self.out_size, self.rotation);
        let old_content = std::mem::replace(&mut self.content, content);
        let old_state = std::mem::replace(&mut self.state, state);
        let old_view = std::mem::replace(&mut self.view, view);
        if self.crossfade_frames == 0 {
            self.content.recycle(old_state, &mut self.state);
            self.fading_out = None;
            return;
        }
        self.fading_out = Some(FadingOut {
            content: old_content,
            state: old_state,
            view: old_view,
            start: n,
        });
    }

    /// Draws frame `n` into `out` (which must have the output size).
    pub fn render(&mut self, n: u64, out: &mut Pixmap) {
        self.content.render(&mut self.state, n, &self.view, out);
        let Some(fade) = &mut self.fading_out else {
            return;
        };
        let done = n.saturating_sub(fade.start);
        if done >= self.crossfade_frames || n < fade.start {
            self.fading_out = None;
            return;
        }
        fade.content
            .render(&mut fade.state, n, &fade.view, &mut self.scratch);
        // Weight of the new content: (done + 1) / (frames + 1), in 1/256 steps.
        let t = ((done + 1) * 256 / (self.crossfade_frames + 1)) as u32;
        blend_into(out, &self.scratch, t);
    }
}

/// `new = old + (new - old) * t / 256` per premultiplied channel: a cross-dissolve, with
/// `new` in `dst` and `old` in `old`. Sizes must match (they do: both are output frames).
pub fn blend_into(dst: &mut Pixmap, old: &Pixmap, t: u32) {
    let t = t.min(256);
    for (d, o) in dst.data_mut().iter_mut().zip(old.data()) {
        let (dn, on) = (*d as u32, *o as u32);
        *d = ((on * (256 - t) + dn * t + 128) >> 8) as u8;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blend_weights_new_over_old() {
        let mut new = Pixmap::from_premultiplied(1, 1, vec![200, 0, 100, 255]).unwrap();
        let old = Pixmap::from_premultiplied(1, 1, vec![0, 200, 100, 255]).unwrap();
        blend_into(&mut new, &old, 64);
        assert_eq!(new.data(), &[50, 150, 100, 255]);
    }
}
