//! The full-size runs of the long tests: `INBETWEEN_LONG=1` asks for them (`.ci/run` sets it
//! in a step of its own after the main test command); by default those tests run the same
//! assertions on a shorter input, so `cargo test --release` stays within its time (included
//! by those tests: `#[path = "support/long.rs"] mod long;`).

/// `full` when `INBETWEEN_LONG` is set (to anything but empty or `0`), else `short`; says
/// which on stderr, so a run's log shows what it covered.
pub fn pick<T: std::fmt::Debug>(what: &str, short: T, full: T) -> T {
    let long = std::env::var_os("INBETWEEN_LONG").is_some_and(|v| !v.is_empty() && v != "0");
    let (size, value) = if long {
        ("full size", full)
    } else {
        ("short; INBETWEEN_LONG=1 for the full size", short)
    };
    eprintln!("{what}: {value:?} ({size})");
    value
}
