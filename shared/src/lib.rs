//! # toast-shared: the wire between the toast-rt processes
//!
//! Data only: the `#[repr(C)]` payloads the simulator, predictor and solver exchange
//! over iceoryx2 shared memory (`ProblemMsg`, `WarmStartMsg`, `TrajectoryMsg`), sized by
//! `const` maxima that fit both problems, plus the service and event names. No logic,
//! no dependencies beyond what the payloads need, so every process maps the same bytes.
//!
//! The payloads arrive with the pipeline (see `ARCHITECTURE.md`); until then this crate
//! holds only the dimensions they will be sized by.
#![forbid(unsafe_code)]

/// Largest parameter vector of a known problem (rover: 19).
pub const MAX_THETA: usize = 19;
/// Largest primal vector of a known problem (rover: 486).
pub const MAX_W: usize = 486;
/// Largest constraint vector of a known problem (rover: 669).
pub const MAX_G: usize = 669;
