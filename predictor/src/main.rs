//! `toast-predictor`: train TOAST networks and predict warm starts with them.
//!
//! Exit status: 0 on success, 2 for bad input (a one-line message names the file and
//! what is wrong), 1 for anything else.
#![forbid(unsafe_code)]

mod commands;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Networks that predict the controls and multipliers of the TOAST problems (SPEC.md),
/// trained with the constraint-informed losses, and their warm starts for IPOPT.
#[derive(Parser)]
#[command(name = "toast-predictor", version, max_term_width = 100)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    Train(commands::train::Args),
    Predict(commands::predict::Args),
    Serve(commands::serve::Args),
    Eval(commands::eval::Args),
    Relabel(commands::relabel::Args),
    Compare(commands::compare::Args),
    Sensitivity(commands::sensitivity::Args),
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Train(args) => commands::train::run(args),
        Command::Predict(args) => commands::predict::run(args),
        Command::Serve(args) => commands::serve::run(args),
        Command::Eval(args) => commands::eval::run(args),
        Command::Relabel(args) => commands::relabel::run(args),
        Command::Compare(args) => commands::compare::run(args),
        Command::Sensitivity(args) => commands::sensitivity::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            eprintln!("toast-predictor: error: {}", failure.message.replace('\n', "; "));
            ExitCode::from(failure.code)
        }
    }
}
