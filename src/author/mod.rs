//! Authoring scenes without writing coordinates by hand.
//!
//! - [`new_scene`]: `inbetween new` lays out a character and its props on a canvas, copies
//!   the pictures into a new scene folder and writes a commented `scene.toml` that plays.
//! - [`atomic`]: every file these tools write is written to a temporary name beside it and
//!   renamed over it, so a player reloading it (or a crash) sees the old file or the new
//!   one, never a part.

pub mod atomic;
pub mod new_scene;
