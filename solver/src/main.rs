//! `toast-solver`: IPOPT on the TOAST problems from the command line.
//!
//! Exit status: 0 when the command ran (an infeasible instance is an answer: its status
//! says so), 2 for bad input (a one-line message names the file and what is wrong), 1
//! for anything else.
#![forbid(unsafe_code)]

mod commands;

/// mimalloc for Rust's allocations too; IPOPT's C++ and Fortran ones get it through the
/// crate's `override` feature (solver/Cargo.toml).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// IPOPT on the TOAST problems (Lunar rover, Mars powered descent) of SPEC.md.
///
/// Instances and solutions are the JSON files of SPEC.md section 5: an instance is
/// {"problem": "rover"|"pdg", "theta": [...]}, a solution holds status, cost,
/// iterations, solve_time_s, w, lambda and nu. IPOPT runs on one thread and prints
/// nothing unless --print-level asks.
#[derive(Parser)]
#[command(name = "toast-solver", version, max_term_width = 100)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    Sample(commands::sample::Args),
    Solve(commands::solve::Args),
    Bench(commands::bench::Args),
    Dataset(commands::dataset::Args),
    Serve(commands::serve::Args),
    #[command(hide = true)]
    DatasetWorker(commands::dataset::WorkerArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Sample(args) => commands::sample::run(args),
        Command::Solve(args) => commands::solve::run(args),
        Command::Bench(args) => commands::bench::run(args),
        Command::Dataset(args) => commands::dataset::run(args),
        Command::Serve(args) => commands::serve::run(args),
        Command::DatasetWorker(args) => commands::dataset::run_worker_command(args),
    };
    toast_shared::exit::finish("toast-solver", result)
}
