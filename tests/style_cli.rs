//! `inbetween style fit | eval | play` end to end on the shared motion capture: a model file
//! is written atomically and reloads, eval refuses another skeleton, and play renders a
//! scripted style curve headless to PNG frames that show the figure and the pad.

use std::path::{Path, PathBuf};
use std::process::Command;

use inbetween::testdata::run_ok;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_inbetween"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("inbetween-style-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn fit_boxer(dir: &Path, mocap: &Path) -> PathBuf {
    let model = dir.join("boxer.json");
    let out = bin()
        .args(["style", "fit"])
        .arg(mocap.join("Boxing_Toes.bvh"))
        .args(["--style", "height,reach", "--max-components", "3", "-o"])
        .arg(&model)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("<- BIC") && stdout.contains("PCA"),
        "{stdout}"
    );
    model
}

#[test]
fn fit_eval_and_headless_play() {
    let Some(data) = inbetween::testdata::shared_data() else {
        return;
    };
    let mocap = data.join("public/mocap");
    let dir = scratch("cli");
    let model = fit_boxer(&dir, &mocap);
    assert!(
        !model.with_extension("json.tmp").exists(),
        "temp file renamed away"
    );
    let loaded = inbetween::style::model::StyleModel::load(&model).unwrap();
    assert_eq!(loaded.skeleton.joints.len(), 21);

    let out = bin()
        .args(["style", "eval"])
        .arg(&model)
        .arg(mocap.join("Boxing_Toes.bvh"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert!(
        stdout.contains("gated M=") && stdout.contains("nearest training frame"),
        "{stdout}"
    );

    let out = bin()
        .args(["style", "eval"])
        .arg(&model)
        .arg(mocap.join("131_01.bvh"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("131_01.bvh"));

    // A scripted crouch: height from high to low at a fixed reach, 30 frames.
    let ranges = loaded.style_ranges();
    let path = dir.join("curve.csv");
    let mut csv = String::from("height,reach\n");
    for i in 0..30 {
        let t = f64::from(i) / 29.0;
        let h = ranges[0].1 - t * (ranges[0].1 - ranges[0].0);
        csv.push_str(&format!("{h},{}\n", 0.5 * (ranges[1].0 + ranges[1].1)));
    }
    std::fs::write(&path, csv).unwrap();
    let frames = dir.join("frames");
    run_ok(
        bin()
            .args(["style", "play"])
            .arg(&model)
            .arg("--path")
            .arg(&path)
            .arg("--sink")
            .arg(format!("png:{}", frames.display()))
            .args(["--size", "480x320"]),
    );
    let mut pngs: Vec<_> = std::fs::read_dir(&frames)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    pngs.sort();
    // A loaded machine may skip frames (the runtime stays on the clock), so compare the
    // earliest and latest frames written, which are far apart along the crouch.
    assert!(pngs.len() >= 3, "{} frames", pngs.len());
    let index = |p: &Path| -> u32 {
        let stem = p.file_stem().unwrap().to_string_lossy().to_string();
        stem.trim_start_matches("frame-").parse().unwrap()
    };
    assert!(
        index(pngs.last().unwrap()) >= index(&pngs[0]) + 10,
        "{pngs:?}"
    );
    let first = image::open(&pngs[0]).unwrap().to_rgb8();
    let bright = |img: &image::RgbImage, x0: u32, x1: u32| {
        (0..img.height())
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| img.get_pixel(x, y).0.iter().all(|&c| c >= 190))
            .count()
    };
    // Bones are drawn light right of the pad; the pad holds light training dots.
    assert!(bright(&first, 200, 480) > 100, "figure visible");
    assert!(bright(&first, 0, 120) > 20, "pad dots visible");
    // The crouch lowers the head: the topmost light pixel moves down in some later frame
    // (which frames a loaded machine writes, and whether the path has turned back up by
    // the last one, varies; the lowest head over the written frames does not).
    let top = |img: &image::RgbImage| {
        (0..img.height())
            .find(|&y| (200..480).any(|x| img.get_pixel(x, y).0.iter().all(|&c| c > 200)))
            .unwrap()
    };
    let lowest = pngs[1..]
        .iter()
        .map(|p| top(&image::open(p).unwrap().to_rgb8()))
        .max()
        .unwrap();
    assert!(
        lowest > top(&first) + 5,
        "head {} -> lowest {lowest}",
        top(&first)
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_style_names_and_paths_are_input_errors() {
    let Some(data) = inbetween::testdata::shared_data() else {
        return;
    };
    let bvh = data.join("public/mocap/131_01.bvh");
    let out = bin()
        .args(["style", "fit"])
        .arg(&bvh)
        .args(["--style", "height,wobble"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("wobble"));
    let dir = scratch("bad");
    let bad = dir.join("bad.bvh");
    std::fs::write(&bad, "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n").unwrap();
    let out = bin().args(["style", "fit"]).arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.bvh") && err.contains("line"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn boxer_height_becomes_a_sway_angle_csv() {
    let Some(data) = inbetween::testdata::shared_data() else {
        return;
    };
    let dir = scratch("trajectory");
    let csv = dir.join("height.csv");
    run_ok(
        bin()
            .args(["style", "trajectory"])
            .arg(data.join("public/mocap/Boxing_Toes.bvh"))
            .args([
                "--style",
                "height",
                "--fps",
                "30",
                "--amplitude-deg",
                "8",
                "-o",
            ])
            .arg(&csv),
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let angles: Vec<f64> = text.lines().skip(1).map(|l| l.parse().unwrap()).collect();
    // 3069 frames at 100 fps, forward and back, at 30 fps: about 1841 angles.
    assert!((1835..1848).contains(&angles.len()), "{}", angles.len());
    let (lo, hi) = angles
        .iter()
        .fold((f64::MAX, f64::MIN), |a, &v| (a.0.min(v), a.1.max(v)));
    assert!(
        (lo + 8.0).abs() < 0.05 && (hi - 8.0).abs() < 0.05,
        "{lo}..{hi}"
    );
    // Forward then back: the period ends where it started, with no jump.
    assert!((angles[0] - angles[angles.len() - 1]).abs() < 0.5);
    assert!(angles.windows(2).all(|w| (w[1] - w[0]).abs() < 3.0));
    std::fs::remove_dir_all(&dir).ok();
}
