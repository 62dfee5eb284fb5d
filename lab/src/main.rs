//! `toast-lab`: evaluate trained models against IPOPT, relabel datasets, and draw the
//! paper's tables and figures, for the problems of [`toast_planner::Builtin`]
//! ([`toast_lab::cli`]).
//!
//! Exit status: 0 on success, 2 for bad input (a one-line message names the file and
//! what is wrong), 1 for anything else.
#![forbid(unsafe_code)]

/// mimalloc, IPOPT's C++ and Fortran allocations included (the `override` feature), as in
/// toast-solver: the lab's solves then take the time the solver's do.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    toast_lab::cli::main::<toast_planner::Builtin>()
}
