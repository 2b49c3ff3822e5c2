//! A tiny monitoring endpoint on std::net: `GET /metrics` (Prometheus text format) and
//! `GET /health` (JSON: fresh frames in the last second, last reload outcome).
//!
//! Each connection gets its own small thread with a deadline for the whole request (a read
//! timeout), so an idle client or one sending a byte a second delays nobody else. At most
//! [`MAX_CONNECTIONS`] are open at once; when a new one arrives at the limit, the
//! connection that has waited longest for its request is closed to make room, so a client
//! holding every slot with idle connections cannot take `/health` away from the monitor. It only reads
//! [`Metrics`]: `/health` reads counters, `/metrics` a snapshot taken at most every
//! [`SNAPSHOT_EVERY`], so scrapers cannot keep the display loop waiting on its metrics
//! lock, and nothing here ever reaches the producer. Loopback only unless the caller
//! explicitly allows other addresses.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::error::InputError;

use super::metrics::Metrics;

/// Parses `--metrics HOST:PORT` and binds it. A non-loopback address is refused unless
/// `allow_remote`, and then allowed with a warning.
pub fn bind(text: &str, allow_remote: bool) -> Result<TcpListener, InputError> {
    let addr: SocketAddr = text.parse().map_err(|_| {
        InputError::value(
            "--metrics",
            format!("`{text}` is not an address:port, e.g. 127.0.0.1:9090"),
        )
    })?;
    if !addr.ip().is_loopback() {
        if !allow_remote {
            return Err(InputError::value(
                "--metrics",
                format!(
                    "{addr} is not a loopback address; the endpoint is unauthenticated, so pass \
                     --metrics-allow-remote to serve it beyond this machine"
                ),
            ));
        }
        tracing::warn!("serving metrics on {addr}, reachable from other machines");
    }
    TcpListener::bind(addr)
        .map_err(|e| InputError::value("--metrics", format!("cannot listen on {addr}: {e}")))
}

/// Connections served at once; more are closed as soon as they are accepted.
pub const MAX_CONNECTIONS: usize = 128;

/// Time a client has to send its request and read the answer.
pub const REQUEST_DEADLINE: Duration = Duration::from_secs(2);

/// The `/metrics` page is rebuilt at most this often (it locks the display loop's
/// histograms to copy them).
pub const SNAPSHOT_EVERY: Duration = Duration::from_millis(100);

/// The longest request head read (request line and headers).
const MAX_REQUEST_BYTES: usize = 8192;

/// What every connection thread shares: the metrics, the cached `/metrics` page and the
/// connections still waiting for their request, oldest first.
struct Server {
    metrics: Arc<Metrics>,
    page: Mutex<Option<(Instant, Arc<String>)>>,
    open: AtomicUsize,
    waiting: Mutex<std::collections::VecDeque<(u64, TcpStream)>>,
}

impl Server {
    /// Closes the connection that has waited longest for its request (its thread's read
    /// ends at once); false when none is waiting.
    fn evict_oldest(&self) -> bool {
        let oldest = self
            .waiting
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .pop_front();
        oldest.is_some_and(|(_, stream)| stream.shutdown(std::net::Shutdown::Both).is_ok())
    }

    /// Notes connection `id` as waiting for its request.
    fn wait_for(&self, id: u64, stream: &TcpStream) {
        if let Ok(clone) = stream.try_clone() {
            let mut waiting = self.waiting.lock().unwrap_or_else(|e| e.into_inner());
            waiting.push_back((id, clone));
        }
    }

    /// Connection `id` has its request (or gave up): no longer a candidate to close.
    fn done_waiting(&self, id: u64) {
        let mut waiting = self.waiting.lock().unwrap_or_else(|e| e.into_inner());
        waiting.retain(|(k, _)| *k != id);
    }
}

impl Server {
    fn prometheus(&self) -> Arc<String> {
        let mut page = self.page.lock().unwrap_or_else(|e| e.into_inner());
        match &*page {
            Some((at, text)) if at.elapsed() < SNAPSHOT_EVERY => text.clone(),
            _ => {
                let text = Arc::new(self.metrics.snapshot().prometheus());
                *page = Some((Instant::now(), text.clone()));
                text
            }
        }
    }
}

/// Serves the endpoint on a background thread for the life of the process.
pub fn serve(listener: TcpListener, metrics: Arc<Metrics>) -> std::io::Result<()> {
    let server = Arc::new(Server {
        metrics,
        page: Mutex::new(None),
        open: AtomicUsize::new(0),
        waiting: Mutex::new(std::collections::VecDeque::new()),
    });
    std::thread::Builder::new()
        .name("metrics-http".into())
        .spawn(move || {
            let mut id = 0u64;
            for stream in listener.incoming() {
                let stream = match stream {
                    Ok(s) => s,
                    Err(e) => {
                        // Out of descriptors, say: wait a little rather than spin.
                        tracing::debug!("metrics accept failed: {e}");
                        std::thread::sleep(Duration::from_millis(10));
                        continue;
                    }
                };
                // At the limit, the longest-waiting connection makes room (its thread
                // ends and gives its slot back); with none waiting, the new one is closed.
                // Threads of evicted connections still ending may briefly exceed the
                // limit, never twice over.
                let open = server.open.fetch_add(1, Ordering::AcqRel);
                if open >= 2 * MAX_CONNECTIONS
                    || (open >= MAX_CONNECTIONS && !server.evict_oldest())
                {
                    server.open.fetch_sub(1, Ordering::AcqRel);
                    continue;
                }
                id += 1;
                let for_thread = server.clone();
                let spawned = std::thread::Builder::new()
                    .name("metrics-conn".into())
                    .stack_size(64 * 1024)
                    .spawn(move || {
                        if let Err(e) = answer(id, stream, &for_thread) {
                            tracing::debug!("metrics request failed: {e}");
                        }
                        for_thread.open.fetch_sub(1, Ordering::AcqRel);
                    });
                if spawned.is_err() {
                    server.open.fetch_sub(1, Ordering::AcqRel);
                }
            }
        })?;
    Ok(())
}

/// Reads the request head (up to the blank line) before `deadline`, however slowly it
/// trickles in; returns its first line.
fn read_request_line(stream: &mut TcpStream, deadline: Instant) -> std::io::Result<String> {
    let mut head = Vec::with_capacity(512);
    let mut buf = [0u8; 1024];
    while !head.windows(4).any(|w| w == b"\r\n\r\n") && !head.windows(2).any(|w| w == b"\n\n") {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() || head.len() >= MAX_REQUEST_BYTES {
            break;
        }
        stream.set_read_timeout(Some(left))?;
        match stream.read(&mut buf)? {
            0 => break,
            n => head.extend_from_slice(&buf[..n]),
        }
    }
    let line_end = head.iter().position(|&b| b == b'\n').unwrap_or(head.len());
    Ok(String::from_utf8_lossy(&head[..line_end])
        .trim_end()
        .to_string())
}

fn answer(id: u64, mut stream: TcpStream, server: &Server) -> std::io::Result<()> {
    let deadline = Instant::now() + REQUEST_DEADLINE;
    stream.set_write_timeout(Some(REQUEST_DEADLINE))?;
    server.wait_for(id, &stream);
    let request_line = read_request_line(&mut stream, deadline);
    server.done_waiting(id);
    let request_line = request_line?;
    let mut parts = request_line.split_whitespace();
    let (method, target) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
    let path = target.split('?').next().unwrap_or("");
    let metrics = &server.metrics;
    let (status, kind, body) = match (method, path) {
        ("GET", "/metrics") => (
            "200 OK",
            "text/plain; version=0.0.4",
            server.prometheus().as_str().to_string(),
        ),
        ("GET", "/health") => {
            let body = serde_json::json!({
                "status": "ok",
                "frames_presented_last_second": metrics.fresh_last_second(),
                "frames_presented": metrics.presented_total(),
                "misses": metrics.misses_total(),
                "last_reload": metrics.last_reload(),
            });
            ("200 OK", "application/json", body.to_string() + "\n")
        }
        ("GET", _) => (
            "404 Not Found",
            "text/plain",
            "try /metrics or /health\n".into(),
        ),
        _ => ("405 Method Not Allowed", "text/plain", "GET only\n".into()),
    };
    write!(
        stream,
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )?;
    stream.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn get(addr: SocketAddr, path: &str) -> String {
        let mut s = TcpStream::connect(addr).unwrap();
        write!(s, "GET {path} HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
        let mut out = String::new();
        s.read_to_string(&mut out).unwrap();
        out
    }

    #[test]
    fn serves_metrics_and_health_on_loopback() {
        let listener = bind("127.0.0.1:0", false).unwrap();
        let addr = listener.local_addr().unwrap();
        let metrics = Arc::new(Metrics::new(30));
        metrics.record_presentation(false, None, None, None, None);
        serve(listener, metrics).unwrap();
        let m = get(addr, "/metrics");
        assert!(m.starts_with("HTTP/1.1 200 OK"), "{m}");
        assert!(m.contains("inbetween_frame_misses_total 1"), "{m}");
        let h = get(addr, "/health");
        assert!(h.contains("\"status\":\"ok\""), "{h}");
        assert!(get(addr, "/nope").starts_with("HTTP/1.1 404"));
    }

    #[test]
    fn idle_and_trickling_clients_do_not_hold_up_others() {
        let listener = bind("127.0.0.1:0", false).unwrap();
        let addr = listener.local_addr().unwrap();
        serve(listener, Arc::new(Metrics::new(30))).unwrap();
        // Eight connections that never send a byte, and one sending a byte at a time.
        let idle: Vec<TcpStream> = (0..8).map(|_| TcpStream::connect(addr).unwrap()).collect();
        let mut slow = TcpStream::connect(addr).unwrap();
        slow.write_all(b"G").unwrap();
        let started = Instant::now();
        for _ in 0..5 {
            let h = get(addr, "/health");
            assert!(h.contains("\"status\":\"ok\""), "{h}");
        }
        let took = started.elapsed();
        assert!(took < Duration::from_secs(1), "five answers took {took:?}");
        drop(idle);
    }

    #[test]
    fn health_answers_with_every_slot_held_by_idle_connections() {
        let listener = bind("127.0.0.1:0", false).unwrap();
        let addr = listener.local_addr().unwrap();
        serve(listener, Arc::new(Metrics::new(30))).unwrap();
        let idle: Vec<TcpStream> = (0..MAX_CONNECTIONS)
            .map(|_| TcpStream::connect(addr).unwrap())
            .collect();
        // Let the server take all of them in before the probes.
        std::thread::sleep(Duration::from_millis(200));
        let answered = (0..30)
            .filter(|_| {
                let mut s = TcpStream::connect(addr).unwrap();
                s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
                let mut out = String::new();
                write!(s, "GET /health HTTP/1.1\r\nHost: x\r\n\r\n").is_ok()
                    && s.read_to_string(&mut out).is_ok()
                    && out.contains("\"status\":\"ok\"")
            })
            .count();
        assert_eq!(
            answered, 30,
            "probes answered with {MAX_CONNECTIONS} idle held"
        );
        drop(idle);
    }

    #[test]
    fn refuses_remote_addresses_and_busy_ports_with_flag_errors() {
        let err = bind("0.0.0.0:0", false).unwrap_err().to_string();
        assert!(
            err.starts_with("--metrics") && err.contains("--metrics-allow-remote"),
            "{err}"
        );
        let taken = TcpListener::bind("127.0.0.1:0").unwrap();
        let text = taken.local_addr().unwrap().to_string();
        let err = bind(&text, false).unwrap_err().to_string();
        assert!(
            err.starts_with("--metrics") && err.contains("cannot listen"),
            "{err}"
        );
        assert!(bind("localhost", false).is_err());
    }
}
