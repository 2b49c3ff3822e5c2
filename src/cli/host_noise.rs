//! What the machine does to a constant workload, measured next to `inbetween bench`.
//!
//! On a shared or virtual machine a frame can take several times its usual time because
//! another tenant holds the physical core, not because the renderer did more work. A
//! missed budget means something different in the two cases, so the bench times a fixed
//! piece of arithmetic at the frame rhythm on the producer's core, and reads how much CPU
//! time the hypervisor stole while the pipeline ran.

use std::hint::black_box;
use std::time::{Duration, Instant};

use hdrhistogram::Histogram;
use serde::Serialize;

use inbetween::runtime::metrics::Summary;

/// How long one unit of the reference workload takes on an undisturbed core: half the
/// production budget, the size of a frame that should comfortably meet it.
pub const UNIT: Duration = Duration::from_millis(4);

/// The reference workload's timings at the frame rhythm.
#[derive(Serialize)]
pub struct HostNoise {
    /// The unit's calibrated duration (the fastest of several trial runs), in ms.
    pub unit_ms: f64,
    /// Time each unit took at the frame rhythm.
    pub unit_time: Summary,
    /// Units that took longer than the production budget.
    pub units_over_budget: u64,
}

/// Times [`UNIT`] of arithmetic once per frame period for `frames` frames on `core`.
pub fn measure(
    core: Option<core_affinity::CoreId>,
    fps: u32,
    frames: u64,
    budget: Duration,
) -> HostNoise {
    std::thread::spawn(move || {
        if let Some(c) = core {
            core_affinity::set_for_current(c);
        }
        let rounds = calibrate(UNIT);
        let unit_ms = fastest_of(5, rounds).as_secs_f64() * 1e3;
        let mut histogram = Histogram::<u64>::new_with_bounds(1_000, 10_000_000_000, 3)
            .expect("static histogram bounds are valid");
        let mut over_budget = 0;
        let period = Duration::from_secs_f64(1.0 / fps as f64);
        let start = Instant::now();
        for n in 0..frames {
            let due = start + period.mul_f64(n as f64);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
            let took = time_rounds(rounds);
            over_budget += u64::from(took > budget);
            histogram.saturating_record(took.as_nanos() as u64);
        }
        HostNoise {
            unit_ms,
            unit_time: Summary::of(&histogram),
            units_over_budget: over_budget,
        }
    })
    .join()
    .expect("the reference workload does not panic")
}

/// The number of rounds of [`work`] that take about `unit` on this core.
fn calibrate(unit: Duration) -> u64 {
    let mut rounds = 1_000u64;
    loop {
        let took = fastest_of(3, rounds);
        if took >= unit / 4 {
            let scaled = rounds as f64 * unit.as_secs_f64() / took.as_secs_f64();
            return scaled.round().max(1.0) as u64;
        }
        rounds *= 4;
    }
}

/// The shortest of `trials` timings of `rounds` rounds: the undisturbed speed.
fn fastest_of(trials: usize, rounds: u64) -> Duration {
    (0..trials)
        .map(|_| time_rounds(rounds))
        .min()
        .unwrap_or_default()
}

fn time_rounds(rounds: u64) -> Duration {
    let t = Instant::now();
    black_box(work(black_box(rounds)));
    t.elapsed()
}

/// A dependent chain of integer arithmetic: the same instructions every time, no memory
/// traffic, nothing the compiler can fold away.
fn work(rounds: u64) -> u64 {
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    for i in 0..rounds {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x = x.wrapping_add(i);
    }
    x
}

/// CPU time counters of the whole machine, to tell how much the hypervisor took.
#[derive(Clone, Copy)]
pub struct CpuTimes {
    steal: u64,
    total: u64,
}

impl CpuTimes {
    /// Reads the machine's counters (`/proc/stat`); `None` where there are none.
    pub fn now() -> Option<CpuTimes> {
        let stat = std::fs::read_to_string("/proc/stat").ok()?;
        parse_cpu_line(stat.lines().next()?)
    }

    /// Percentage of all CPU time between `earlier` and `self` that was stolen.
    pub fn steal_percent_since(&self, earlier: &CpuTimes) -> Option<f64> {
        let total = self.total.checked_sub(earlier.total)?;
        let steal = self.steal.checked_sub(earlier.steal)?;
        (total > 0).then(|| 100.0 * steal as f64 / total as f64)
    }
}

/// Parses the aggregate `cpu` line of `/proc/stat`: user nice system idle iowait irq
/// softirq steal (guest time is already counted in user).
fn parse_cpu_line(line: &str) -> Option<CpuTimes> {
    let mut fields = line.split_whitespace();
    if fields.next()? != "cpu" {
        return None;
    }
    let values: Vec<u64> = fields
        .take(8)
        .map(|f| f.parse().ok())
        .collect::<Option<_>>()?;
    if values.len() < 8 {
        return None;
    }
    Some(CpuTimes {
        steal: values[7],
        total: values.iter().sum(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steal_share_is_read_from_the_aggregate_cpu_line() {
        let before = parse_cpu_line("cpu  100 0 20 860 10 0 0 10 0 0").unwrap();
        let after = parse_cpu_line("cpu  150 0 30 1000 10 0 0 60 0 0").unwrap();
        // 250 ticks passed, 50 of them stolen.
        assert_eq!(after.steal_percent_since(&before), Some(20.0));
        assert!(parse_cpu_line("cpu0 1 2 3 4 5 6 7 8").is_none());
        assert!(parse_cpu_line("cpu 1 2 3").is_none());
    }

    #[test]
    fn calibrated_rounds_scale_with_the_unit() {
        let short = calibrate(Duration::from_millis(1));
        let long = calibrate(Duration::from_millis(4));
        assert!(long > short, "{long} rounds for 4 ms, {short} for 1 ms");
    }
}
