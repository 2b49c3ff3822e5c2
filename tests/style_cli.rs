//! `inbetween style fit | eval | play` end to end on the shared motion capture: a model file
//! is written atomically and reloads, eval refuses another skeleton, and play renders a
//! scripted style curve headless to PNG frames that show the figure and the pad.

use std::path::{Path, PathBuf};
use std::process::Command;

use testkit::run_ok;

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
        stdout.contains("<- chosen") && stdout.contains("PCA"),
        "{stdout}"
    );
    model
}

#[test]
fn fit_eval_and_headless_play() {
    let Some(data) = testkit::shared_data() else {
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
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("131_01.bvh") && err.contains("31 joints, the model's 21"),
        "{err}"
    );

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
    let Some(data) = testkit::shared_data() else {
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
    let Some(data) = testkit::shared_data() else {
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

/// 131_01.bvh with every bone offset and the root's translation scaled by `scale` (a taller
/// performer doing the same walk), and the joint `rename` (old, new) renamed.
fn scaled_take(text: &str, scale: f64, rename: Option<(&str, &str)>) -> String {
    let mut out = String::new();
    let mut in_motion = false;
    let mut root_positions = 0;
    for line in text.lines() {
        let words: Vec<&str> = line.split_whitespace().collect();
        if words.first() == Some(&"MOTION") {
            in_motion = true;
        }
        let scaled: Vec<String>;
        let line = match words.first() {
            Some(&"OFFSET") if !in_motion => {
                scaled = words[1..]
                    .iter()
                    .map(|v| format!("{}", v.parse::<f64>().unwrap() * scale))
                    .collect();
                format!("OFFSET {}", scaled.join(" "))
            }
            Some(&"CHANNELS") if root_positions == 0 => {
                root_positions = words.iter().filter(|w| w.ends_with("position")).count();
                line.to_string()
            }
            Some(&("ROOT" | "JOINT")) if rename.is_some_and(|(old, _)| words[1] == old) => {
                format!("{} {}", words[0], rename.unwrap().1)
            }
            Some(w) if in_motion && w.parse::<f64>().is_ok() => {
                let mut values: Vec<String> = words.iter().map(|v| v.to_string()).collect();
                for v in values.iter_mut().take(root_positions) {
                    *v = format!("{}", v.parse::<f64>().unwrap() * scale);
                }
                values.join(" ")
            }
            _ => line.to_string(),
        };
        out.push_str(&line);
        out.push('\n');
    }
    out
}

fn eval_error(model: &Path, bvh: &Path) -> f64 {
    let out = bin()
        .args(["style", "eval"])
        .arg(model)
        .arg(bvh)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let row = stdout
        .lines()
        .find(|l| l.starts_with("gated M="))
        .unwrap_or_else(|| panic!("{stdout}"));
    // `gated M=k form  error ...`: the first number after the two words of the method.
    row.split_whitespace().nth(3).unwrap().parse().unwrap()
}

#[test]
fn a_taller_performer_plays_on_the_model_skeleton_and_a_renamed_joint_is_named() {
    let Some(data) = testkit::shared_data() else {
        return;
    };
    let bvh = data.join("public/mocap/131_01.bvh");
    let dir = scratch("retarget");
    let model = dir.join("walk.json");
    run_ok(
        bin()
            .args(["style", "fit"])
            .arg(&bvh)
            .args(["--style", "height,stride", "--max-components", "2", "-o"])
            .arg(&model),
    );
    let text = std::fs::read_to_string(&bvh).unwrap();
    let taller = dir.join("taller.bvh");
    std::fs::write(&taller, scaled_take(&text, 1.1, None)).unwrap();
    let parsed = inbetween::style::bvh::load(&taller).unwrap();
    let original = inbetween::style::bvh::load(&bvh).unwrap();
    let j = parsed.skeleton.joints.len() - 1;
    assert!(
        (parsed.skeleton.joints[j].offset - original.skeleton.joints[j].offset * 1.1).norm() < 1e-6
    );
    let own = eval_error(&model, &bvh);
    let other = eval_error(&model, &taller);
    assert!(
        (other - own).abs() <= 0.1 * own,
        "error {other} on the taller take vs {own}"
    );

    let joint = &original.skeleton.joints[5].name;
    let renamed = dir.join("renamed.bvh");
    std::fs::write(&renamed, scaled_take(&text, 1.0, Some((joint, "Tentacle")))).unwrap();
    let out = bin()
        .args(["style", "eval"])
        .arg(&model)
        .arg(&renamed)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("renamed.bvh") && err.contains("`Tentacle`") && err.contains(joint.as_str()),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The boxer's take cut to its hierarchy and the given frame lines.
fn take_with_frames(text: &str, frames: &[&str]) -> String {
    let hierarchy = &text[..text.find("MOTION").unwrap()];
    format!(
        "{hierarchy}MOTION\nFrames: {}\nFrame Time: 0.01\n{}\n",
        frames.len(),
        frames.join("\n")
    )
}

#[test]
fn one_frame_two_frames_and_a_motionless_take_are_refused_naming_the_file() {
    let Some(data) = testkit::shared_data() else {
        return;
    };
    let text = std::fs::read_to_string(data.join("public/mocap/Boxing_Toes.bvh")).unwrap();
    let lines: Vec<&str> = text[text.find("Frame Time").unwrap()..]
        .lines()
        .skip(1)
        .take(2)
        .collect();
    let dir = scratch("degenerate");
    for (name, frames, why) in [
        ("one.bvh", vec![lines[0]], "too short"),
        ("two.bvh", vec![lines[0], lines[1]], "too short"),
        (
            "still.bvh",
            vec![lines[0]; 600],
            "pose is the same in all 600 frames",
        ),
    ] {
        let bvh = dir.join(name);
        std::fs::write(&bvh, take_with_frames(&text, &frames)).unwrap();
        let model = dir.join(format!("{name}.json"));
        let out = bin()
            .args(["style", "fit"])
            .arg(&bvh)
            .args(["--style", "height,reach", "-o"])
            .arg(&model)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(name) && err.contains(why), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert!(!model.exists(), "{name}: no model written");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn two_runs_and_one_or_two_threads_write_the_same_model_bytes() {
    let Some(data) = testkit::shared_data() else {
        return;
    };
    let dir = scratch("deterministic");
    let fit = |threads: &str, name: &str| {
        let model = dir.join(name);
        run_ok(
            bin()
                .args(["style", "fit"])
                .arg(data.join("public/mocap/131_01.bvh"))
                .args(["--style", "height,stride", "--threads", threads, "-o"])
                .arg(&model),
        );
        std::fs::read(&model).unwrap()
    };
    let one = fit("1", "one.json");
    assert!(one.len() > 1000);
    assert!(one == fit("2", "two.json"), "1 and 2 threads differ");
    assert!(one == fit("2", "again.json"), "two runs differ");
    std::fs::remove_dir_all(&dir).ok();
}
