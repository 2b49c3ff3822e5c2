//! `inbetween trajectory pendulum`: the CSV and plot it writes, and how it rejects bad flags.

use std::process::Command;

use testkit::run_ok;

fn inbetween() -> Command {
    Command::new(env!("CARGO_BIN_EXE_inbetween"))
}

#[test]
fn pendulum_writes_csv_and_plot() {
    let dir = std::env::temp_dir().join(format!("inbetween-traj-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("out.csv");
    let png = dir.join("out.png");
    run_ok(
        inbetween()
            .args([
                "trajectory",
                "pendulum",
                "--fit-theta0-deg",
                "85",
                "--theta0-deg",
                "60",
            ])
            .args([
                "--damping",
                "0.15",
                "--length-m",
                "1.0",
                "--fit-seconds",
                "30",
            ])
            .args(["--frames", "300", "--csv"])
            .arg(&csv)
            .arg("--plot")
            .arg(&png),
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,exact,barma,linear"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 300);
    assert_eq!(rows[0], vec![0.0, 60.0, 60.0, 60.0]);
    let rms = |col: usize| {
        (rows.iter().map(|r| (r[col] - r[1]).powi(2)).sum::<f64>() / rows.len() as f64).sqrt()
    };
    assert!(rms(2) <= 0.5, "BARMA RMS {}", rms(2));
    assert!(
        rms(3) >= 3.0 * rms(2),
        "linear {} vs BARMA {}",
        rms(3),
        rms(2)
    );
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (1200, 480));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_flags_exit_with_code_2_and_name_the_flag() {
    let out = inbetween()
        .args([
            "trajectory",
            "pendulum",
            "--length-m=-1",
            "--csv",
            "/dev/null",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--length-m"), "{err}");
    let out = inbetween()
        .args(["trajectory", "pendulum", "--p", "0", "--csv", "/dev/null"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}
