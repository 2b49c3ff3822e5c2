//! `style fit` CPU time (user + system of the child, not wall time, which a shared machine
//! stretches): 131_01 `--style height,stride` within 5 s and within 10 s with `--holdout`,
//! Boxing_Toes within 15 s, and a 10,000-frame take (131_01's frames over and over) within
//! 30 s. One test in its own binary, so no other test's children count.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use testkit::{TempDir, run_ok};

/// CPU time of the waited-for children of this process so far.
fn children_cpu() -> Duration {
    // SAFETY: `getrusage` writes one `rusage`, which `usage` is.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    assert_eq!(
        unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut usage) },
        0
    );
    let t = |v: libc::timeval| Duration::new(v.tv_sec as u64, v.tv_usec as u32 * 1000);
    t(usage.ru_utime) + t(usage.ru_stime)
}

fn fit_cpu(bvh: &Path, style: &str, extra: &[&str], model: &Path) -> Duration {
    let before = children_cpu();
    run_ok(
        Command::new(env!("CARGO_BIN_EXE_inbetween"))
            .args(["style", "fit"])
            .arg(bvh)
            .args(["--style", style])
            .args(extra)
            .arg("-o")
            .arg(model),
    );
    children_cpu() - before
}

/// 131_01 with its frames repeated to `frames` frames.
fn long_take(text: &str, frames: usize) -> String {
    let motion = text.find("MOTION").unwrap();
    let body: Vec<&str> = text[motion..].lines().skip(3).collect();
    let frame_time = text[motion..].lines().nth(2).unwrap();
    let mut out = format!(
        "{}MOTION\nFrames: {frames}\n{frame_time}\n",
        &text[..motion]
    );
    for line in body.iter().cycle().take(frames) {
        out.push_str(line);
        out.push('\n');
    }
    out
}

#[test]
fn style_fits_take_seconds_of_cpu_and_grow_at_most_linearly() {
    let Some(data) = testkit::shared_data() else {
        return;
    };
    let mocap = data.join("public/mocap");
    let dir = TempDir::new("style-fit-time").unwrap();
    let model = dir.path().join("m.json");
    let walk = mocap.join("131_01.bvh");
    let long = dir.path().join("long.bvh");
    std::fs::write(
        &long,
        long_take(&std::fs::read_to_string(&walk).unwrap(), 10_000),
    )
    .unwrap();
    for (what, bvh, style, extra, limit) in [
        ("131_01", walk.as_path(), "height,stride", &[][..], 5.0),
        (
            "131_01 --holdout",
            &walk,
            "height,stride",
            &["--holdout"],
            10.0,
        ),
        (
            "Boxing_Toes",
            &mocap.join("Boxing_Toes.bvh"),
            "height,reach",
            &[],
            15.0,
        ),
        ("10,000 frames", &long, "height,stride", &[], 30.0),
    ] {
        let cpu = fit_cpu(bvh, style, extra, &model).as_secs_f64();
        println!("{what}: {cpu:.2} s CPU (limit {limit} s)");
        assert!(cpu <= limit, "{what}: {cpu:.2} s CPU, over {limit} s");
    }
}
