//! The kinds of content the player plays, each in its own place: the player
//! ([`crate::runtime`]) knows only its [`crate::runtime::Content`] and
//! [`crate::runtime::Loader`] traits, and the stages behind a content kind never import
//! the player.
//!
//! - [`scene`]: a scene file's prepared pictures and the motion of its actors (its
//!   retargets, the blend at a swap, the trajectories that drive a character).
//! - [`show`]: a playlist of contents with durations and transitions, itself a content.
//! - [`test_pattern`]: a procedural pattern with a known answer (tests, `bench`, kiosks).
//! - [`style_figure`]: a fitted style model synthesised and drawn frame by frame, steered
//!   by a scripted curve or the mouse.
//! - [`style_window`]: its window sink, which also turns mouse drags in the style pad into
//!   style values.
//!
//! A content module may import the player's traits ([`crate::runtime::content`]), its
//! sinks (a content's own window) and the frame blend shows share
//! ([`crate::runtime::playback::blend_into`]), and any stage below it; nothing under
//! [`crate::runtime`] imports this folder, and a show plays any content through the
//! [`crate::runtime::Content`] trait (only its tests name the test pattern).

pub mod scene;
pub mod show;
pub mod style_figure;
pub mod style_window;
pub mod test_pattern;
