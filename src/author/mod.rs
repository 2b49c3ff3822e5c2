//! Authoring scenes without writing coordinates by hand.
//!
//! - [`new_scene`]: `inbetween new` lays out a character and its props on a canvas, copies
//!   the pictures into a new scene folder and writes a commented `scene.toml` that plays.
//! - [`editor`] and [`window`]: `inbetween edit`, a window that plays the scene and lets
//!   the user drag actors, sway pivots and skeleton joints, scale, change sway values and
//!   draw matte rectangles; [`document`] validates each change and saves it into the
//!   user's own file, comments and all; [`content`] prepares the scene (again, on a thread
//!   of its own, after a change to a joint or a matte); [`canvas`] draws the overlays.
//! - [`text`]: the embedded font's glyphs for the editor's on-screen values and help.
//! - [`atomic`]: every file these tools write is written to a temporary name beside it and
//!   renamed over it, so a player reloading it (or a crash) sees the old file or the new
//!   one, never a part.

pub mod atomic;
pub mod canvas;
pub mod content;
pub mod document;
pub mod editor;
pub mod new_scene;
pub mod text;
pub mod window;
