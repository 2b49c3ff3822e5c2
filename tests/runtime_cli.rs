//! `inbetween play` as a process: bad flag values exit with code 2 and a clear message,
//! SIGTERM finishes the frame, writes the stats and exits 0, systemd gets READY, WATCHDOG
//! and STOPPING notifications, and the headless file sinks write well-formed files.

use std::os::unix::net::UnixDatagram;
use std::path::PathBuf;
use std::process::{Command, Output};
use std::time::Duration;

fn inbetween(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .args(args)
        .env("DISPLAY", "")
        .output()
        .unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("inbetween-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn bad_values_exit_2_with_a_message_naming_the_flag() {
    let busy = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let busy_addr = busy.local_addr().unwrap().to_string();
    let cases: [(&[&str], &str); 7] = [
        (&["play", "--sink", "vga"], "--sink"),
        (&["play", "--size", "0x0"], "--size"),
        (&["play", "--size", "wide"], "--size"),
        (&["play", "no-such-scene.toml"], "no-such-scene.toml"),
        (&["play", "--metrics", &busy_addr], "--metrics"),
        (&["play", "--rotate", "45"], "--rotate"),
        (&["bench", "--seconds=0"], "--seconds"),
    ];
    for (args, needle) in cases {
        let out = inbetween(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(needle),
            "{args:?} should mention {needle}: {err}"
        );
        println!("{args:?} -> {}", err.trim());
    }
}

#[test]
fn sigterm_finishes_writes_stats_and_exits_0_and_systemd_hears_about_it() {
    let dir = scratch("term");
    let socket_path = dir.join("notify.sock");
    let socket = UnixDatagram::bind(&socket_path).unwrap();
    socket
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let stats = dir.join("stats.json");
    let mut child = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .args(["play", "--sink", "null", "--stats"])
        .arg(&stats)
        .env("DISPLAY", "")
        .env("NOTIFY_SOCKET", &socket_path)
        .env("WATCHDOG_USEC", "200000")
        .spawn()
        .unwrap();
    let mut heard = Vec::new();
    let mut buf = [0u8; 256];
    while heard.len() < 3 {
        let n = socket.recv(&mut buf).unwrap();
        heard.push(String::from_utf8_lossy(&buf[..n]).into_owned());
    }
    assert_eq!(heard[0], "READY=1");
    assert!(heard[1..].iter().all(|m| m == "WATCHDOG=1"), "{heard:?}");
    std::thread::sleep(Duration::from_millis(500));
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0), "{status}");
    let last = loop {
        let n = socket.recv(&mut buf).unwrap();
        let m = String::from_utf8_lossy(&buf[..n]).into_owned();
        if m != "WATCHDOG=1" {
            break m;
        }
    };
    assert_eq!(last, "STOPPING=1");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert!(s["frames_presented"].as_u64().unwrap() >= 15, "{s}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn y4m_and_gif_sinks_write_well_formed_files() {
    let dir = scratch("files");
    let y4m = dir.join("out.y4m");
    let out = inbetween(&[
        "play",
        "--frames",
        "12",
        "--size",
        "160x90",
        "--sink",
        &format!("y4m:{}", y4m.display()),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&y4m).unwrap();
    let header = b"YUV4MPEG2 W160 H90 F30:1 Ip A1:1 C420jpeg\n";
    assert!(bytes.starts_with(header));
    let frame = 6 + 160 * 90 + 2 * 80 * 45;
    assert_eq!(bytes.len(), header.len() + 12 * frame);
    let gif_path = dir.join("out.gif");
    let out = inbetween(&[
        "play",
        "--frames",
        "8",
        "--size",
        "160x90",
        "--sink",
        &format!("gif:{}", gif_path.display()),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut decoder = gif::DecodeOptions::new()
        .read_info(std::fs::File::open(&gif_path).unwrap())
        .unwrap();
    let mut frames = 0;
    while let Some(f) = decoder.read_next_frame().unwrap() {
        assert_eq!((f.width, f.height), (160, 90));
        frames += 1;
    }
    assert_eq!(frames, 8);
    std::fs::remove_dir_all(&dir).unwrap();
}
