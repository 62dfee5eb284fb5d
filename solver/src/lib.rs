//! # toast-solver: IPOPT for toast-rt
//!
//! * [`Solver`]: IPOPT over the NLP of any [`toast_planner::Ocp`], built once and
//!   re-solved for each new parameter vector, cold or warm-started from a full
//!   primal-dual guess ([`WarmStart`]), with the settings of `SPEC.md` section 8
//!   ([`SolverOptions`]).
//! * The FFI is two private modules, with `toast_shared::allocator` the only places in
//!   toast-rt with `unsafe` code, each with its invariants written at its top: `ipopt`
//!   (the NLP callbacks of `ipopt-sys`; the `ipopt` crate is not used: version 0.6
//!   prints `dbg!` lines on every solve) and `kkt_ffi` (the function table through which
//!   IPOPT's `linear_solver faer` calls [`toast_kkt`]).
//! * [`dataset`]: generation of datasets of solved instances in worker processes.
//! * [`serving`]: the solver process's policy ([`serving::SolveServer`]): which warm
//!   start to solve from, the cold-start fallback, the trajectory sent back.
//! * [`cli`]: the `toast-solver` command line (`problems`, `sample`, `solve`, `bench`,
//!   `dataset`, `serve`) over instance and solution files (`SPEC.md` section 5), for any
//!   registry of problems: `cli::main::<R>()`.
#![deny(unsafe_code)]
// What a command prints goes through `toast_shared::out!` / `outln!` (an output the system
// refuses is exit 2, not `println!`'s panic).
#![cfg_attr(not(test), deny(clippy::print_stdout))]

mod adapter;
pub mod cli;
pub mod dataset;
mod elastic;
#[allow(unsafe_code)]
mod ipopt;
#[allow(unsafe_code)]
mod kkt_ffi;
mod options;
pub mod serving;
mod solver;
pub mod stats;

pub use adapter::Interrupt;
pub use elastic::ElasticError;
pub use options::{DEFAULT_LINEAR_SOLVER, LINEAR_SOLVERS, OptionsError, SolverOptions, WarmOptions};
pub use solver::{Solution, SolveError, SolveWork, Solver, SolverError, WarmStart};
pub use toast_planner::{SolveStatus, UnknownStatus};
