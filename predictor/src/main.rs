//! `toast-predictor`: train networks, predict warm starts with them, and serve them in
//! the online pipeline, for the problems of [`toast_planner::Builtin`]
//! ([`toast_predictor::cli`]).
//!
//! Exit status: 0 on success, 2 for bad input (a one-line message names the file and
//! what is wrong), 1 for anything else.
#![forbid(unsafe_code)]

/// mimalloc for every allocation of the process: training allocates each batch's
/// tensors afresh (measured in docs/history/training.md), and a serving predictor keeps the pages
/// it frees (`toast_shared::allocator`), so that its resident memory stays flat.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    let _ = toast_shared::allocator::keep_freed_pages();
    let _ = toast_shared::allocator::no_transparent_huge_pages();
    toast_predictor::cli::main::<toast_planner::Builtin>()
}
