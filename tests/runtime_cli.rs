//! `inbetween play` as a process: bad flag values exit with code 2 and a clear message,
//! SIGTERM finishes the frame, writes the stats and exits 0, systemd gets READY, WATCHDOG
//! and STOPPING notifications, the headless file sinks write well-formed files, and `bench`
//! writes its report with the host reference.

use std::os::unix::net::UnixDatagram;
use std::path::PathBuf;
use std::process::{Command, Output};
use std::time::Duration;

use testkit::tools_or_skip;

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
    let dir = scratch("bad");
    let broken = dir.join("broken-scene.toml");
    std::fs::write(&broken, "[scene]\nsize = [480, \n").unwrap();
    let broken = broken.to_str().unwrap();
    let cases: [(&[&str], &str); 27] = [
        (&["play", "--sink", "vga"], "--sink"),
        (&["play", "--sink", "png:"], "--sink"),
        // No display in these tests (DISPLAY is empty).
        (&["play", "--sink", "window"], "--sink"),
        (
            &["play", "--sink", "gif:/no/such/folder/a.gif"],
            "/no/such/folder",
        ),
        (&["play", "--size", "0x0"], "--size"),
        (&["play", "--size", "wide"], "--size"),
        (&["play", "--size", "100000x10"], "--size"),
        (&["play", "no-such-scene.toml"], "no-such-scene.toml"),
        (&["play", broken], "broken-scene.toml"),
        (
            &["play", "--retarget", "no-such-retarget.toml"],
            "no-such-retarget.toml",
        ),
        (&["play", "--metrics", &busy_addr], "--metrics"),
        (&["play", "--metrics", "localhost"], "--metrics"),
        (&["play", "--metrics", "8.8.8.8:9090"], "--metrics"),
        (&["play", "--rotate", "45"], "--rotate"),
        (&["play", "--fps", "0"], "--fps"),
        (&["play", "--fps", "1000"], "--fps"),
        (&["play", "--seconds", "-1"], "--seconds"),
        (&["play", "--seconds", "nan"], "--seconds"),
        (&["play", "--frames", "0"], "--frames"),
        (&["play", "--seed", "many"], "--seed"),
        (&["play", "--epoch", "99999999999"], "--epoch"),
        (
            &["play", "--crossfade-frames", "100000"],
            "--crossfade-frames",
        ),
        (&["play", "--stats", "/no/such/folder/s.json"], "--stats"),
        (
            &["play", "--screenshot-dir", "/no/such/folder"],
            "--screenshot-dir",
        ),
        (&["bench", "--seconds=0"], "--seconds"),
        (&["bench", "--size", "0x0"], "--size"),
        (&["bench", "--json", "/no/such/folder/b.json"], "--json"),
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
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Starts a 3 s headless run of the demo with `seed` on `epoch`, writing PNGs into `dir`.
fn start_demo(dir: &std::path::Path, seed: &str, epoch: u64) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .args([
            "play",
            "--seconds",
            "3",
            "--size",
            "240x135",
            "--seed",
            seed,
        ])
        .args(["--epoch", &epoch.to_string(), "--sink"])
        .arg(format!("png:{}", dir.display()))
        .env("DISPLAY", "")
        .spawn()
        .unwrap()
}

/// The PNGs in `dir`, by file name.
fn frames_in(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let name = e.file_name().to_string_lossy().into_owned();
            (name, std::fs::read(e.path()).unwrap())
        })
        .collect();
    files.sort();
    files
}

#[test]
fn the_seed_flag_reaches_the_scene_motion() {
    let dir = scratch("seed");
    // Three daemons on one clock whose frame 0 was 100 s ago: the sways are well under way
    // (at frame 0 every sway is at rest, whatever the seed), and the runs share frames.
    let epoch = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs()
        - 100;
    let runs = [("one", "1"), ("again", "1"), ("two", "2")];
    let children: Vec<_> = runs
        .iter()
        .map(|(name, seed)| start_demo(&dir.join(name), seed, epoch))
        .collect();
    for mut child in children {
        assert!(child.wait().unwrap().success());
    }
    let [one, again, two] = runs.map(|(name, _)| frames_in(&dir.join(name)));
    let (mut same, mut differ) = (0, 0);
    for (name, bytes) in &one {
        if let Some((_, b)) = again.iter().find(|(n, _)| n == name) {
            assert!(bytes == b, "seed 1 twice: {name} differs");
            same += 1;
        }
        if let Some((_, b)) = two.iter().find(|(n, _)| n == name) {
            assert!(bytes != b, "seeds 1 and 2 draw {name} alike");
            differ += 1;
        }
    }
    println!("{same} frames equal under one seed, {differ} differ between two");
    assert!(
        same >= 10 && differ >= 10,
        "{same} and {differ} frames compared"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A daemon that must not outlive a failed test (it plays until told to stop).
struct KillOnDrop(std::process::Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn sigterm_finishes_writes_stats_and_exits_0_and_systemd_hears_about_it() {
    let dir = scratch("term");
    let socket_path = dir.join("notify.sock");
    let socket = UnixDatagram::bind(&socket_path).unwrap();
    socket
        .set_read_timeout(Some(Duration::from_secs(30)))
        .unwrap();
    let stats = dir.join("stats.json");
    let child = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .args(["play", "--sink", "null", "--stats"])
        .arg(&stats)
        .env("DISPLAY", "")
        .env("NOTIFY_SOCKET", &socket_path)
        .env("WATCHDOG_USEC", "200000")
        .spawn()
        .unwrap();
    let mut child = KillOnDrop(child);
    let mut heard = Vec::new();
    let mut buf = [0u8; 256];
    while heard.len() < 3 {
        let n = socket.recv(&mut buf).expect("a notification within 30 s");
        heard.push(String::from_utf8_lossy(&buf[..n]).into_owned());
    }
    assert_eq!(heard[0], "READY=1");
    assert!(heard[1..].iter().all(|m| m == "WATCHDOG=1"), "{heard:?}");
    std::thread::sleep(Duration::from_millis(500));
    let killed = Command::new("kill")
        .args(["-TERM", &child.0.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = child.0.wait().unwrap();
    assert_eq!(status.code(), Some(0), "{status}");
    let last = loop {
        let n = socket.recv(&mut buf).expect("a notification within 30 s");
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
    let header = b"YUV4MPEG2 W160 H90 F30:1 Ip A1:1 C420jpeg XYSCSS=420JPEG XCOLORRANGE=FULL\n";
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
    let (mut frames, mut hundredths) = (0, 0);
    while let Some(f) = decoder.read_next_frame().unwrap() {
        assert_eq!((f.width, f.height), (160, 90));
        frames += 1;
        hundredths += u32::from(f.delay);
    }
    // One image per fresh frame (a repeat lengthens the last one): 8 deadlines at 30 fps
    // last 27 hundredths however many were fresh.
    assert!((1..=8).contains(&frames), "{frames} images");
    assert_eq!(hundredths, 27);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Mean absolute difference per RGB channel (0..=255) of two PNG files of one size.
fn png_difference(a: &std::path::Path, b: &std::path::Path) -> f64 {
    let (a, b) = (
        image::open(a).unwrap().to_rgb8(),
        image::open(b).unwrap().to_rgb8(),
    );
    assert_eq!(a.dimensions(), b.dimensions());
    let total: u64 = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(x, y)| x.abs_diff(*y) as u64)
        .sum();
    total as f64 / a.as_raw().len() as f64
}

#[test]
fn ffmpeg_decodes_the_y4m_stream_to_the_png_sinks_colours() {
    if !tools_or_skip(&["ffmpeg"]) {
        return;
    }
    let dir = scratch("y4m-colours");
    let y4m = dir.join("out.y4m");
    let pngs = dir.join("png");
    for sink in [
        format!("y4m:{}", y4m.display()),
        format!("png:{}", pngs.display()),
    ] {
        let out = inbetween(&["play", "--frames", "12", "--sink", &sink]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    // The y4m stream's 12th frame is frame 11 unless the producer missed a deadline (then
    // it repeats an earlier one): compare it with the PNG sink's frame that matches best.
    let decoded = dir.join("decoded.png");
    let out = Command::new("ffmpeg")
        .args(["-v", "error", "-f", "yuv4mpegpipe", "-i"])
        .arg(&y4m)
        .args(["-vf", "select=eq(n\\,11)", "-frames:v", "1", "-y"])
        .arg(&decoded)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let difference = std::fs::read_dir(&pngs)
        .unwrap()
        .map(|e| png_difference(&decoded, &e.unwrap().path()))
        .fold(f64::INFINITY, f64::min);
    eprintln!(
        "ffmpeg's decoding of the y4m frame differs from the PNG sink's by {difference:.2} of 255"
    );
    assert!(difference <= 3.0, "mean difference {difference} of 255");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bench_reports_the_pipeline_and_the_host_reference_as_json() {
    let dir = scratch("bench");
    let json = dir.join("bench.json");
    let out = inbetween(&[
        "bench",
        "--seconds",
        "1",
        "--size",
        "320x180",
        "--json",
        json.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("arithmetic unit") && stdout.contains("memory unit"),
        "{stdout}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(report["frames_presented"], 30, "{report}");
    assert_eq!(report["size"], serde_json::json!([320, 180]));
    // The first control swap is sent 0.7 s in, so one second shows at least one.
    assert!(
        report["control_latency"]["count"].as_u64().unwrap() >= 1,
        "{report}"
    );
    for unit in ["arithmetic", "memory"] {
        let times = &report["host_reference"][unit];
        assert!(times["unit_ms"].as_f64().unwrap() > 0.5, "{unit}: {times}");
        // One unit each period for the whole (one second) run.
        assert_eq!(times["time"]["count"], 30, "{unit}: {times}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
