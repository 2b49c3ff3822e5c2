//! Long-running checks of a playing daemon, run by hand (they are ignored by default, a
//! short version of the soak runs in CI):
//!
//! - `soak`: `play` of the garden scene while a mutated file (picture, scene, retarget,
//!   model) is dropped in every 2 s (or once the last edit was seen, on a slow host) and
//!   the good one restored a second later. It must not
//!   exit, apply every good edit, reject every broken one with one log line, and keep its
//!   resident memory flat within 5 MB. `SOAK_SECONDS` (default 600):
//!   `cargo test --release --test soak -- --ignored --nocapture soak_ten_minutes`
//! - `http_clients`: 50 client threads polling `/health` and 20 idle connections against a
//!   playing garden; `/health` must answer within 100 ms and playback must miss no more
//!   frames than in the same run's quiet phase before the clients:
//!   `cargo test --release --test soak -- --ignored --nocapture http_clients`

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use testkit::{TempDir, palette_png, write_whole};

/// A copy of `scenes/garden` in a fresh folder.
fn garden() -> TempDir {
    let d = TempDir::new("soak").unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/garden");
    for entry in std::fs::read_dir(src).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), d.path().join(entry.file_name())).unwrap();
    }
    d
}

/// A free loopback port (bound, read, released).
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Starts `play` on the garden, its log lines collected; waits until `/health` answers.
fn start_play(dir: &Path, seconds: u64, port: u16) -> (Child, Arc<Mutex<Vec<String>>>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .current_dir(dir)
        .args(["play", "scene.toml", "--sink", "null"])
        .args(["--seconds", &seconds.to_string()])
        .args(["--stats", "stats.json"])
        .args(["--metrics", &format!("127.0.0.1:{port}")])
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let lines = Arc::new(Mutex::new(Vec::new()));
    let (stderr, sink) = (child.stderr.take().unwrap(), lines.clone());
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            sink.lock().unwrap().push(line);
        }
    });
    let addr: SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();
    let started = Instant::now();
    while get(addr, "/health").is_none() {
        assert!(
            started.elapsed() < Duration::from_secs(300),
            "play did not start: {:?}",
            lines.lock().unwrap()
        );
        assert!(child.try_wait().unwrap().is_none(), "play exited early");
        std::thread::sleep(Duration::from_millis(200));
    }
    (child, lines)
}

/// One GET; the body, or `None` when nothing answers.
fn get(addr: SocketAddr, path: &str) -> Option<String> {
    let mut s = TcpStream::connect_timeout(&addr, Duration::from_secs(2)).ok()?;
    s.set_read_timeout(Some(Duration::from_secs(5))).ok()?;
    write!(s, "GET {path} HTTP/1.1\r\nHost: x\r\n\r\n").ok()?;
    let mut out = String::new();
    s.read_to_string(&mut out).ok()?;
    out.split_once("\r\n\r\n").map(|(_, body)| body.to_string())
}

/// A counter of the Prometheus page.
fn counter(page: &str, name: &str) -> u64 {
    page.lines()
        .find_map(|l| l.strip_prefix(name)?.trim().parse::<f64>().ok())
        .unwrap_or_else(|| panic!("no {name} in {page}")) as u64
}

/// Waits (up to 30 s) until the metrics counter `name` reaches `at_least`.
fn wait_for_counter(addr: SocketAddr, name: &str, at_least: u64) {
    let started = Instant::now();
    while started.elapsed() < Duration::from_secs(30) {
        if get(addr, "/metrics").is_some_and(|page| counter(&page, name) >= at_least) {
            return;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn rss_kb(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap()
}

/// Rewrites a prop's picture with its own bytes: a new modification time, so the scene
/// reloads (and reads the model file), while every input the model's hash covers stays.
fn touch_rock(dir: &Path) {
    let rock = std::fs::read(dir.join("rock.png")).unwrap();
    write_whole(&dir.join("rock.png"), &rock, true);
}

/// Puts the broken version of the `k`-th kind in place (picture, scene, retarget, model).
fn break_file(dir: &Path, k: usize, scene_text: &str) {
    match k % 4 {
        0 => write_whole(
            &dir.join("plantPurple.png"),
            &palette_png(&[1, 2, 3, 4]),
            true,
        ),
        1 => {
            let cut = scene_text.find("sway = {").unwrap() + 10;
            write_whole(&dir.join("scene.toml"), &scene_text.as_bytes()[..cut], true);
        }
        2 => write_whole(
            &dir.join("retarget.toml"),
            b"[bush]\ncomponent = \"bush\"\nsource = \"pendulum\"\namplitude_deg = 500\n",
            true,
        ),
        _ => {
            // A corrupt model file is read when the scene reloads.
            write_whole(
                &dir.join("scene.model"),
                b"inbetween-keymotions 2 5 0\nxx",
                true,
            );
            touch_rock(dir);
        }
    }
}

/// Puts the good version of the `k`-th kind back.
fn restore_file(dir: &Path, k: usize, good: &Good) {
    match k % 4 {
        0 => write_whole(&dir.join("plantPurple.png"), &good.picture, true),
        1 => write_whole(&dir.join("scene.toml"), good.scene.as_bytes(), true),
        2 => write_whole(&dir.join("retarget.toml"), good.retarget.as_bytes(), true),
        _ => {
            write_whole(&dir.join("scene.model"), &good.model, true);
            touch_rock(dir);
        }
    }
}

struct Good {
    picture: Vec<u8>,
    scene: String,
    retarget: String,
    model: Vec<u8>,
}

fn soak(seconds: u64) {
    let d = garden();
    let dir = d.path().to_path_buf();
    let port = free_port();
    let (mut child, lines) = start_play(&dir, seconds + 3600, port);
    let good = Good {
        picture: std::fs::read(dir.join("plantPurple.png")).unwrap(),
        scene: std::fs::read_to_string(dir.join("scene.toml")).unwrap(),
        retarget: std::fs::read_to_string(dir.join("retarget.toml")).unwrap(),
        model: std::fs::read(dir.join("scene.model")).unwrap(),
    };
    let pid = child.id();
    let addr: SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();
    let started = Instant::now();
    let mut rss = Vec::new();
    let mut round = 0;
    while started.elapsed() < Duration::from_secs(seconds) {
        let k = round % 4;
        break_file(&dir, k, &good.scene);
        std::thread::sleep(Duration::from_millis(1000));
        // On a loaded host a reload can take longer than the second: each edit is
        // seen on its own before the next one, so the counts below are exact.
        wait_for_counter(addr, "inbetween_reloads_rejected_total", round as u64 + 1);
        restore_file(&dir, k, &good);
        std::thread::sleep(Duration::from_millis(1000));
        wait_for_counter(addr, "inbetween_reloads_applied_total", round as u64 + 1);
        assert!(child.try_wait().unwrap().is_none(), "play exited");
        // Sampled once the good scene plays and the old one is freed and returned (two
        // folder checks after the reload): the resident size of one scene, not of a
        // reload in progress with old and new both held.
        std::thread::sleep(Duration::from_millis(2200));
        rss.push((started.elapsed().as_secs(), rss_kb(pid)));
        round += 1;
    }
    // Let the last reload finish, then read the counters and stop.
    std::thread::sleep(Duration::from_secs(3));
    let page = get(addr, "/metrics").expect("metrics answer");
    let applied = counter(&page, "inbetween_reloads_applied_total");
    let rejected = counter(&page, "inbetween_reloads_rejected_total");
    // SAFETY: signalling our own child.
    unsafe { libc::kill(pid as i32, libc::SIGTERM) };
    let status = child.wait().unwrap();
    let log = lines.lock().unwrap().clone();
    let rejection_lines = log.iter().filter(|l| l.contains("reload rejected")).count() as u64;
    // Memory after the first minute (allocator pools and caches fill up first).
    let settled: Vec<u64> = rss
        .iter()
        .filter(|(t, _)| *t >= 60.min(seconds / 3))
        .map(|(_, kb)| *kb)
        .collect();
    let (lo, hi) = (
        *settled.iter().min().unwrap(),
        *settled.iter().max().unwrap(),
    );
    let third = (settled.len() / 3).max(1);
    let mean = |v: &[u64]| v.iter().sum::<u64>() / v.len().max(1) as u64;
    println!(
        "soak {seconds} s: {round} rounds, applied {applied}, rejected {rejected}, rejection log \
         lines {rejection_lines}, RSS {lo}..{hi} kB (spread {} kB; mean of the first third \
         {} kB, of the last third {} kB), exit {status:?}",
        hi - lo,
        mean(&settled[..third]),
        mean(&settled[settled.len() - third..]),
    );
    assert_eq!(status.code(), Some(0), "exit 0 on SIGTERM");
    assert_eq!(rejected, round as u64, "every broken file rejected");
    assert_eq!(applied, round as u64, "every good file applied");
    assert_eq!(rejection_lines, rejected, "one log line per rejection");
    assert!(hi - lo <= 5 * 1024, "RSS flat within 5 MB: {lo}..{hi} kB");
}

#[test]
fn soak_twenty_seconds() {
    soak(20);
}

#[test]
#[ignore = "ten minutes; run by hand (see the file's doc)"]
fn soak_ten_minutes() {
    let seconds = std::env::var("SOAK_SECONDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(600);
    soak(seconds);
}

/// Latencies of `/health` polls made by `clients` threads for `during`.
fn poll_health(addr: SocketAddr, clients: usize, during: Duration) -> Vec<Duration> {
    let stop = Arc::new(AtomicBool::new(false));
    let all = Arc::new(Mutex::new(Vec::new()));
    let threads: Vec<_> = (0..clients)
        .map(|_| {
            let (stop, all) = (stop.clone(), all.clone());
            std::thread::spawn(move || {
                let mut mine = Vec::new();
                while !stop.load(Ordering::Relaxed) {
                    let t = Instant::now();
                    let body = get(addr, "/health").expect("health answers");
                    assert!(body.contains("\"status\":\"ok\""), "{body}");
                    mine.push(t.elapsed());
                    std::thread::sleep(Duration::from_millis(20));
                }
                all.lock().unwrap().extend(mine);
            })
        })
        .collect();
    std::thread::sleep(during);
    stop.store(true, Ordering::Relaxed);
    for t in threads {
        t.join().unwrap();
    }
    let mut v = Arc::try_unwrap(all).unwrap().into_inner().unwrap();
    v.sort();
    v
}

#[test]
#[ignore = "a minute of load; run by hand (see the file's doc)"]
fn http_clients() {
    let d = garden();
    let port = free_port();
    let (mut child, _) = start_play(d.path(), 3600, port);
    let addr: SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();
    let phase = Duration::from_secs(30);
    let misses = || {
        counter(
            &get(addr, "/metrics").unwrap(),
            "inbetween_frame_misses_total",
        )
    };
    let quiet_start = misses();
    std::thread::sleep(phase);
    let quiet = misses() - quiet_start;
    // Twenty idle connections, reopened whenever the server's deadline closes one.
    let stop = Arc::new(AtomicBool::new(false));
    let idle_stop = stop.clone();
    let idle = std::thread::spawn(move || {
        let mut open: Vec<TcpStream> = Vec::new();
        while !idle_stop.load(Ordering::Relaxed) {
            open.retain(|s| {
                let mut b = [0u8; 1];
                s.set_nonblocking(true).unwrap();
                !matches!((&*s).read(&mut b), Ok(0))
            });
            while open.len() < 20 {
                open.push(TcpStream::connect(addr).unwrap());
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    });
    let loaded_start = misses();
    let latencies = poll_health(addr, 50, phase);
    let loaded = misses() - loaded_start;
    stop.store(true, Ordering::Relaxed);
    idle.join().unwrap();
    // SAFETY: signalling our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    child.wait().unwrap();
    let pct = |q: f64| latencies[((latencies.len() - 1) as f64 * q) as usize];
    println!(
        "http: {} /health answers from 50 clients beside 20 idle connections: p50 {:?}, p99 \
         {:?}, max {:?}; misses {quiet} in the quiet 30 s, {loaded} in the loaded 30 s",
        latencies.len(),
        pct(0.5),
        pct(0.99),
        latencies.last().unwrap()
    );
    assert!(*latencies.last().unwrap() < Duration::from_millis(100));
    assert!(
        loaded <= quiet,
        "misses {loaded} under load, {quiet} without"
    );
}
