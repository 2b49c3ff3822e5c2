//! The window sink for real, under Xvfb: the daemon opens a window, presents frames, a
//! screenshot of the X screen shows the picture, and it exits cleanly; and when the X
//! server dies under it, it exits with the documented display-lost code after writing its
//! stats. Skipped (with a printed reason) where Xvfb is not installed; CI installs it.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use testkit::tools_or_skip;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("inbetween-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A test-pattern file (640x360 canvas, default colours) in `dir`, so the picture is known
/// whatever a bare `play` shows by default.
fn pattern_file(dir: &Path) -> PathBuf {
    let file = dir.join("pattern.toml");
    std::fs::write(&file, "[test_pattern]\ncanvas = [640, 360]\n").unwrap();
    file
}

fn stats(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn window_under_xvfb_shows_the_test_pattern_and_exits_cleanly() {
    if !tools_or_skip(&["Xvfb", "import"]) {
        return;
    }
    let dir = scratch("window");
    let (shot, stats_file) = (dir.join("shot.png"), dir.join("stats.json"));
    let script = format!(
        "'{bin}' play '{pattern}' --frames 150 --stats '{stats}' & pid=$!; sleep 3; \
         import -window root '{shot}'; wait $pid",
        bin = env!("CARGO_BIN_EXE_inbetween"),
        pattern = pattern_file(&dir).display(),
        stats = stats_file.display(),
        shot = shot.display()
    );
    let status = testkit::run_on_x_server("1280x720x24", &script);
    assert!(status.success(), "play under Xvfb: {status}");
    let s = stats(&stats_file);
    assert_eq!(s["frames_presented"], 150, "{s}");
    println!(
        "window run: {} misses, production p99 {} ms",
        s["misses"], s["production"]["p99_ms"]
    );
    // The screenshot shows the pattern: its canvas colour fills most of a 640x360 window
    // and the bar colour is there too.
    let img = image::open(&shot).unwrap().to_rgb8();
    let count = |rgb: [u8; 3]| img.pixels().filter(|p| p.0 == rgb).count();
    let (canvas, bar) = (count([32, 48, 96]), count([240, 200, 64]));
    println!(
        "screenshot {}: {canvas} canvas pixels, {bar} bar pixels",
        shot.display()
    );
    assert!(canvas > 640 * 360 / 2, "canvas pixels: {canvas}");
    assert!(bar > 1000, "bar pixels: {bar}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn losing_the_x_server_exits_with_the_display_lost_code() {
    if !tools_or_skip(&["Xvfb"]) {
        return;
    }
    let dir = scratch("xlost");
    let stats_file = dir.join("stats.json");
    // Its own X server, so the test can kill it (none of the other tests' starts meanwhile).
    let _one_at_a_time = testkit::x_server_lock();
    let mut xvfb = testkit::XServer::start("800x600x24");
    let mut play = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .arg("play")
        .arg(pattern_file(&dir))
        .args(["--sink", "window", "--stats"])
        .arg(&stats_file)
        .env("DISPLAY", xvfb.display())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(2));
    xvfb.kill();
    let status = play.wait().unwrap();
    assert_eq!(
        status.code(),
        Some(inbetween::runtime::sink::EXIT_DISPLAY_LOST),
        "{status}"
    );
    let s = stats(&stats_file);
    assert!(s["frames_presented"].as_u64().unwrap() > 10, "{s}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn kiosk_fills_the_screen_rendered_at_its_resolution() {
    if !tools_or_skip(&["Xvfb", "import"]) {
        return;
    }
    let dir = scratch("kiosk");
    let shot = dir.join("shot.png");
    let script = format!(
        "'{bin}' play '{pattern}' --kiosk --frames 120 & pid=$!; sleep 3; \
         import -window root '{shot}'; wait $pid",
        bin = env!("CARGO_BIN_EXE_inbetween"),
        pattern = pattern_file(&dir).display(),
        shot = shot.display()
    );
    let status = testkit::run_on_x_server("1280x720x24", &script);
    assert!(status.success(), "kiosk under Xvfb: {status}");
    // The 640x360 pattern is drawn at 1280x720 (the screen's own resolution, same aspect):
    // its canvas colour reaches every corner, and the bar is drawn at twice its size.
    let img = image::open(&shot).unwrap().to_rgb8();
    for (x, y) in [(0, 0), (1279, 0), (0, 719), (1279, 719)] {
        assert_eq!(img.get_pixel(x, y).0, [32, 48, 96], "corner ({x}, {y})");
    }
    // A 40x120 bar at 2x is 80x240 pixels; a screenshot taken while the window updates
    // may catch part of the bar at two positions, so allow up to twice that.
    let bar = img.pixels().filter(|p| p.0 == [240, 200, 64]).count();
    assert!(
        (80 * 240..=2 * 80 * 240).contains(&bar),
        "bar pixels at 2x: {bar}"
    );
    let tallest = (0..1280)
        .map(|x| {
            (0..720)
                .filter(|&y| img.get_pixel(x, y).0 == [240, 200, 64])
                .count()
        })
        .max()
        .unwrap();
    assert!(
        tallest > 120,
        "the bar is drawn taller than at 1x: {tallest}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_embedded_demo_plays_in_a_window() {
    if !tools_or_skip(&["Xvfb", "import"]) {
        return;
    }
    let dir = scratch("demo-window");
    let (shot, stats_file) = (dir.join("shot.png"), dir.join("stats.json"));
    let script = format!(
        "'{bin}' play --frames 120 --stats '{stats}' & pid=$!; sleep 3; \
         import -window root '{shot}'; wait $pid",
        bin = env!("CARGO_BIN_EXE_inbetween"),
        stats = stats_file.display(),
        shot = shot.display()
    );
    let status = testkit::run_on_x_server("1280x720x24", &script);
    assert!(status.success(), "demo under Xvfb: {status}");
    assert_eq!(stats(&stats_file)["frames_presented"], 120);
    // The 480x270 demo opens at zoom 2 on the 1280x720 screen (the largest whole zoom that
    // fits 90 % of it): its sky (#9fd3f0) fills most of a 960x540 window, far more than the
    // canvas's own 129,600 pixels, and the robot's blue is there.
    let img = image::open(&shot).unwrap().to_rgb8();
    let sky = img.pixels().filter(|p| p.0 == [0x9f, 0xd3, 0xf0]).count();
    let blue = img
        .pixels()
        .filter(|p| p.0[2] > 150 && p.0[0] < 110 && p.0[1] < 160)
        .count();
    println!(
        "demo screenshot {}: {sky} sky pixels, {blue} robot-blue pixels",
        shot.display()
    );
    assert!(sky > 960 * 540 / 2, "sky pixels: {sky}");
    assert!(blue > 500, "robot pixels: {blue}");
}
