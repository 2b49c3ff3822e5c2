//! `inbetween edit SCENE`: arrange a scene in a window while it plays; every change is
//! validated and saved to the scene file, which a running player reloads.

use std::path::PathBuf;

/// Arguments of `edit`.
#[derive(clap::Args, Debug)]
#[command(after_help = "In the window (H shows this list there):\n  \
    click / Tab       select an actor / the next one\n  \
    drag, wheel       move it (`at`), scale it\n  \
    drag the handle   move a sway's pivot; A L D (Shift: down) amplitude, length, damping\n  \
    J                 hold the selected character in pose A, then B: drag its skeleton joints\n  \
    C                 show characters' correspondences and parts\n  \
    M                 draw a matte rectangle on the selected actor, over a flat backdrop\n  \
    Space, Left/Right play or pause, step a frame; the bottom strip scrubs the time\n  \
    Ctrl+Z / Ctrl+Y   undo / redo; Q or Esc quits\n\n\
    Every change is validated, then saved into the scene file (temporary file + rename, \
    comments kept); a joint or a matte rectangle is saved once the changed scene has \
    prepared.\n\nExample:\n  inbetween edit scenes/demo/scene.toml --size 1280x720")]
pub struct Args {
    /// The scene file (TOML) to edit.
    pub scene: PathBuf,
    /// Window size WxH (default: the canvas at the largest whole zoom that fits the
    /// screen).
    #[arg(long)]
    pub size: Option<String>,
}

/// Opens the editor; at exit prints its frame statistics.
pub fn run(args: Args) -> anyhow::Result<()> {
    let size = args
        .size
        .as_deref()
        .map(|s| super::flags::parse_size("--size", s))
        .transpose()?;
    let stop = super::signals::stop_flag()?;
    let stats = inbetween::author::window::run(&args.scene, size, &stop)?;
    let mean_ms = 1000.0 * stats.work_s / stats.frames.max(1) as f64;
    let drag_fps = if stats.drag_s > 0.0 {
        stats.drag_frames as f64 / stats.drag_s
    } else {
        0.0
    };
    tracing::info!(
        "edit: {} frames, frame work mean {mean_ms:.2} ms (max {:.1} ms); while dragging \
         {drag_fps:.1} fps over {} frames; {} saves",
        stats.frames,
        1000.0 * stats.work_max_s,
        stats.drag_frames,
        stats.saves
    );
    Ok(())
}
