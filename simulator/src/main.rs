//! `toast-simulator`: the plant process of the toast-rt pipeline, and its reports, for
//! the problems of [`toast_planner::Builtin`] ([`toast_simulator::cli`]).
//!
//! Exit status: 0 on success, 2 for bad input, 1 for anything else.
#![forbid(unsafe_code)]

/// The solver's and the predictor's allocator: its freed pages kept (`cli::main`).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    toast_simulator::cli::main::<toast_planner::Builtin>()
}
