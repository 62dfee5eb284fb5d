//! `toast-simulator`: the plant process of the toast-rt pipeline, and its reports, for
//! the problems of [`toast_planner::Builtin`] ([`toast_simulator::cli`]).
//!
//! Exit status: 0 on success, 2 for bad input, 1 for anything else.
#![forbid(unsafe_code)]

fn main() -> std::process::ExitCode {
    toast_simulator::cli::main::<toast_planner::Builtin>()
}
