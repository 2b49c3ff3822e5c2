//! The one exit policy of the long-running commands (`play`, `style play`, `edit`): SIGINT
//! and SIGTERM finish the frame on screen, what is pending is written (the stats; the
//! editor's last change), and the process exits 0, as it does when the reader of its
//! output pipe goes away (the runtime's `StopReason::OutputClosed`).

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::Context as _;

/// A flag that SIGINT and SIGTERM set, for the runtime to stop on (instead of the default
/// action, which kills the process before it writes its stats).
pub fn stop_flag() -> anyhow::Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, flag.clone())
            .context("cannot install signal handlers")?;
    }
    Ok(flag)
}
