//! # toast-shared: the wire between the toast-rt processes
//!
//! The messages the simulator, predictor and solver exchange over iceoryx2 shared memory
//! ([`msg`]: a `#[repr(C)]` header each and a slice of numbers sized by the problem
//! served), the service names, and what every process needs to use them the same way: a
//! monotonic clock all processes read alike, the start-up cleanup of dead peers, the
//! per-stage latency histograms, and the rules every binary applies alike ([`exit`]:
//! failures and exit statuses; [`stats`]: percentiles; [`cli`]: the problem flags and
//! bounded durations; [`process`]: stopping with the launcher, directory locks;
//! `allocator`, with the `mimalloc` feature: mimalloc keeps the pages it frees, the one
//! module with `unsafe` code here).
//!
//! ```text
//! simulator --problem--> predictor --warm start--> solver --trajectory--> simulator
//!                \_______________________________________/ (solver: cold start if late)
//! ```
#![deny(unsafe_code)]
// What a command prints goes through `toast_shared::out!` / `outln!` (an output the system
// refuses is exit 2, not `println!`'s panic).
#![cfg_attr(not(test), deny(clippy::print_stdout))]

#[cfg(feature = "mimalloc-settings")]
#[allow(unsafe_code)]
pub mod allocator;
pub mod cli;
pub mod clock;
pub mod exit;
pub mod ipc;
pub mod latency;
pub mod msg;
pub mod names;
pub mod process;
pub mod stats;

pub use msg::{
    Dims, LaneReport, LaneState, PointKind, ProblemHeader, TrajectoryHeader, WarmSource, WarmStartHeader, WarmUsed,
    warm_flags,
};
pub use names::Services;

/// Bytes of a predictor's name in a message (UTF-8, zero-padded).
pub const NAME_LEN: usize = 64;

/// Writes `name` into a fixed, zero-padded field (cut at a character boundary).
pub fn write_name(field: &mut [u8; NAME_LEN], name: &str) {
    field.fill(0);
    let mut end = name.len().min(NAME_LEN);
    while !name.is_char_boundary(end) {
        end -= 1;
    }
    field[..end].copy_from_slice(&name.as_bytes()[..end]);
}

/// Reads a name written by [`write_name`]; invalid UTF-8 (garbage) reads as `"?"`.
pub fn read_name(field: &[u8; NAME_LEN]) -> &str {
    let end = field.iter().position(|&b| b == 0).unwrap_or(NAME_LEN);
    std::str::from_utf8(&field[..end]).unwrap_or("?")
}
