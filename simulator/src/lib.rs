//! # toast-simulator: the plant and the receding-horizon loop
//!
//! Owns the true state of each scenario (rover drive among obstacles, powered descent),
//! sends each cycle's problem to the predictor and solver processes, applies the first
//! control of every returned trajectory through the planner's dynamics (the same
//! forward-Euler step the optimizer plans with, plus optional process noise), and writes
//! one record per cycle: nothing that happens in a cycle goes unrecorded.
//!
//! - [`closed_loop`]: the loop without IPC ([`ClosedLoop`]): the problem of each cycle,
//!   the plan it follows, the fallbacks, the plant's step.
//! - [`plant`]: the process noise (what is problem-specific is asked of the OCP).
//! - [`run`]: the process adapter (IPC, deadlines, pacing, phases for A/B runs).
//! - [`starts`]: scenario starts read from instance files.
//! - [`record`]: the per-cycle record and the reports built from records and summaries.
//! - [`seeds`]: one A/B on several seeds side by side, as ratios to a baseline phase.
//! - [`plot`]: the latency figure (PNG).
//! - [`cli`]: the `toast-simulator` command line for any registry of problems.
#![forbid(unsafe_code)]
// What a command prints goes through `toast_shared::out!` / `outln!` (an output the system
// refuses is exit 2, not `println!`'s panic).
#![cfg_attr(not(test), deny(clippy::print_stdout))]

pub use closed_loop::ClosedLoop;

pub mod cli;
pub mod closed_loop;
pub mod plant;
pub mod plot;
pub mod record;
pub mod run;
pub mod seeds;
pub mod starts;
