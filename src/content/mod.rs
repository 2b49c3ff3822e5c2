//! Content kinds the runtime plays that are not scenes: each turns a stage's output into
//! frames through the runtime's [`crate::runtime::Content`], so the stage itself never
//! imports the player.
//!
//! - [`style_figure`]: a fitted style model synthesised and drawn frame by frame, steered
//!   by a scripted curve or the mouse.
//! - [`style_window`]: its window sink, which also turns mouse drags in the style pad into
//!   style values.

pub mod style_figure;
pub mod style_window;
