//! What the machine does to a constant workload, measured next to `inbetween bench`.
//!
//! On a shared or virtual machine a frame can take several times its usual time because
//! another tenant holds the physical core, not because the renderer did more work. A
//! missed budget means something different in the two cases, so the bench times fixed
//! units of arithmetic and of memory copying at the frame rhythm on the producer's core,
//! and reads how much CPU time the hypervisor stole while the pipeline ran.

use std::hint::black_box;
use std::time::{Duration, Instant};

use hdrhistogram::Histogram;
use serde::Serialize;

use inbetween::runtime::metrics::Summary;

/// How long each unit of the reference workload takes on an undisturbed core. An
/// arithmetic unit and a memory unit run back to back each period: 4 ms together, half
/// the production budget, the size of a frame that should comfortably meet it.
pub const UNIT: Duration = Duration::from_millis(2);

/// Bytes of one 1920 x 1080 RGBA frame: what the memory unit copies, as a renderer does.
const FRAME_BYTES: usize = 1920 * 1080 * 4;

/// The reference workload's timings at the frame rhythm.
#[derive(Serialize)]
pub struct HostNoise {
    /// Dependent integer arithmetic, no memory traffic: time lost to other tenants and
    /// frequency changes.
    pub arithmetic: UnitTimes,
    /// Copies of a 1080p frame between two buffers: also memory bandwidth and cache lost
    /// to other tenants.
    pub memory: UnitTimes,
}

/// How long one kind of unit took, undisturbed and at the frame rhythm.
#[derive(Serialize)]
pub struct UnitTimes {
    /// The unit's calibrated duration (the fastest of several trial runs), in ms.
    pub unit_ms: f64,
    /// Time each unit took at the frame rhythm.
    pub time: Summary,
}

impl UnitTimes {
    /// How many times its undisturbed duration the unit took at the 99th percentile.
    pub fn p99_slowdown(&self) -> f64 {
        self.time.p99_ms / self.unit_ms
    }
}

/// Runs one arithmetic and one memory unit once per frame period for `frames` frames on
/// `core`, timing each.
pub fn measure(core: Option<core_affinity::CoreId>, fps: u32, frames: u64) -> HostNoise {
    std::thread::spawn(move || {
        if let Some(c) = core {
            core_affinity::set_for_current(c);
        }
        let mut arithmetic = Unit::new(Arithmetic);
        let mut memory = Unit::new(Memory::new());
        let period = Duration::from_secs_f64(1.0 / fps as f64);
        let start = Instant::now();
        for n in 0..frames {
            let due = start + period.mul_f64(n as f64);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
            arithmetic.run_timed();
            memory.run_timed();
        }
        HostNoise {
            arithmetic: arithmetic.times(),
            memory: memory.times(),
        }
    })
    .join()
    .expect("the reference workload does not panic")
}

/// A workload whose amount is set in rounds, the same instructions every time.
trait Work {
    fn run(&mut self, rounds: u64);
}

/// One kind of unit, calibrated to [`UNIT`], with the histogram of its timings.
struct Unit<W> {
    work: W,
    rounds: u64,
    unit: Duration,
    histogram: Histogram<u64>,
}

impl<W: Work> Unit<W> {
    fn new(mut work: W) -> Self {
        let rounds = calibrate(&mut work, UNIT);
        let unit = fastest_of(&mut work, 5, rounds);
        Unit {
            work,
            rounds,
            unit,
            histogram: Histogram::new_with_bounds(1_000, 10_000_000_000, 3)
                .expect("static histogram bounds are valid"),
        }
    }

    fn run_timed(&mut self) {
        let took = time_rounds(&mut self.work, self.rounds);
        self.histogram.saturating_record(took.as_nanos() as u64);
    }

    fn times(&self) -> UnitTimes {
        UnitTimes {
            unit_ms: self.unit.as_secs_f64() * 1e3,
            time: Summary::of(&self.histogram),
        }
    }
}

/// The number of rounds of `work` that take about `unit` on this core: scaled from a
/// first estimate, then checked and scaled once more (a trial slowed by a neighbour would
/// otherwise leave the unit short).
fn calibrate(work: &mut impl Work, unit: Duration) -> u64 {
    let mut rounds = 1u64;
    let mut took = fastest_of(work, 3, rounds);
    while took < unit / 8 {
        rounds *= 4;
        took = fastest_of(work, 3, rounds);
    }
    for _ in 0..2 {
        let scaled = rounds as f64 * unit.as_secs_f64() / took.as_secs_f64();
        rounds = scaled.round().max(1.0) as u64;
        took = fastest_of(work, 5, rounds);
    }
    rounds
}

/// The shortest of `trials` timings of `rounds` rounds: the undisturbed speed.
fn fastest_of(work: &mut impl Work, trials: usize, rounds: u64) -> Duration {
    (0..trials)
        .map(|_| time_rounds(work, rounds))
        .min()
        .unwrap_or_default()
}

fn time_rounds(work: &mut impl Work, rounds: u64) -> Duration {
    let t = Instant::now();
    work.run(black_box(rounds));
    t.elapsed()
}

/// A dependent chain of integer arithmetic, 1000 steps a round: the same instructions
/// every time, no memory traffic, nothing the compiler can fold away.
struct Arithmetic;

impl Work for Arithmetic {
    fn run(&mut self, rounds: u64) {
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        for i in 0..rounds * 1000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x = x.wrapping_add(i);
        }
        black_box(x);
    }
}

/// Copies a 1080p frame between two buffers, a sixteenth of it a round (so a unit of a
/// few ms can be sized finely), walking on through the frame.
struct Memory {
    from: Vec<u8>,
    to: Vec<u8>,
    next: usize,
}

impl Memory {
    const CHUNK: usize = FRAME_BYTES / 16;

    /// Both buffers, with every page already faulted in (one whole copy), so that no
    /// trial pays for first touches.
    fn new() -> Self {
        let mut memory = Memory {
            from: vec![1; FRAME_BYTES],
            to: vec![0; FRAME_BYTES],
            next: 0,
        };
        memory.run(16);
        memory
    }
}

impl Work for Memory {
    fn run(&mut self, rounds: u64) {
        for _ in 0..rounds {
            let at = self.next * Self::CHUNK;
            self.to[at..at + Self::CHUNK].copy_from_slice(&self.from[at..at + Self::CHUNK]);
            self.next = (self.next + 1) % 16;
        }
        black_box(&self.to);
    }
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
        let short = calibrate(&mut Arithmetic, Duration::from_millis(1));
        let long = calibrate(&mut Arithmetic, Duration::from_millis(4));
        assert!(long > short, "{long} rounds for 4 ms, {short} for 1 ms");
        let mut memory = Memory::new();
        let short = calibrate(&mut memory, Duration::from_millis(1));
        let long = calibrate(&mut memory, Duration::from_millis(4));
        assert!(long > short, "{long} copies for 4 ms, {short} for 1 ms");
    }
}
