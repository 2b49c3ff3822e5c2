//! `inbetween eval` on the real walk cycles: the acceptance of in-between quality.
//! The in-betweens must beat both baselines (cross-dissolve, copying the first frame) in
//! mean IoU and mean Chamfer distance on at least 4 of the 5 sequences.

use std::process::Command;

use testkit::{TempDir, WALK_SEQUENCES, eval_report, run_ok, shared_data};

#[test]
fn in_betweens_beat_the_baselines_on_real_walk_cycles() {
    let Some(data) = shared_data() else { return };
    let tmp = TempDir::new("eval").unwrap();
    let mut wins = 0;
    for (dir, glob) in WALK_SEQUENCES {
        let json = tmp.path().join("report.json");
        let out = run_ok(
            Command::new(env!("CARGO_BIN_EXE_inbetween"))
                .args([
                    "eval",
                    data.join(dir).to_str().unwrap(),
                    "--glob",
                    glob,
                    "--json",
                ])
                .arg(&json),
        );
        print!("{}", String::from_utf8_lossy(&out.stdout));
        let (report, methods) = eval_report(&json);
        assert_eq!(methods, ["inbetween", "cross-dissolve", "copy-first"]);
        let mean = |m: usize, k: &str| report["means"][m][k].as_f64().unwrap();
        let triplets = report["triplets"].as_array().unwrap().len();
        assert!(triplets >= 6, "{dir}: {triplets} triplets");
        let better = (1..3)
            .all(|b| mean(0, "iou") > mean(b, "iou") && mean(0, "chamfer") < mean(b, "chamfer"));
        wins += better as usize;
    }
    assert!(wins >= 4, "beat both baselines on {wins} of 5 sequences");
}
