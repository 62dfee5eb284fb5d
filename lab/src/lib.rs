//! # toast-lab: the offline lab
//!
//! What is measured about the learned warm starts away from the real-time loop: it runs
//! IPOPT ([`toast_solver`]) on the predictions of trained models ([`toast_predictor`]).
//!
//! * [`eval`]: test-split metrics, IPOPT solves from cold and warm starts, the paper's
//!   tables, and the loss-sensitivity study.
//! * [`candidates`]: the selecting predictor's merit against the iterations of every
//!   candidate, in an in-process closed loop with scenario events.
//! * [`heldout`]: a model's speedup on fresh seeds (no dataset's), with its spread.
//! * [`check`]: the checklist of a new problem (sizes, cold and warm convergence, MUMPS,
//!   derivatives).
//! * [`relabel`]: better dataset labels from a model's warm starts.
//! * [`recipe`]: a problem's training settings found by measured IPOPT time, its model
//!   trained and reported on fresh seeds, in one resumable run.
//! * [`figures`]: the paper's figures as PNG.
//! * [`cli`]: the `toast-lab` command line for any registry of problems.
#![forbid(unsafe_code)]
// What a command prints goes through `toast_shared::out!` / `outln!` (an output the system
// refuses is exit 2, not `println!`'s panic).
#![cfg_attr(not(test), deny(clippy::print_stdout))]

pub mod candidates;
pub mod check;
pub mod cli;
pub mod eval;
pub mod figures;
pub mod heldout;
pub mod recipe;
pub mod relabel;
