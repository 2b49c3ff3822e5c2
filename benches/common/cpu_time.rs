//! Criterion measured in the benchmarking thread's CPU time instead of wall time: on a
//! shared two-core host a wall-clock sample also counts the time other processes held the
//! core, so figures of one run could not be compared with another's (issue 29 asks for
//! ratios in one run, in CPU time). A frame drawn in two bands counts the band worker's CPU
//! time too.

use criterion::Throughput;
use criterion::measurement::{Measurement, ValueFormatter};
use inbetween::thread_cpu::{band_threads_cpu_ns, thread_cpu_ns};

/// The calling thread's CPU clock plus that of render band threads (nanoseconds), as a
/// criterion measurement.
pub struct ThreadCpu;

impl Measurement for ThreadCpu {
    type Intermediate = u64;
    type Value = u64;

    fn start(&self) -> u64 {
        thread_cpu_ns().expect("a thread CPU clock (Linux)") + band_threads_cpu_ns()
    }

    fn end(&self, start: u64) -> u64 {
        self.start().saturating_sub(start)
    }

    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }

    fn zero(&self) -> u64 {
        0
    }

    fn to_f64(&self, value: &u64) -> f64 {
        *value as f64
    }

    fn formatter(&self) -> &dyn ValueFormatter {
        &CpuFormatter
    }
}

/// Nanoseconds shown as CPU ns, µs or ms.
struct CpuFormatter;

impl ValueFormatter for CpuFormatter {
    fn scale_values(&self, typical: f64, values: &mut [f64]) -> &'static str {
        let (factor, unit) = if typical < 1e3 {
            (1.0, "ns CPU")
        } else if typical < 1e6 {
            (1e-3, "µs CPU")
        } else {
            (1e-6, "ms CPU")
        };
        values.iter_mut().for_each(|v| *v *= factor);
        unit
    }

    fn scale_throughputs(
        &self,
        _: f64,
        throughput: &Throughput,
        values: &mut [f64],
    ) -> &'static str {
        // Items per CPU second, whatever the item (these benches give no throughput).
        let items = match throughput {
            Throughput::Bits(n)
            | Throughput::Bytes(n)
            | Throughput::BytesDecimal(n)
            | Throughput::Elements(n)
            | Throughput::ElementsAndBytes { elements: n, .. } => *n,
        };
        values.iter_mut().for_each(|v| *v = items as f64 * 1e9 / *v);
        "/CPU s"
    }

    fn scale_for_machines(&self, _values: &mut [f64]) -> &'static str {
        "ns"
    }
}
