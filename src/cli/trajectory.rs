//! `inbetween trajectory`: fit BARMA and a linear ARMA on one pendulum release, forecast a
//! fresh release, write the angles as CSV and optionally the paper's Figure 8 diagrams.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};
use inbetween::error::InputError;
use inbetween::trajectory::{
    ArmaOrders, Curve, MAX_ORDER, Pendulum, PendulumExperiment, SettleSettings, StoredSeries,
    store_series, write_trajectory_plot,
};

/// Trajectory subcommands.
#[derive(Args, Debug)]
pub struct TrajectoryArgs {
    #[command(subcommand)]
    command: TrajectoryCommand,
}

#[derive(Subcommand, Debug)]
enum TrajectoryCommand {
    /// Fit BARMA and linear ARMA(p, q) on a damped pendulum released at --fit-theta0-deg,
    /// then forecast a fresh release at --theta0-deg from its first p frames (no noise).
    Pendulum(PendulumArgs),
}

/// Flags of `trajectory pendulum`.
#[derive(Args, Debug)]
struct PendulumArgs {
    /// Release angle of the training swing, degrees.
    #[arg(long, default_value_t = 85.0)]
    fit_theta0_deg: f64,
    /// Release angle of the forecast swing, degrees.
    #[arg(long, default_value_t = 60.0)]
    theta0_deg: f64,
    /// Damping c in 1/s (the amplitude decays like exp(-c t / 2)).
    #[arg(long, default_value_t = 0.15)]
    damping: f64,
    /// Pendulum length in metres.
    #[arg(long, default_value_t = 1.0)]
    length_m: f64,
    /// Seconds of the training swing.
    #[arg(long, default_value_t = 30.0)]
    fit_seconds: f64,
    /// Frames to forecast (including the p given frames).
    #[arg(long, default_value_t = 300)]
    frames: usize,
    /// Frame rate.
    #[arg(long, default_value_t = 30.0)]
    fps: f64,
    /// AR order p.
    #[arg(long, default_value_t = 10)]
    p: usize,
    /// MA order q.
    #[arg(long, default_value_t = 10)]
    q: usize,
    /// Seed of the first RJMCMC chain.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// CSV output: header `t,exact,barma,linear` (seconds, degrees).
    #[arg(long)]
    csv: PathBuf,
    /// PNG output: spatio-temporal and spatial diagrams (paper A, Figure 8).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Store the fitted BARMA (and its training swing, in radians) in this model file, e.g.
    /// scenes/garden/scene.model, so a retarget can sway a prop with `barma:NAME`.
    #[arg(long, requires = "name", value_name = "MODEL")]
    store: Option<PathBuf>,
    /// The series' name in the model file (with --store).
    #[arg(long, requires = "store")]
    name: Option<String>,
}

fn check(flag: &str, value: f64, ok: bool, what: &str) -> Result<(), InputError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(InputError::value(flag, format!("{value}: {what}")))
    }
}

/// Runs a trajectory subcommand.
pub fn run(args: TrajectoryArgs) -> anyhow::Result<()> {
    match args.command {
        TrajectoryCommand::Pendulum(a) => pendulum(a),
    }
}

fn pendulum(a: PendulumArgs) -> anyhow::Result<()> {
    let angle = |v: f64| v.abs() > 0.0 && v.abs() < 180.0;
    check(
        "--fit-theta0-deg",
        a.fit_theta0_deg,
        angle(a.fit_theta0_deg),
        "must be in (-180, 180), not 0",
    )?;
    check(
        "--theta0-deg",
        a.theta0_deg,
        angle(a.theta0_deg),
        "must be in (-180, 180), not 0",
    )?;
    check(
        "--damping",
        a.damping,
        a.damping >= 0.0 && a.damping < 100.0,
        "must be in [0, 100)",
    )?;
    check(
        "--length-m",
        a.length_m,
        a.length_m > 0.01 && a.length_m < 1000.0,
        "must be in (0.01, 1000)",
    )?;
    check(
        "--fps",
        a.fps,
        a.fps >= 1.0 && a.fps <= 1000.0,
        "must be in [1, 1000]",
    )?;
    check(
        "--fit-seconds",
        a.fit_seconds,
        a.fit_seconds > 0.0 && a.fit_seconds <= 3600.0,
        "must be in (0, 3600]",
    )?;
    for (flag, v) in [("--p", a.p), ("--q", a.q)] {
        if v > MAX_ORDER || (flag == "--p" && v == 0) {
            return Err(InputError::value(
                flag,
                format!("{v}: must be in 1..={MAX_ORDER} (q may be 0)"),
            )
            .into());
        }
    }
    if a.frames <= a.p {
        return Err(InputError::value(
            "--frames",
            format!("{}: must exceed p = {}", a.frames, a.p),
        )
        .into());
    }
    if let Some(name) = &a.name
        && (name.is_empty() || name.chars().any(char::is_whitespace))
    {
        return Err(InputError::value(
            "--name",
            format!("{name:?}: a series name is one word (a retarget writes barma:NAME)"),
        )
        .into());
    }
    let fit_frames = (a.fit_seconds * a.fps).round() as usize;
    let pendulum = Pendulum {
        length_m: a.length_m,
        damping_per_s: a.damping,
    };
    let mut settings = SettleSettings::default();
    settings.barma.orders = ArmaOrders { p: a.p, q: a.q };
    settings.barma.sampler.seed = a.seed;
    let experiment = PendulumExperiment::fit(
        pendulum,
        a.fps,
        a.fit_theta0_deg.to_radians(),
        fit_frames,
        &settings,
    )
    .map_err(|e| InputError::value("--fit-seconds", format!("cannot fit this release: {e}")))?;
    let r = experiment.forecast(a.theta0_deg.to_radians(), a.frames);
    let barma = r.barma.clone().context("BARMA model missing")?;

    let mut csv = String::from("t,exact,barma,linear\n");
    for (n, ((exact, b), linear)) in r.exact.iter().zip(&barma).zip(&r.linear).enumerate() {
        let t = n as f64 / a.fps;
        csv.push_str(&format!("{t:.6},{exact:.6},{b:.6},{linear:.6}\n"));
    }
    inbetween::atomic_file::write_atomically(&a.csv, csv.as_bytes())
        .map_err(|e| InputError::file(&a.csv, format!("cannot write the CSV: {e}")))?;
    if let Some(path) = &a.plot {
        let curves = [
            Curve {
                name: "exact",
                rgb: (0, 0, 0),
                degrees: &r.exact,
            },
            Curve {
                name: "BARMA",
                rgb: (210, 40, 40),
                degrees: &barma,
            },
            Curve {
                name: "linear ARMA",
                rgb: (40, 90, 210),
                degrees: &r.linear,
            },
        ];
        write_trajectory_plot(path, &curves, a.fps, a.length_m, (1200, 480))
            .map_err(|e| InputError::file(path, e.to_string()))?;
    }

    let settled = experiment.barma.as_ref().context("BARMA model missing")?;
    if let (Some(model_file), Some(name)) = (&a.store, &a.name) {
        let stored = StoredSeries {
            model: settled.model.clone(),
            history: experiment.series.clone(),
        };
        store_series(model_file, name, &stored)?;
        println!("stored series `{name}` in {}", model_file.display());
    }
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "release {:.1} deg, {} frames at {} fps",
        a.theta0_deg, a.frames, a.fps
    )?;
    writeln!(
        out,
        "  BARMA  RMS {:.4} deg ({} kernels)",
        r.rms(&barma),
        settled.model.kernels.len()
    )?;
    writeln!(out, "  linear RMS {:.4} deg", r.rms(&r.linear))?;
    if let Some(fit) = &settled.fit {
        let d = &fit.diagnostics;
        writeln!(
            out,
            "  chain: mean k {:.1}, acceptance birth {:.3} death {:.3} move {:.3}, {:.2?}",
            d.mean_k,
            d.birth.rate(),
            d.death.rate(),
            d.movement.rate(),
            d.elapsed
        )?;
    }
    for note in settled
        .adjustments
        .iter()
        .chain(&experiment.linear.adjustments)
    {
        writeln!(out, "  {note}")?;
    }
    Ok(())
}
