//! The measurement tables of `docs/*.md` cannot drift from the code: every table either is
//! checked here (or by the test its note names) against what the code computes now, within
//! the tolerance printed in the line below it, or says in that line that it is a recorded
//! measurement (a peer not run in CI, or timings of a shared host) with its date and command.
//!
//! The in-between tables come from `inbetween eval` on the five shared drawn sequences
//! (three runs each: the three motions, `--blend dissolve`, `--parts auto`), scored once for
//! this file, whose other tests assert the in-betweens' acceptance on the same scores (they
//! were `tests/eval.rs` and `tests/regress_eval.rs`, which ran the same evals again); the
//! BARMA table comes from `inbetween trajectory pendulum` at four releases.

#[path = "support/docs_table.rs"]
mod docs_table;

use std::process::Command;
use std::sync::OnceLock;

use docs_table::{Check, Table, numbers, page, table, tables};
use testkit::{TempDir, WALK_SEQUENCES, eval_report, run_ok, shared_data};

/// How far a page's in-between figure may be from the code's: IoU, Chamfer px, PSNR dB,
/// ghost area.
const IOU: f64 = 0.002;
const CHAMFER: f64 = 0.02;
const PSNR: f64 = 0.05;
const GHOST: f64 = 0.003;

/// What every eval-checked table's note says after "checked by".
fn eval_tolerance() -> String {
    format!(
        "`tests/docs_tables.rs` against `inbetween eval` now: IoU within {IOU}, \
         Chamfer within {CHAMFER} px, PSNR within {PSNR} dB, ghost area within {GHOST}."
    )
}

/// The note every eval-checked table carries.
fn eval_note() -> String {
    format!("Checked by {}", eval_tolerance())
}

/// One method's means over a sequence: IoU, Chamfer, PSNR, ghost.
#[derive(Clone, Copy, Debug)]
struct Means {
    iou: f64,
    chamfer: f64,
    psnr: f64,
    ghost: f64,
}

/// Everything the tables show of one sequence.
#[derive(Debug)]
struct Sequence {
    /// `toon/robot`: the rows' names.
    name: String,
    direct: Means,
    linear: Means,
    rigid: Means,
    dissolve: Means,
    auto: Means,
    cross_dissolve: Means,
    copy_first: Means,
    truth_ghost: f64,
    /// How many triplets the sequence gave.
    triplets: usize,
}

/// `inbetween eval DIR --glob GLOB ARGS --json`: every method's means, by name, and the
/// real frames' ghost area.
fn eval(dir: &std::path::Path, glob: &str, args: &[&str]) -> (Vec<(String, Means)>, f64, usize) {
    let tmp = TempDir::new("docs-eval").unwrap();
    let json = tmp.path().join("report.json");
    run_ok(
        Command::new(env!("CARGO_BIN_EXE_inbetween"))
            .arg("eval")
            .arg(dir)
            .args(["--glob", glob])
            .args(args)
            .arg("--json")
            .arg(&json),
    );
    let (report, methods) = eval_report(&json);
    let mean = |m: usize, k: &str| report["means"][m][k].as_f64().unwrap();
    let means = methods
        .into_iter()
        .enumerate()
        .map(|(m, name)| {
            let means = Means {
                iou: mean(m, "iou"),
                chamfer: mean(m, "chamfer"),
                psnr: mean(m, "psnr"),
                ghost: mean(m, "ghost"),
            };
            (name, means)
        })
        .collect();
    (
        means,
        report["truth_ghost"].as_f64().unwrap(),
        report["triplets"].as_array().unwrap().len(),
    )
}

fn method(means: &[(String, Means)], name: &str) -> Means {
    means
        .iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("eval reported no method {name:?}"))
        .1
}

/// Scores one sequence in the three runs the tables need.
fn score(data: &std::path::Path, dir: &str, glob: &str) -> Sequence {
    let path = data.join(dir);
    let (motions, truth_ghost, triplets) = eval(&path, glob, &["--motion", "direct,linear,rigid"]);
    let (dissolve, ..) = eval(&path, glob, &["--blend", "dissolve"]);
    let (auto, ..) = eval(&path, glob, &["--parts", "auto"]);
    Sequence {
        name: dir.trim_start_matches("registry/").to_string(),
        direct: method(&motions, "inbetween (direct)"),
        linear: method(&motions, "inbetween (linear)"),
        rigid: method(&motions, "inbetween (rigid)"),
        dissolve: method(&dissolve, "inbetween"),
        auto: method(&auto, "inbetween"),
        cross_dissolve: method(&motions, "cross-dissolve"),
        copy_first: method(&motions, "copy-first"),
        truth_ghost,
        triplets,
    }
}

/// `IoU / PSNR / ghost`, as the in-between tables write it.
fn ipg(m: Means) -> String {
    format!("{:.4} / {:.2} / {:.3}", m.iou, m.psnr, m.ghost)
}

/// `IoU / Chamfer / PSNR / ghost`.
fn icpg(m: Means) -> String {
    format!(
        "{:.4} / {:.3} / {:.2} / {:.3}",
        m.iou, m.chamfer, m.psnr, m.ghost
    )
}

/// `IoU / PSNR (Chamfer)`, as the regression table writes it.
fn ipc(m: Means) -> String {
    format!("{:.4} / {:.2} ({:.3})", m.iou, m.psnr, m.chamfer)
}

/// The ffmpeg comparison's header in docs/inbetweens.md.
const PEER_HEADER: [&str; 6] = [
    "sequence",
    "in-between (default)",
    "ffmpeg mci",
    "cross-dissolve",
    "copy frame i",
    "real frame ghost",
];

/// The checked tables' rows as the code gives them now, each after its page's name, ready
/// to paste (the ffmpeg column copied from the page, where it has the row).
fn generate(sequences: &[Sequence]) -> String {
    let peer = tables("inbetweens.md", &page("inbetweens.md"))
        .into_iter()
        .find(|t| t.header == PEER_HEADER);
    let mut out = String::new();
    for s in sequences {
        let n = s.name.as_str();
        let ffmpeg = peer
            .as_ref()
            .and_then(|t| t.rows.iter().find(|r| r[0] == n))
            .map_or("?".to_string(), |r| r[2].clone());
        out += &format!(
            "inbetweens.md blends | {n} | {} | {} | {:.3} |\n",
            ipg(s.linear),
            ipg(s.dissolve),
            s.truth_ghost
        );
        out += &format!(
            "inbetweens.md parts | {n} | {} | {} |\n",
            ipg(s.linear),
            ipg(s.auto)
        );
        out += &format!(
            "inbetweens.md peer | {n} | {} | {ffmpeg} | {} | {} | {:.3} |\n",
            icpg(s.linear),
            icpg(s.cross_dissolve),
            icpg(s.copy_first),
            s.truth_ghost
        );
        out += &format!(
            "regression.md | {n} | {} | {} | {} |\n",
            ipc(s.direct),
            ipc(s.linear),
            ipc(s.rigid)
        );
    }
    out
}

/// The five sequences scored once for every test of this file (None without the shared
/// data, after the skip message).
fn sequences() -> Option<&'static [Sequence]> {
    static SCORED: OnceLock<Option<Vec<Sequence>>> = OnceLock::new();
    SCORED
        .get_or_init(|| {
            let data = shared_data()?;
            Some(std::thread::scope(|s| {
                let handles: Vec<_> = WALK_SEQUENCES
                    .iter()
                    .map(|(dir, glob)| {
                        let data = &data;
                        s.spawn(move || score(data, dir, glob))
                    })
                    .collect();
                handles.into_iter().map(|h| h.join().unwrap()).collect()
            }))
        })
        .as_deref()
}

/// The acceptance of in-between quality: the default in-betweens beat both baselines
/// (cross-dissolve, copying the first frame) in mean IoU and mean Chamfer distance on at
/// least 4 of the 5 sequences, each of at least 6 triplets.
#[test]
fn in_betweens_beat_the_baselines_on_real_walk_cycles() {
    let Some(sequences) = sequences() else { return };
    let mut wins = 0;
    for s in sequences {
        assert!(s.triplets >= 6, "{}: {} triplets", s.name, s.triplets);
        let better = [s.cross_dissolve, s.copy_first]
            .iter()
            .all(|b| s.linear.iou > b.iou && s.linear.chamfer < b.chamfer);
        wins += better as usize;
    }
    assert!(wins >= 4, "beat both baselines on {wins} of 5 sequences");
}

/// The regression's acceptance (issue 4): in-betweens drawn along the fitted key-motions
/// (the default, `linear`) have a higher mean PSNR than the direct interpolation of anchor
/// displacements on at least 4 of the 5 sequences, while mean IoU drops by no more than
/// 0.005 on any.
#[test]
fn regression_in_betweens_beat_direct_interpolation_on_psnr() {
    let Some(sequences) = sequences() else { return };
    let mut psnr_wins = 0;
    for s in sequences {
        assert!(
            s.linear.iou >= s.direct.iou - 0.005,
            "{}: IoU {} against direct {}",
            s.name,
            s.linear.iou,
            s.direct.iou
        );
        psnr_wins += (s.linear.psnr > s.direct.psnr) as usize;
    }
    assert!(
        psnr_wins >= 4,
        "the regression has the higher PSNR on {psnr_wins} of 5 sequences"
    );
}

/// Whether a recorded measurement's note gives its date (`YYYY-MM-DD`) and its command (in
/// backticks, or "the command above" where the paragraph before the table shows it).
fn dated_with_command(note: &str) -> bool {
    let dated = note.as_bytes().windows(10).any(|w| {
        w.iter().enumerate().all(|(i, c)| match i {
            4 | 7 => *c == b'-',
            _ => c.is_ascii_digit(),
        })
    });
    dated && (note.contains('`') || note.contains("the command above"))
}

#[test]
fn a_recorded_note_needs_a_date_and_a_command() {
    assert!(dated_with_command(
        "Recorded 2026-12-17 with `cargo bench`."
    ));
    assert!(dated_with_command(
        "Recorded 2026-12-17 with the command above."
    ));
    assert!(!dated_with_command("Recorded with `cargo bench`."));
    assert!(!dated_with_command("Recorded 2026-12-17 on a busy host."));
    assert!(!dated_with_command(
        "Recorded 2026-1-17 with `cargo bench`."
    ));
}

/// Every table of every page says on the line below it how it is kept true.
#[test]
fn every_docs_table_is_checked_or_marked_recorded() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".md"))
        .collect();
    names.sort();
    let mut unmarked = Vec::new();
    let mut count = 0;
    for name in &names {
        for t in tables(name, &page(name)) {
            count += 1;
            let marked = t.note.starts_with("Checked by `tests/")
                || (t.note.starts_with("Recorded") && dated_with_command(&t.note));
            if !marked {
                unmarked.push(format!(
                    "docs/{name}: {:?} (below it: {:?})",
                    t.header, t.note
                ));
            }
        }
    }
    assert!(count >= 6, "only {count} tables found in docs/");
    assert!(
        unmarked.is_empty(),
        "tables whose next line neither starts with \"Checked by `tests/...\" nor \"Recorded\" \
         with a date and a command:\n{}",
        unmarked.join("\n")
    );
}

#[test]
fn the_in_between_tables_match_what_eval_gives_now() {
    let Some(sequences) = sequences() else { return };
    let generated = generate(sequences);
    print!("{generated}");
    let mut check = Check::default();
    let note = eval_note();

    let blends = table(
        "inbetweens.md",
        &[
            "sequence",
            "morph (default)",
            "dissolve",
            "real middle frames' ghost",
        ],
    );
    check.note(&blends, &note);
    let parts = table("inbetweens.md", &["sequence", "whole (default)", "auto"]);
    check.note(&parts, &note);
    let peer = table("inbetweens.md", &PEER_HEADER);
    assert!(
        peer.note.starts_with("Recorded: the ffmpeg mci column")
            && peer
                .note
                .ends_with(&format!("checked by {}", eval_tolerance())),
        "the ffmpeg column is a recorded peer measurement, the others checked: {:?}",
        peer.note
    );
    let regression = table(
        "regression.md",
        &["sequence", "direct", "linear (default)", "rigid"],
    );
    check.note(&regression, &note);

    let three = [IOU, PSNR, GHOST];
    let four = [IOU, CHAMFER, PSNR, GHOST];
    let regression_tol = [IOU, PSNR, CHAMFER];
    for s in sequences {
        let v = |m: Means| [m.iou, m.psnr, m.ghost];
        let w = |m: Means| [m.iou, m.chamfer, m.psnr, m.ghost];
        let r = |m: Means| [m.iou, m.psnr, m.chamfer];
        let n = s.name.as_str();
        check.cell(&blends, n, "morph (default)", &v(s.linear), &three);
        check.cell(&blends, n, "dissolve", &v(s.dissolve), &three);
        check.cell(
            &blends,
            n,
            "real middle frames' ghost",
            &[s.truth_ghost],
            &[GHOST],
        );
        check.cell(&parts, n, "whole (default)", &v(s.linear), &three);
        check.cell(&parts, n, "auto", &v(s.auto), &three);
        check.cell(&peer, n, "in-between (default)", &w(s.linear), &four);
        check.cell(&peer, n, "cross-dissolve", &w(s.cross_dissolve), &four);
        check.cell(&peer, n, "copy frame i", &w(s.copy_first), &four);
        check.cell(&peer, n, "real frame ghost", &[s.truth_ghost], &[GHOST]);
        check.cell(&regression, n, "direct", &r(s.direct), &regression_tol);
        check.cell(
            &regression,
            n,
            "linear (default)",
            &r(s.linear),
            &regression_tol,
        );
        check.cell(&regression, n, "rigid", &r(s.rigid), &regression_tol);
    }
    for t in [&blends, &parts, &peer, &regression] {
        assert_eq!(
            t.rows.len(),
            sequences.len(),
            "docs/{}: {:?} has a row per sequence",
            t.page,
            t.header
        );
    }
    check.finish(&generated);
}

/// BARMA against the linear ARMA on fresh releases, as docs/trajectories.md shows them.
#[test]
fn the_barma_table_matches_what_trajectory_pendulum_gives_now() {
    const BARMA: f64 = 0.01;
    const LINEAR: f64 = 0.05;
    let t: Table = table(
        "trajectories.md",
        &["release", "BARMA RMS (deg)", "linear ARMA RMS (deg)"],
    );
    let mut check = Check::default();
    check.note(
        &t,
        &format!(
            "Checked by `tests/docs_tables.rs` against the command above now: BARMA within \
             {BARMA} deg, linear ARMA within {LINEAR} deg."
        ),
    );
    let tmp = TempDir::new("docs-barma").unwrap();
    let mut generated = String::new();
    assert_eq!(t.rows.len(), 4, "four releases");
    for row in &t.rows {
        let release = numbers(&row[0])[0];
        let csv = tmp.path().join("swing.csv");
        run_ok(
            Command::new(env!("CARGO_BIN_EXE_inbetween"))
                .args(["trajectory", "pendulum", "--fit-theta0-deg", "85"])
                .args(["--theta0-deg", &release.to_string(), "--damping", "0.15"])
                .args([
                    "--length-m",
                    "1.0",
                    "--fit-seconds",
                    "30",
                    "--frames",
                    "300",
                ])
                .arg("--csv")
                .arg(&csv),
        );
        let text = std::fs::read_to_string(&csv).unwrap();
        let rows: Vec<Vec<f64>> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        let rms = |col: usize| {
            (rows.iter().map(|r| (r[col] - r[1]).powi(2)).sum::<f64>() / rows.len() as f64).sqrt()
        };
        let (barma, linear) = (rms(2), rms(3));
        check.cell(&t, &row[0], "BARMA RMS (deg)", &[barma], &[BARMA]);
        check.cell(&t, &row[0], "linear ARMA RMS (deg)", &[linear], &[LINEAR]);
        generated += &format!("| {} | {barma:.3} | {linear:.2} |\n", row[0]);
    }
    print!("{generated}");
    check.finish(&generated);
}
