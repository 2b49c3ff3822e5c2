//! `inbetween style play` in a real window under Xvfb: the scripted style curve plays and a
//! screenshot of the X screen shows the figure and the style pad; with xdotool, a simulated
//! press-and-drag in the pad steers the figure. Skipped (with a printed reason) where the
//! tools are not installed; in CI (`CI=true`, where `.ci/run` installs them) they must be there.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use testkit::tools_or_skip;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("inbetween-style-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Fits a small boxer model (M up to 3) for the window tests.
fn model(dir: &Path) -> Option<PathBuf> {
    let data = testkit::shared_data()?;
    let model = dir.join("boxer.json");
    let status = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .args(["style", "fit"])
        .arg(data.join("public/mocap/Boxing_Toes.bvh"))
        .args(["--max-components", "3", "-o"])
        .arg(&model)
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    Some(model)
}

fn xvfb(script: &str) {
    let status = testkit::run_on_x_server("1280x720x24", script);
    assert!(status.success(), "under Xvfb: {script}");
}

/// Light pixels (all channels >= 190) in a rectangle of the screenshot.
fn light(img: &image::RgbImage, x: std::ops::Range<u32>, y: std::ops::Range<u32>) -> usize {
    y.flat_map(|y| x.clone().map(move |x| (x, y)))
        .filter(|&(x, y)| img.get_pixel(x, y).0.iter().all(|&c| c >= 190))
        .count()
}

/// The topmost row with a light figure pixel right of the pad, in a window screenshot.
fn head_row(img: &image::RgbImage) -> u32 {
    (0..640)
        .find(|&y| (340..960).any(|x| img.get_pixel(x, y).0.iter().all(|&c| c >= 190)))
        .unwrap_or(640)
}

#[test]
fn scripted_path_plays_in_a_window_and_the_screenshot_shows_figure_and_pad() {
    if !tools_or_skip(&["Xvfb", "import"]) {
        return;
    }
    let dir = scratch("window");
    let Some(model) = model(&dir) else { return };
    let curve = dir.join("curve.csv");
    let m = inbetween::style::model::StyleModel::load(&model).unwrap();
    let r = m.style_ranges();
    let rows: String = (0..300)
        .map(|i| {
            let a = std::f64::consts::TAU * f64::from(i) / 300.0;
            let h = 0.5 * (r[0].0 + r[0].1) + 0.3 * (r[0].1 - r[0].0) * a.cos();
            let reach = 0.5 * (r[1].0 + r[1].1) + 0.3 * (r[1].1 - r[1].0) * a.sin();
            format!("{h},{reach}\n")
        })
        .collect();
    std::fs::write(&curve, rows).unwrap();
    let shot = dir.join("shot.png");
    xvfb(&format!(
        "'{bin}' style play '{model}' --path '{curve}' --sink window --frames 120 & pid=$!; \
         sleep 2.5; import -window root '{shot}'; wait $pid",
        bin = env!("CARGO_BIN_EXE_inbetween"),
        model = model.display(),
        curve = curve.display(),
        shot = shot.display()
    ));
    let img = image::open(&shot).unwrap().to_rgb8();
    assert!(light(&img, 340..960, 0..640) > 200, "figure on screen");
    assert!(
        light(&img, 0..300, 400..640) > 50,
        "style pad dots on screen"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn dragging_in_the_pad_steers_the_figure() {
    if !tools_or_skip(&["Xvfb", "import", "xdotool"]) {
        return;
    }
    let dir = scratch("drag");
    let Some(model) = model(&dir) else { return };
    let (tall, crouch) = (dir.join("tall.png"), dir.join("crouch.png"));
    // Drag from the tallest training frame's style value to the lowest one's (both where the
    // pad shows training dots), in a 960x640 window.
    let m = inbetween::style::model::StyleModel::load(&model).unwrap();
    let pad = inbetween::style::draw::PadLayout::new((960, 640), &m.style_ranges());
    let frames: Vec<&[f64]> = m.training_styles.chunks_exact(2).collect();
    let high = pad.to_pixel(frames.iter().max_by(|a, b| a[0].total_cmp(&b[0])).unwrap());
    let low = pad.to_pixel(frames.iter().min_by(|a, b| a[0].total_cmp(&b[0])).unwrap());
    let mid = ((high.0 + low.0) / 2, (high.1 + low.1) / 2);
    // Positions are relative to the window (xdotool --window, import -window).
    xvfb(&format!(
        "'{bin}' style play '{model}' --sink window --frames 180 & pid=$!; \
         w=$(timeout 60 xdotool search --sync --name 'inbetween style' | head -n 1); sleep 1; \
         xdotool mousemove --window $w {hx} {hy}; sleep 0.2; xdotool mousedown 1; sleep 1; \
         import -window $w '{tall}'; \
         xdotool mousemove --window $w {mx} {my}; sleep 0.2; xdotool mousemove --window $w {lx} {ly}; \
         sleep 1; import -window $w '{crouch}'; xdotool mouseup 1; wait $pid",
        bin = env!("CARGO_BIN_EXE_inbetween"),
        model = model.display(),
        tall = tall.display(),
        crouch = crouch.display(),
        hx = high.0,
        hy = high.1,
        mx = mid.0,
        my = mid.1,
        lx = low.0,
        ly = low.1,
    ));
    let (a, b) = (
        image::open(&tall).unwrap().to_rgb8(),
        image::open(&crouch).unwrap().to_rgb8(),
    );
    assert!(
        head_row(&b) > head_row(&a) + 20,
        "head row {} -> {}",
        head_row(&a),
        head_row(&b)
    );
    std::fs::remove_dir_all(&dir).ok();
}
