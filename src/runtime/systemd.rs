//! systemd readiness and watchdog notifications, written by hand to `$NOTIFY_SOCKET` (a unix
//! datagram socket; a leading `@` names an abstract socket). Without the variable (not run
//! by systemd) every call is a no-op.

use std::os::unix::net::UnixDatagram;
use std::time::{Duration, Instant};

/// Sends `READY=1` once and `WATCHDOG=1` at half the watchdog interval systemd asked for.
pub struct Notifier {
    socket: UnixDatagram,
    target: Target,
    watchdog_every: Option<Duration>,
    last_watchdog: Instant,
}

enum Target {
    Path(std::path::PathBuf),
    Abstract(std::os::unix::net::SocketAddr),
}

impl Notifier {
    /// A notifier from the environment, or `None` when not run by systemd.
    pub fn from_env() -> Option<Self> {
        let addr = std::env::var_os("NOTIFY_SOCKET")?;
        let addr = addr.to_str()?.to_string();
        let target = match addr.strip_prefix('@') {
            Some(name) => {
                use std::os::linux::net::SocketAddrExt;
                Target::Abstract(
                    std::os::unix::net::SocketAddr::from_abstract_name(name.as_bytes()).ok()?,
                )
            }
            None => Target::Path(addr.into()),
        };
        let socket = UnixDatagram::unbound()
            .inspect_err(|e| tracing::warn!("NOTIFY_SOCKET is set but no socket: {e}"))
            .ok()?;
        // systemd passes the watchdog interval in microseconds; ping at half of it.
        let watchdog_every = std::env::var("WATCHDOG_USEC")
            .ok()
            .and_then(|v| v.parse::<u64>().ok())
            .filter(|&us| us > 0)
            .map(|us| Duration::from_micros(us / 2));
        Some(Notifier {
            socket,
            target,
            watchdog_every,
            last_watchdog: Instant::now(),
        })
    }

    fn send(&self, message: &str) {
        let sent = match &self.target {
            Target::Path(p) => self.socket.send_to(message.as_bytes(), p),
            Target::Abstract(a) => self.socket.send_to_addr(message.as_bytes(), a),
        };
        if let Err(e) = sent {
            tracing::warn!("systemd notification `{message}` failed: {e}");
        }
    }

    /// Tells systemd the daemon is up (call after the first frame is presented).
    pub fn ready(&self) {
        self.send("READY=1");
    }

    /// Pings the watchdog if half its interval has passed (call once per frame; cheap).
    pub fn watchdog(&mut self) {
        if let Some(every) = self.watchdog_every
            && self.last_watchdog.elapsed() >= every
        {
            self.last_watchdog = Instant::now();
            self.send("WATCHDOG=1");
        }
    }

    /// Tells systemd the daemon is shutting down.
    pub fn stopping(&self) {
        self.send("STOPPING=1");
    }
}
