//! The regression's acceptance on the real walk cycles (issue 4): in-betweens drawn along
//! the fitted key-motions (the default, `linear`) have a higher mean PSNR than the direct
//! interpolation of anchor displacements on at least 4 of the 5 sequences, while mean IoU
//! drops by no more than 0.005 on any. `rigid` is scored and printed beside them.
//!
//! About 70 RJMCMC fits of 15000 iterations (a few seconds in release, under a minute in
//! the dev profile).

use std::process::Command;

use testkit::{TempDir, WALK_SEQUENCES, eval_report, run_ok, shared_data};

#[test]
fn regression_in_betweens_beat_direct_interpolation_on_psnr() {
    let Some(data) = shared_data() else { return };
    let tmp = TempDir::new("regress-eval").unwrap();
    let mut psnr_wins = 0;
    println!(
        "{:<32} {:>22} {:>22} {:>22}",
        "sequence (IoU / PSNR dB)", "direct", "linear", "rigid"
    );
    for (dir, glob) in WALK_SEQUENCES {
        let json = tmp.path().join("report.json");
        run_ok(
            Command::new(env!("CARGO_BIN_EXE_inbetween"))
                .args(["eval", data.join(dir).to_str().unwrap(), "--glob", glob])
                .args(["--motion", "direct,linear,rigid", "--json"])
                .arg(&json),
        );
        let (report, methods) = eval_report(&json);
        assert_eq!(
            &methods[..3],
            [
                "inbetween (direct)",
                "inbetween (linear)",
                "inbetween (rigid)"
            ]
        );
        let mean = |m: usize, k: &str| report["means"][m][k].as_f64().unwrap();
        let cell = |m: usize| format!("{:.4} / {:.2}", mean(m, "iou"), mean(m, "psnr"));
        println!("{dir:<32} {:>22} {:>22} {:>22}", cell(0), cell(1), cell(2));
        let (direct, regression) = (0, 1);
        assert!(
            mean(regression, "iou") >= mean(direct, "iou") - 0.005,
            "{dir}: IoU {} against direct {}",
            mean(regression, "iou"),
            mean(direct, "iou")
        );
        psnr_wins += (mean(regression, "psnr") > mean(direct, "psnr")) as usize;
    }
    assert!(
        psnr_wins >= 4,
        "the regression has the higher PSNR on {psnr_wins} of 5 sequences"
    );
}
