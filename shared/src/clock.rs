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

/// A fresh id for a run: splitmix64 of the wall clock, the monotonic clock and the
/// process id, so that two runs started at once, or one started after another, differ
/// (not a secret: it tells runs apart, it does not authenticate them). Never 0.
pub fn run_id() -> u64 {
    let wall = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64);
    let mut x = wall ^ now_ns().rotate_left(32) ^ (u64::from(std::process::id()) << 16);
    x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    (x ^ (x >> 31)).max(1)
}
