//! `inbetween` brings still pictures to life on screens that never stop.
//!
//! Two poses of a comic character become smooth, never-repeating motion; plants and painted
//! trees sway like pendulums; a motion-capture performance becomes a pose a visitor steers.
//! Fitting runs offline once; a low-latency runtime then forecasts the motion frame by frame
//! and warps the pictures on a producer thread feeding a 30 fps display loop.
//!
//! The pipeline, stage by stage (each a module with one job):
//!
//! - [`author`]: making and arranging scenes without writing coordinates (`new`, `edit`).
//! - [`raster`]: pixel buffers (premultiplied RGBA8) and picture loading with size guards.
//! - [`scene`]: the scene file (TOML) and the retarget file beside it: loading and validation
//!   with errors naming file and key.
//! - [`matte`]: mattes for pictures without alpha: level-set regions, GrabCut by max-flow,
//!   soft edges, moving components, skeletons and clean background plates.
//! - [`shape`]: mattes, sub-pixel contours, anchor sampling, components.
//! - [`parts`]: a character's moving parts found from its colours, matched between the two
//!   poses and put in depth order (the labels a scene would otherwise give by hand).
//! - [`rig`]: a character's rig read from its two drawings: joints and bones matched by
//!   name between the poses, pixels bound to bones, bones in depth order (off by default:
//!   `--parts rig`; docs/inbetweens.md says where it is found and where it falls back).
//! - [`correspond`]: anchor correspondences between two poses (skeleton-driven or automatic).
//! - [`regress`]: ERBF kernel regression by RJMCMC: the displacement field between two poses,
//!   and the generic sampler BARMA reuses.
//! - [`keymotion`]: the ten in-between contours per component (linear or rigid), as closed
//!   Catmull-Rom splines.
//! - [`warp`]: BLOESS grid weights, grid warp rasterizer, compositing. Never sees a thread
//!   or a clock.
//! - [`style`]: motion capture (BVH) to a style space: features, PCA, a parametric Gaussian
//!   mixture (EM, BIC) mapping style values such as body height and reach to 3D poses.
//! - [`prepare`]: everything before the frame loop, once per scene: mattes, parts and rig,
//!   correspondences, warp grids, the key-motion fit; its result is the prepared scene.
//! - [`render`]: draws frames of a prepared scene for given poses through a view (scale to
//!   fit, letterbox, rotation); it imports no offline algorithm, only the prepared data.
//! - [`eval`]: in-between quality against real drawn frames (IoU, Chamfer, PSNR) and the
//!   baselines to beat.
//! - [`motion`]: the motion-source interface (one scalar per frame) and the base timing.
//! - [`trajectory`]: BARMA fit and step-wise forecast, the pendulum, motion sources for
//!   sway and character phase, and what a retarget drives (its file is read by [`scene`]).
//! - [`runtime`]: the player: producer thread, frame pool, display loop on absolute
//!   deadlines, sinks (window, PNG, GIF, y4m), hot reload, metrics. Generic over the
//!   [`runtime::Content`] trait; it names no content kind.
//! - [`reuse`]: prepared stages kept by content, so a reload re-does only what changed.
//! - [`content`]: what the player plays, each kind in its own place: scenes (prepared
//!   pictures plus each actor's motion, retargets and the blend at a swap), shows, the test
//!   pattern, and the style figure with its window (so [`style`] never imports the player).
//! - [`atomic_file`]: the one safe path for every write that replaces a user's file: a
//!   create-new temporary beside it, flushed, renamed over it, the folder flushed, so a
//!   player reloading it (or a crash) sees the old file or the new one, never a part.
//! - [`seeded_rng`]: the one named generator (ChaCha8) behind every seeded stream.
//! - [`csv_input`]: the one CSV dialect every CSV input is read in (the `csv` crate).
//! - [`error`]: the error kinds that map to the program's exit codes.
//! - [`input_file`]: opening user files: regular files only, never blocking, size-capped.
//! - [`input_range`]: the documented range of every number a user gives, checked in one place.
//! - [`thread_cpu`]: thread CPU clocks, so frame times can be told from descheduling.
//!
//! Offline work (`inbetween fit`, `render`, `eval`) is plain function calls over these
//! modules; the real-time runtime only reads fitted, immutable data behind an `Arc` and keeps
//! its own small mutable playback state.
#![warn(missing_docs)]

pub mod atomic_file;
pub mod author;
pub mod content;
pub mod correspond;
pub mod csv_input;
pub mod error;
pub mod eval;
pub mod input_file;
pub mod input_range;
pub mod keymotion;
pub mod matte;
pub mod motion;
pub mod parts;
pub mod prepare;
pub mod raster;
pub mod regress;
pub mod render;
pub mod reuse;
pub mod rig;
pub mod runtime;
pub mod scene;
pub mod seeded_rng;
pub mod shape;
pub mod style;
pub mod thread_cpu;
pub mod toml_error;
pub mod trajectory;
pub mod warp;
