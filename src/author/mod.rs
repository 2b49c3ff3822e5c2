//! Authoring scenes without writing coordinates by hand.
//!
//! - [`new_scene`]: `inbetween new` lays out a character and its props on a canvas, copies
//!   the pictures into a new scene folder and writes a commented `scene.toml` that plays.
//! - [`editor`] and [`window`]: `inbetween edit`, a window that plays the scene and lets
//!   the user drag actors, sway pivots and skeleton joints, scale, change sway values and
//!   draw matte rectangles; [`document`] validates each change and saves it into the
//!   user's own file, comments and all; [`content`] prepares the scene (again, on a thread
//!   of its own, after a change to a joint or a matte); [`canvas`] draws the overlays.
//! - [`skeleton_table`]: the rig J found, written whole as the actor's `[actor.skeleton]`
//!   when its first joint is dragged.
//! - [`text`]: the embedded font's glyphs for the editor's on-screen values and help.
//! - Every save here goes through [`crate::atomic_file`], the crate's one safe path for
//!   replacing a user's file.
//! - [`staged_folder`]: `new` builds a whole scene folder beside its place, validates it
//!   there and moves it in whole (replacing the old folder in one step with `--force`).

pub mod canvas;
pub mod content;
pub mod document;
pub mod editor;
pub mod new_scene;
pub mod skeleton_table;
pub mod staged_folder;
pub mod text;
pub mod window;
