//! A tiny monitoring endpoint on std::net: `GET /metrics` (Prometheus text format) and
//! `GET /health` (JSON: fresh frames in the last second, last reload outcome). One thread,
//! one connection at a time, short timeouts: it is for a local scraper, not the internet.
//! Loopback only unless the caller explicitly allows other addresses.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::Arc;
use std::time::Duration;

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

/// Serves the endpoint on a background thread for the life of the process.
pub fn serve(listener: TcpListener, metrics: Arc<Metrics>) -> std::io::Result<()> {
    std::thread::Builder::new()
        .name("metrics-http".into())
        .spawn(move || {
            for stream in listener.incoming().flatten() {
                if let Err(e) = answer(stream, &metrics) {
                    tracing::debug!("metrics request failed: {e}");
                }
            }
        })?;
    Ok(())
}

fn answer(stream: TcpStream, metrics: &Metrics) -> std::io::Result<()> {
    stream.set_read_timeout(Some(Duration::from_secs(2)))?;
    stream.set_write_timeout(Some(Duration::from_secs(2)))?;
    let mut reader = BufReader::new(stream.try_clone()?);
    let mut request_line = String::new();
    reader.by_ref().take(8192).read_line(&mut request_line)?;
    // Drain the headers so the client sees a clean close.
    let mut line = String::new();
    while reader.by_ref().take(8192).read_line(&mut line)? > 2 {
        line.clear();
    }
    let mut parts = request_line.split_whitespace();
    let (method, target) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
    let path = target.split('?').next().unwrap_or("");
    let (status, kind, body) = match (method, path) {
        ("GET", "/metrics") => (
            "200 OK",
            "text/plain; version=0.0.4",
            metrics.snapshot().prometheus(),
        ),
        ("GET", "/health") => {
            let s = metrics.snapshot();
            let body = serde_json::json!({
                "status": "ok",
                "frames_presented_last_second": metrics.fresh_last_second(),
                "frames_presented": s.frames_presented,
                "misses": s.misses,
                "last_reload": s.last_reload,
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
    let mut out = stream;
    write!(
        out,
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )?;
    out.flush()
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
        metrics.record_presentation(false, None, None, None);
        serve(listener, metrics).unwrap();
        let m = get(addr, "/metrics");
        assert!(m.starts_with("HTTP/1.1 200 OK"), "{m}");
        assert!(m.contains("inbetween_frame_misses_total 1"), "{m}");
        let h = get(addr, "/health");
        assert!(h.contains("\"status\":\"ok\""), "{h}");
        assert!(get(addr, "/nope").starts_with("HTTP/1.1 404"));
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
