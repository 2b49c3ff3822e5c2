//! `inbetween eval --peer ffmpeg`: ffmpeg's motion-compensated interpolation scored beside
//! the in-betweens and the baselines, with every method's ghost area and the real middle
//! frames' in the JSON report; and the errors when ffmpeg is missing or fails.

use std::path::Path;
use std::process::Command;

use inbetween::raster::Pixmap;
use testkit::{TempDir, eval_report, run_ok, shared_data, tools_or_skip};

#[test]
fn the_ffmpeg_peer_is_scored_with_ghost_areas_on_a_real_walk_cycle() {
    let Some(data) = shared_data() else { return };
    if !tools_or_skip(&["ffmpeg"]) {
        return;
    }
    let tmp = TempDir::new("eval-peer").unwrap();
    let json = tmp.path().join("report.json");
    let scratch = tmp.path().join("tmp");
    std::fs::create_dir(&scratch).unwrap();
    let out = run_ok(
        Command::new(env!("CARGO_BIN_EXE_inbetween"))
            .arg("eval")
            .arg(data.join("registry/toon/robot"))
            .args(["--glob", "*walk*", "--motion", "direct", "--peer", "ffmpeg"])
            .arg("--json")
            .arg(&json)
            .env("TMPDIR", &scratch),
    );
    assert_empty(&scratch);
    let table = String::from_utf8_lossy(&out.stdout);
    print!("{table}");
    assert!(table.contains("ghost") && table.contains("real middle frame"));
    let (report, methods) = eval_report(&json);
    assert_eq!(
        methods,
        ["inbetween", "ffmpeg mci", "cross-dissolve", "copy-first"]
    );
    let triplets = report["triplets"].as_array().unwrap();
    assert_eq!(triplets.len(), 6, "8 walk frames make 6 triplets");
    for t in triplets {
        assert_eq!(t["scores"].as_array().unwrap().len(), 4);
        let truth = t["truth_ghost"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&truth), "{t}");
    }
    let mean = |m: usize, k: &str| report["means"][m][k].as_f64().unwrap();
    let (peer, dissolve, copy) = (1, 2, 3);
    // Motion compensation beats copying a frame on shape, and its colours are recovered
    // from the renders over black and white (a wrong recovery would wreck the PSNR).
    assert!(
        mean(peer, "iou") > mean(copy, "iou") + 0.02,
        "peer IoU {}",
        mean(peer, "iou")
    );
    assert!(mean(peer, "chamfer") < mean(copy, "chamfer"));
    assert!(
        mean(peer, "psnr") > mean(copy, "psnr") + 2.0,
        "peer PSNR {}",
        mean(peer, "psnr")
    );
    // Drawn frames are half transparent only on antialiased edges; copying one shows the
    // same, and a 50/50 dissolve double-exposes everything that moved.
    let truth = report["truth_ghost"].as_f64().unwrap();
    assert!(
        (0.02..0.15).contains(&truth),
        "real middle frames' ghost {truth}"
    );
    assert!((mean(copy, "ghost") - truth).abs() < 0.03);
    assert!(mean(dissolve, "ghost") > 2.0 * truth);
    for (m, name) in methods.iter().enumerate() {
        let ghost = mean(m, "ghost");
        assert!(
            ghost >= truth - 0.03 && ghost < 1.0,
            "{name}: ghost {ghost}"
        );
    }
}

/// The peer's temporary folders (under `TMPDIR`) are gone once eval returns.
fn assert_empty(dir: &Path) {
    let left: Vec<_> = std::fs::read_dir(dir).unwrap().collect();
    assert!(
        left.is_empty(),
        "left behind in {}: {left:?}",
        dir.display()
    );
}

/// Three small frames of a moving square: a sequence eval accepts, built without the data.
fn write_square_sequence(dir: &Path) {
    for i in 0..3u32 {
        let mut data = vec![0u8; 24 * 16 * 4];
        for y in 4..12 {
            for x in 4 + 2 * i..12 + 2 * i {
                data[((y * 24 + x) * 4) as usize..][..4].copy_from_slice(&[200, 80, 40, 255]);
            }
        }
        Pixmap::from_straight(24, 16, data)
            .unwrap()
            .save_png(&dir.join(format!("f{i}.png")))
            .unwrap();
    }
}

#[test]
fn peer_ffmpeg_without_ffmpeg_on_path_is_a_clear_input_error() {
    let tmp = TempDir::new("eval-peer-missing").unwrap();
    write_square_sequence(tmp.path());
    let empty = tmp.path().join("empty-bin");
    std::fs::create_dir(&empty).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .arg("eval")
        .arg(tmp.path())
        .args(["--motion", "direct", "--peer", "ffmpeg"])
        .env("PATH", &empty)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("ffmpeg is not on PATH"), "{stderr}");
}

#[cfg(unix)]
#[test]
fn a_failing_ffmpeg_run_names_the_command_and_its_stderr() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = TempDir::new("eval-peer-failing").unwrap();
    write_square_sequence(tmp.path());
    // An `ffmpeg` that answers -version but fails every real run.
    let bin = tmp.path().join("bin");
    std::fs::create_dir(&bin).unwrap();
    let fake = bin.join("ffmpeg");
    std::fs::write(
        &fake,
        "#!/bin/sh\n[ \"$2\" = -version ] && exit 0\necho 'no such filter here' >&2\nexit 1\n",
    )
    .unwrap();
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let scratch = tmp.path().join("tmp");
    std::fs::create_dir(&scratch).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .arg("eval")
        .arg(tmp.path())
        .args(["--motion", "direct", "--peer", "ffmpeg"])
        .env("PATH", &bin)
        .env("TMPDIR", &scratch)
        .output()
        .unwrap();
    assert_empty(&scratch);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("minterpolate=fps=2:mi_mode=mci") && stderr.contains("no such filter here"),
        "{stderr}"
    );
}
