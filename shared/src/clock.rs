//! One clock for all processes: `CLOCK_MONOTONIC` in nanoseconds, so that a timestamp
//! written by one process can be subtracted from one read by another (per-hop transport).

/// Nanoseconds of `CLOCK_MONOTONIC` (the same in every process of the machine).
pub fn now_ns() -> u64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::Monotonic);
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

/// `later - earlier` in nanoseconds, 0 if the stamps are out of order (a garbled message).
pub fn since(earlier: u64, later: u64) -> u64 {
    later.saturating_sub(earlier)
}
