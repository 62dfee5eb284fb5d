//! # toast-simulator: the plant and the receding-horizon loop
//!
//! Owns the true state of each scenario (rover drive among obstacles, powered descent),
//! sends each cycle's problem to the predictor and solver processes, applies the first
//! control of every returned trajectory through the planner's dynamics (the same
//! forward-Euler step the optimizer plans with, plus optional process noise), and writes
//! one record per cycle: nothing that happens in a cycle goes unrecorded.
//!
//! - [`plant`]: what is problem-specific: goal test, safe fallback command, noise.
//! - [`run`]: the loop (deadlines, fallbacks, pacing, phases for A/B runs).
//! - [`record`]: the per-cycle record and the reports built from records and summaries.
//! - [`plot`]: the latency figure (PNG).
#![forbid(unsafe_code)]

pub mod plant;
pub mod plot;
pub mod record;
pub mod run;
