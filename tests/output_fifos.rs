//! Outputs never block in `open` (issue 26, finding 10): `play --stats FIFO`, `--sink
//! y4m:FIFO` and `--sink gif:FIFO` with nobody reading the FIFO end at once with exit code 2
//! naming it (they used to hang in `open()`, deaf to SIGTERM), and a FIFO that is read
//! still gets the y4m stream.
//!
//! `INBETWEEN_UNDER_TEST=/path/to/inbetween` runs them against another build.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use testkit::{TempDir, make_fifo};

fn inbetween() -> Command {
    let bin = std::env::var_os("INBETWEEN_UNDER_TEST").map_or_else(
        || PathBuf::from(env!("CARGO_BIN_EXE_inbetween")),
        PathBuf::from,
    );
    Command::new(bin)
}

/// How a run ended: its exit code and standard error, or `None` when it was still
/// running after `limit`; then it got SIGTERM, and `ended_by_term` says whether that ended
/// it within two seconds (SIGKILL otherwise).
struct Ended {
    code: Option<i32>,
    stderr: String,
    hung: bool,
    ended_by_term: bool,
}

fn run(args: &[&std::ffi::OsStr], limit: Duration) -> Ended {
    let mut child = inbetween()
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    let (mut hung, mut ended_by_term) = (false, false);
    while child.try_wait().unwrap().is_none() {
        if started.elapsed() > limit {
            hung = true;
            // SAFETY: kill(2) with the child's pid and a signal number.
            unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
            let term = Instant::now();
            while term.elapsed() < Duration::from_secs(2) {
                if child.try_wait().unwrap().is_some() {
                    ended_by_term = true;
                    break;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            let _ = child.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let status = child.wait().unwrap();
    let mut stderr = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    Ended {
        code: status.code(),
        stderr,
        hung,
        ended_by_term,
    }
}

fn assert_refused(ended: &Ended, fifo: &Path) {
    assert!(
        !ended.hung,
        "hung on the FIFO (then {} by SIGTERM)",
        if ended.ended_by_term {
            "ended"
        } else {
            "not even ended"
        }
    );
    assert_eq!(ended.code, Some(2), "{}", ended.stderr);
    let name = fifo.display().to_string();
    assert!(
        ended.stderr.contains(&name) && ended.stderr.contains("pipe"),
        "{}",
        ended.stderr
    );
}

#[test]
fn outputs_that_are_fifos_nobody_reads_are_refused_at_once() {
    let dir = TempDir::new("output-fifos").unwrap();
    let limit = Duration::from_secs(30);
    for (i, sink) in ["y4m", "gif"].iter().enumerate() {
        let fifo = dir.path().join(format!("out{i}.{sink}"));
        make_fifo(&fifo);
        let mut spec = std::ffi::OsString::from(format!("{sink}:"));
        spec.push(&fifo);
        let args = [
            "play".as_ref(),
            "--sink".as_ref(),
            &*spec,
            "--frames".as_ref(),
            "3".as_ref(),
        ];
        assert_refused(&run(&args, limit), &fifo);
    }
    let fifo = dir.path().join("stats.json");
    make_fifo(&fifo);
    let args = [
        "play".as_ref(),
        "--sink".as_ref(),
        "null".as_ref(),
        "--frames".as_ref(),
        "3".as_ref(),
        "--stats".as_ref(),
        fifo.as_os_str(),
    ];
    assert_refused(&run(&args, limit), &fifo);
}

#[test]
fn a_fifo_with_a_reader_still_gets_the_y4m_stream() {
    let dir = TempDir::new("output-fifo-read").unwrap();
    let fifo = dir.path().join("out.y4m");
    make_fifo(&fifo);
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            std::fs::File::open(&fifo)
                .unwrap()
                .read_to_end(&mut bytes)
                .unwrap();
            bytes
        })
    };
    // Give the reader time to open its end first.
    std::thread::sleep(Duration::from_millis(300));
    let mut spec = std::ffi::OsString::from("y4m:");
    spec.push(&fifo);
    let args = [
        "play".as_ref(),
        "--sink".as_ref(),
        &*spec,
        "--frames".as_ref(),
        "3".as_ref(),
    ];
    let ended = run(&args, Duration::from_secs(60));
    assert!(!ended.hung && ended.code == Some(0), "{}", ended.stderr);
    let bytes = reader.join().unwrap();
    assert!(bytes.starts_with(b"YUV4MPEG2 "), "{} bytes", bytes.len());
    assert_eq!(
        bytes.windows(6).filter(|w| w == b"FRAME\n").count(),
        3,
        "three frames"
    );
}
