//! `inbetween export` writes every frame, none dropped, and frame n is the frame `play`
//! shows at n: the garden's 10 s are exactly 300 PNGs equal, byte for byte, to every frame
//! a `play --sink png:` run of the same scene wrote; MP4 and WebM decode back with the right
//! frame count (and the WebM keeps alpha with `--transparent`); a GIF holds one image per
//! frame and lasts its seconds; an output that would overwrite files, or a video without
//! ffmpeg, is refused before any work.

use std::path::Path;
use std::process::{Command, Output};

use testkit::{TempDir, run_ok, scene_copy, tools_or_skip};

fn inbetween() -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_inbetween"));
    cmd.env("DISPLAY", "");
    cmd
}

fn pngs(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".png"))
        .collect();
    names.sort();
    names
}

#[test]
fn garden_export_is_every_frame_and_equals_play() {
    let scene = scene_copy("garden", "export-garden").unwrap();
    let file = scene.path().join("scene.toml");
    let out = TempDir::new("export-frames").unwrap();
    let frames = out.path().join("frames");
    run_ok(
        inbetween()
            .arg("export")
            .arg(&file)
            .args(["--seconds", "10", "-o"])
            .arg(&frames),
    );
    let exported = pngs(&frames);
    assert_eq!(exported.len(), 300, "10 s at 30 fps");
    assert_eq!(exported[0], "frame-00000000.png");
    assert_eq!(exported[299], "frame-00000299.png");

    // The same scene played in real time: whatever frames it drew (a loaded host may miss
    // a few, which the PNG sink skips) are the exported ones, byte for byte.
    let played = out.path().join("played");
    run_ok(
        inbetween()
            .arg("play")
            .arg(&file)
            .args(["--no-watch", "--seconds", "10", "--sink"])
            .arg(format!("png:{}", played.display())),
    );
    let drawn = pngs(&played);
    assert!(
        drawn.len() >= 200,
        "play drew only {} of 300 frames",
        drawn.len()
    );
    for name in &drawn {
        let a = std::fs::read(frames.join(name)).unwrap();
        let b = std::fs::read(played.join(name)).unwrap();
        assert!(a == b, "{name}: export and play differ");
    }
    // The frames move: an export of a still picture would pass the comparison too.
    let first = std::fs::read(frames.join("frame-00000000.png")).unwrap();
    let middle = std::fs::read(frames.join("frame-00000150.png")).unwrap();
    assert_ne!(first, middle);
}

#[test]
fn an_export_into_files_or_without_ffmpeg_is_refused_before_any_work() {
    let out = TempDir::new("export-refuse").unwrap();
    std::fs::write(out.path().join("keep.txt"), b"mine").unwrap();
    let refused = |cmd: &mut Command, says: &str| {
        let o: Output = cmd.output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(says), "{err}");
    };
    refused(
        inbetween()
            .args(["export", "--seconds", "1", "-o"])
            .arg(out.path()),
        "not empty",
    );
    let clip = out.path().join("clip.gif");
    std::fs::write(&clip, b"old").unwrap();
    refused(
        inbetween()
            .args(["export", "--seconds", "1", "-o"])
            .arg(&clip),
        "--force",
    );
    refused(
        inbetween()
            .args(["export", "--seconds", "1", "-o"])
            .arg(out.path().join("clip.mp4"))
            .env("PATH", out.path()),
        "ffmpeg",
    );
    refused(
        inbetween()
            .args(["export", "--seconds", "-1", "-o"])
            .arg(out.path().join("x")),
        "--seconds",
    );
    assert_eq!(std::fs::read(out.path().join("keep.txt")).unwrap(), b"mine");
    assert_eq!(std::fs::read(&clip).unwrap(), b"old");
}

#[test]
fn a_gif_holds_every_frame_and_lasts_its_seconds() {
    let out = TempDir::new("export-gif").unwrap();
    let gif = out.path().join("demo.gif");
    run_ok(
        inbetween()
            .args(["export", "--seconds", "2", "-o"])
            .arg(&gif),
    );
    let mut decoder = gif::DecodeOptions::new()
        .read_info(std::fs::File::open(&gif).unwrap())
        .unwrap();
    let (mut images, mut centiseconds) = (0, 0u32);
    while let Some(frame) = decoder.read_next_frame().unwrap() {
        images += 1;
        centiseconds += frame.delay as u32;
    }
    assert_eq!(images, 60);
    assert_eq!(centiseconds, 200);
    let leftovers: Vec<_> = std::fs::read_dir(out.path()).unwrap().collect();
    assert_eq!(
        leftovers.len(),
        1,
        "no temporary file is left beside the GIF"
    );
}

/// The number of video frames ffprobe decodes from `file`.
fn decoded_frames(file: &Path) -> u64 {
    let out = run_ok(
        Command::new("ffprobe")
            .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
            .args(["-show_entries", "stream=nb_read_frames", "-of", "csv=p=0"])
            .arg(file),
    );
    String::from_utf8_lossy(&out.stdout).trim().parse().unwrap()
}

#[test]
fn mp4_and_transparent_webm_decode_back_whole() {
    if !tools_or_skip(&["ffmpeg", "ffprobe"]) {
        return;
    }
    let out = TempDir::new("export-video").unwrap();
    let mp4 = out.path().join("demo.mp4");
    run_ok(
        inbetween()
            .args(["export", "--seconds", "2", "-o"])
            .arg(&mp4),
    );
    assert_eq!(decoded_frames(&mp4), 60);

    // A square output letterboxes the 16:9 demo: with --transparent the bars are clear.
    let webm = out.path().join("demo.webm");
    run_ok(
        inbetween()
            .args([
                "export",
                "--seconds",
                "1",
                "--size",
                "320x320",
                "--transparent",
                "-o",
            ])
            .arg(&webm),
    );
    assert_eq!(decoded_frames(&webm), 30);
    let rgba = run_ok(
        Command::new("ffmpeg")
            .args(["-v", "error", "-c:v", "libvpx-vp9", "-i"])
            .arg(&webm)
            .args(["-frames:v", "1", "-f", "rawvideo", "-pix_fmt", "rgba", "-"]),
    )
    .stdout;
    assert_eq!(rgba.len(), 320 * 320 * 4);
    let alpha_at = |x: usize, y: usize| rgba[(y * 320 + x) * 4 + 3];
    assert!(alpha_at(160, 5) < 16, "the top bar is transparent");
    assert!(alpha_at(160, 160) > 240, "the picture is opaque");
}
