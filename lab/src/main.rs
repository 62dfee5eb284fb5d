//! `toast-lab`: evaluate trained models against IPOPT, relabel datasets, and draw the
//! paper's tables and figures.
//!
//! Exit status: 0 on success, 2 for bad input (a one-line message names the file and
//! what is wrong), 1 for anything else.
#![forbid(unsafe_code)]

mod commands;

/// mimalloc, IPOPT's C++ and Fortran allocations included (the `override` feature), as in
/// toast-solver: the lab's solves then take the time the solver's do.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// The offline lab of toast-rt: what the learned warm starts of `toast-predictor` models
/// do for IPOPT on held-out instances, measured and set beside the paper's tables.
#[derive(Parser)]
#[command(name = "toast-lab", version, max_term_width = 100)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    Eval(commands::eval::Args),
    Candidates(commands::candidates::Args),
    Relabel(commands::relabel::Args),
    Compare(commands::compare::Args),
    Sensitivity(commands::sensitivity::Args),
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Eval(args) => commands::eval::run(args),
        Command::Candidates(args) => commands::candidates::run(args),
        Command::Relabel(args) => commands::relabel::run(args),
        Command::Compare(args) => commands::compare::run(args),
        Command::Sensitivity(args) => commands::sensitivity::run(args),
    };
    toast_shared::exit::finish("toast-lab", result)
}
