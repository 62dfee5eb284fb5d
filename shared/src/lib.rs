//! # toast-shared: the wire between the toast-rt processes
//!
//! The `#[repr(C)]` payloads the simulator, predictor and solver exchange over iceoryx2
//! shared memory ([`ProblemMsg`], [`WarmStartMsg`], [`TrajectoryMsg`]), sized by `const`
//! maxima that fit both problems, the service names, and what every process needs to use
//! them the same way: a monotonic clock all processes read alike, in-place loans, the
//! start-up cleanup of dead peers, the per-stage latency histograms, and the rules every
//! binary applies alike ([`exit`]: failures and exit statuses; [`stats`]: percentiles).
//!
//! ```text
//! simulator --ProblemMsg--> predictor --WarmStartMsg--> solver --TrajectoryMsg--> simulator
//!                  \________________________________________/ (solver: cold start if late)
//! ```
#![deny(unsafe_code)]

pub mod clock;
pub mod exit;
pub mod ipc;
pub mod latency;
mod loan;
pub mod msg;
pub mod names;
pub mod stats;

pub use loan::loan_zeroed;
pub use msg::{ProblemMsg, TrajectoryMsg, WarmSource, WarmStartMsg, WarmUsed};
pub use names::Services;

/// Largest parameter vector of a known problem (rover: 19).
pub const MAX_THETA: usize = 19;
/// Largest primal vector of a known problem (rover: 486).
pub const MAX_W: usize = 486;
/// Largest constraint vector of a known problem (rover: 669).
pub const MAX_G: usize = 669;
/// Bytes of a predictor's name in a message (UTF-8, zero-padded).
pub const NAME_LEN: usize = 64;

/// Problem codes on the wire.
pub mod problem_id {
    /// The Lunar rover (SPEC section 2).
    pub const ROVER: u32 = 1;
    /// Mars powered descent (SPEC section 3).
    pub const PDG: u32 = 2;

    /// The code of a problem name (`"rover"`, `"pdg"`).
    pub fn of(name: &str) -> Option<u32> {
        match name {
            "rover" => Some(ROVER),
            "pdg" => Some(PDG),
            _ => None,
        }
    }
}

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
