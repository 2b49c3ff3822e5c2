//! `inbetween bench [FILE] --seconds N [--size WxH] [--json FILE]`: measures the real-time
//! pipeline on two cores (producer and display loop pinned apart): production time (wall
//! clock, and CPU time of the producer and its band threads, which a descheduled frame
//! does not inflate), presentation jitter, misses, the highest frame rate the producer
//! sustains, and control latency (a content swap every half second, timed to the first
//! presented frame showing it). Fails (exit 1) when a budget is missed: any miss, p99
//! production over 8 ms, or control latency over two frame periods. Next to the pipeline
//! it reports what the machine does to a constant workload
//! ([`host_noise`](super::host_noise)), so a missed budget on a shared machine can be told
//! apart from a slow renderer.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use clap::Args;
use serde::Serialize;

use inbetween::error::InputError;
use inbetween::runtime::metrics::Summary;
use inbetween::runtime::{Content, Loader, NullSink, Options, Playback, Rotation, Runtime, Swap};

use super::content_file::{WithLoader, with_loader};
use super::flags::{check_writable_file, parse_size};
use super::host_noise::{self, CpuTimes, HostNoise};

/// Arguments of `inbetween bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// The scene or show to measure (a `[test_pattern]` file works too); without one, the
    /// embedded demo. `scenes/crowd/scene.toml` is the crowd of issue 29: twelve walkers
    /// (one shared pair of poses) at scale 3 and four swaying bushes at 1920x1080
    /// (`cargo bench --bench crowd` draws it frame by frame).
    pub file: Option<PathBuf>,
    /// Seconds of real-time playback to measure.
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true)]
    pub seconds: f64,
    /// Output size WxH (default: the content's canvas size).
    #[arg(long)]
    pub size: Option<String>,
    /// Frames per second of the clock.
    #[arg(long, default_value_t = 30)]
    pub fps: u32,
    /// Also write the report as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Exit 1 when a budget is missed (any miss, p99 production of 8 ms or more, control
    /// latency over two periods), for a gate on a dedicated machine; without it the bench
    /// only reports.
    #[arg(long)]
    pub assert_budget: bool,
    /// Report only (the default): accepted for scripts written when failing was.
    #[arg(long, hide = true, conflicts_with = "assert_budget")]
    pub no_assert: bool,
}

/// Production time budget at the 99th percentile.
const P99_BUDGET_MS: f64 = 8.0;

#[derive(Serialize)]
struct Report {
    content: String,
    size: (u32, u32),
    fps: u32,
    seconds: f64,
    cores_pinned: bool,
    frames_presented: u64,
    misses: u64,
    frames_skipped: u64,
    production: Summary,
    production_cpu: Summary,
    presentation_interval: Summary,
    presentation_jitter: Summary,
    control_latency: Summary,
    control_latency_periods_max: f64,
    sustained_fps: f64,
    host_reference: HostNoise,
    cpu_steal_percent: Option<f64>,
    budgets_met: bool,
}

/// Seconds of the host reference measurement (at most the bench's own duration).
const HOST_REFERENCE_SECONDS: f64 = 5.0;

/// Runs `inbetween bench`.
pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    if !(args.seconds.is_finite() && args.seconds > 0.0) {
        return Err(InputError::value(
            "--seconds",
            format!("{} is not a positive duration", args.seconds),
        )
        .into());
    }
    super::content_file::check_fps(Some(args.fps))?;
    if let Some(json) = &args.json {
        check_writable_file("--json", json)?;
    }
    let size = args
        .size
        .as_deref()
        .map(|s| parse_size("--size", s))
        .transpose()?;
    if let Some(f) = args.file.as_ref().filter(|f| !f.is_file()) {
        return Err(InputError::file(f, "file not found").into());
    }
    let work = BenchWork { size, args: &args };
    with_loader(
        args.file.as_deref(),
        inbetween::scene::DEFAULT_MAX_MEMORY,
        args.fps,
        work,
    )
}

/// `bench`'s work on a file of any kind.
struct BenchWork<'a> {
    size: Option<(u32, u32)>,
    args: &'a BenchArgs,
}

impl WithLoader for BenchWork<'_> {
    type Output = ();

    fn with<L: Loader>(self, mut loader: L, file: &Path, _: Option<PathBuf>) -> anyhow::Result<()> {
        let name = match &self.args.file {
            Some(f) => f.display().to_string(),
            None => "embedded demo".to_string(),
        };
        bench(loader.load(file)?, &name, self.size, self.args)
    }
}

/// Renders back to back on one core for about a second: the producer's ceiling.
fn sustained_fps<C: Content>(
    content: &Arc<C>,
    size: (u32, u32),
    fps: u32,
    core: Option<core_affinity::CoreId>,
) -> f64 {
    let content = content.clone();
    std::thread::spawn(move || {
        if let Some(c) = core {
            core_affinity::set_for_current(c);
        }
        let mut playback = Playback::new(content, None, size, fps, Rotation::None, 0);
        let mut out = inbetween::raster::Pixmap::new(size.0, size.1);
        for n in 0..10 {
            playback.render(n, &mut out);
        }
        let t = Instant::now();
        let mut n = 10;
        while t.elapsed() < Duration::from_secs(1) || n < 40 {
            playback.render(n, &mut out);
            n += 1;
        }
        (n - 10) as f64 / t.elapsed().as_secs_f64()
    })
    .join()
    .unwrap_or(0.0)
}

fn bench<C: Content>(
    content: Arc<C>,
    name: &str,
    size: Option<(u32, u32)>,
    args: &BenchArgs,
) -> anyhow::Result<()> {
    let cores = core_affinity::get_core_ids().filter(|c| c.len() >= 2);
    let out_size = size.unwrap_or_else(|| content.canvas_size());
    let sustained = sustained_fps(&content, out_size, args.fps, cores.as_ref().map(|c| c[1]));
    let frames = (args.seconds * args.fps as f64).round().max(1.0) as u64;
    let host_reference = host_noise::measure(
        cores.as_ref().map(|c| c[1]),
        args.fps,
        frames.min((HOST_REFERENCE_SECONDS * args.fps as f64) as u64),
    );
    let runtime = Runtime::new(
        content.clone(),
        Options {
            fps: args.fps,
            out_size: Some(out_size),
            frames: Some(frames),
            pin_cores: cores.is_some(),
            ..Options::default()
        },
    );
    // Control changes: the same content swapped in every half second (fresh state each
    // time), timed from the swap to the first presented frame drawn after it.
    let swaps = runtime.swapper();
    let stop = runtime.stop_flag();
    let injector = std::thread::spawn(move || {
        let mut next = Instant::now() + Duration::from_millis(700);
        while !stop.load(Ordering::Relaxed) {
            std::thread::sleep(Duration::from_millis(10));
            if Instant::now() >= next {
                next += Duration::from_millis(500);
                let swap = Swap {
                    content: content.clone(),
                    issued: Instant::now(),
                };
                if swaps.send(swap).is_err() {
                    break;
                }
            }
        }
    });
    let cpu_before = CpuTimes::now();
    let (_, stats) = runtime.run(&mut NullSink)?;
    let cpu_steal_percent = CpuTimes::now()
        .zip(cpu_before)
        .and_then(|(after, before)| after.steal_percent_since(&before));
    let _ = injector.join();
    let period_ms = 1e3 / args.fps as f64;
    let latency_periods = stats.control_latency.max_ms / period_ms;
    let budgets_met = stats.misses == 0
        && stats.production.p99_ms < P99_BUDGET_MS
        && latency_periods <= 2.0
        && stats.control_latency.count > 0;
    let report = Report {
        content: name.to_string(),
        size: out_size,
        fps: args.fps,
        seconds: args.seconds,
        cores_pinned: cores.is_some(),
        frames_presented: stats.frames_presented,
        misses: stats.misses,
        frames_skipped: stats.frames_skipped,
        production: stats.production,
        production_cpu: stats.production_cpu,
        presentation_interval: stats.presentation_interval,
        presentation_jitter: stats.presentation_jitter,
        control_latency: stats.control_latency,
        control_latency_periods_max: latency_periods,
        sustained_fps: sustained,
        host_reference,
        cpu_steal_percent,
        budgets_met,
    };
    print_table(&report);
    if let Some(path) = &args.json {
        write_json(&report, path)?;
    }
    if !budgets_met {
        let need = format!(
            "need 0 misses, p99 production < {P99_BUDGET_MS} ms, control latency <= 2 periods"
        );
        if args.assert_budget {
            anyhow::bail!("budget missed: {need}");
        }
        println!("budget missed ({need}); a report, not a failure: --assert-budget fails on it");
    }
    Ok(())
}

fn print_table(r: &Report) {
    println!(
        "bench: {} at {}x{}, {} fps, {} s, cores pinned: {}",
        r.content, r.size.0, r.size.1, r.fps, r.seconds, r.cores_pinned
    );
    println!(
        "{:<24} {:>9} {:>9} {:>9} {:>9}",
        "ms", "p50", "p99", "max", "count"
    );
    for (label, s) in [
        ("production", &r.production),
        ("production CPU time", &r.production_cpu),
        ("presentation interval", &r.presentation_interval),
        ("presentation jitter", &r.presentation_jitter),
        ("control latency", &r.control_latency),
    ] {
        println!(
            "{label:<24} {:>9.3} {:>9.3} {:>9.3} {:>9}",
            s.p50_ms, s.p99_ms, s.max_ms, s.count
        );
    }
    println!("frames presented        {:>9}", r.frames_presented);
    println!("misses                  {:>9}", r.misses);
    println!("producer skips          {:>9}", r.frames_skipped);
    println!("sustained producer fps  {:>9.1}", r.sustained_fps);
    println!(
        "control latency max     {:>9.2} periods",
        r.control_latency_periods_max
    );
    println!("host reference, each period on the producer's core:");
    for (label, u) in [
        ("  arithmetic unit", &r.host_reference.arithmetic),
        ("  memory unit", &r.host_reference.memory),
    ] {
        println!(
            "{label:<24} {:>9.3} {:>9.3} {:>9.3} {:>9}   ({:.2} ms undisturbed, p99 {:.1}x)",
            u.time.p50_ms,
            u.time.p99_ms,
            u.time.max_ms,
            u.time.count,
            u.unit_ms,
            u.p99_slowdown()
        );
    }
    match r.cpu_steal_percent {
        Some(p) => println!("cpu stolen (hypervisor) {:>8.1} %", p),
        None => println!("cpu stolen (hypervisor)   unknown"),
    }
    println!("budgets met             {:>9}", r.budgets_met);
    let worst = r
        .host_reference
        .arithmetic
        .p99_slowdown()
        .max(r.host_reference.memory.p99_slowdown());
    if worst >= 2.0 {
        println!(
            "note: constant work took {worst:.1}x its undisturbed time at the 99th percentile: \
             on this machine a frame of half the budget can miss it"
        );
    }
}

fn write_json(r: &Report, path: &Path) -> anyhow::Result<()> {
    inbetween::atomic_file::write_atomically(
        path,
        (serde_json::to_string_pretty(r)? + "\n").as_bytes(),
    )
    .map_err(|e| InputError::file(path, format!("cannot write: {e}")))?;
    Ok(())
}
