//! `toast-solver`: IPOPT on the problems of [`toast_planner::Builtin`] from the command
//! line ([`toast_solver::cli`]).
//!
//! Exit status: 0 when the command ran (an infeasible instance is an answer: its status
//! says so), 2 for bad input (a one-line message names the file and what is wrong), 1
//! for anything else.
#![forbid(unsafe_code)]

/// mimalloc for Rust's allocations too; IPOPT's C++ and Fortran ones get it through the
/// crate's `override` feature (solver/Cargo.toml).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    toast_solver::cli::main::<toast_planner::Builtin>()
}
