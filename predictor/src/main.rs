//! `toast-predictor`: train TOAST networks, predict warm starts with them, and serve them
//! in the online pipeline.
//!
//! Exit status: 0 on success, 2 for bad input (a one-line message names the file and
//! what is wrong), 1 for anything else.
#![deny(unsafe_code)]

#[cfg(feature = "train")]
mod candle_threads;
mod commands;

/// mimalloc for every allocation of the process: training allocates each batch's
/// tensors afresh (measured in docs/results.md). The serving build has no use for it.
#[cfg(feature = "train")]
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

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
    #[cfg(feature = "train")]
    Train(commands::train::Args),
    Predict(commands::predict::Args),
    Serve(commands::serve::Args),
    /// Moved: `toast-lab eval`, `relabel`, `compare` and `sensitivity` (the offline lab).
    #[command(external_subcommand)]
    Moved(Vec<String>),
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        #[cfg(feature = "train")]
        Command::Train(args) => {
            // Before anything starts a thread: the trainer's threads take shares of the
            // batch, and candle's own would contend with them.
            candle_threads::single_threaded_candle();
            commands::train::run(args)
        }
        Command::Predict(args) => commands::predict::run(args),
        Command::Serve(args) => commands::serve::run(args),
        Command::Moved(words) => Err(moved(words.first().map_or("", String::as_str))),
    };
    toast_shared::exit::finish("toast-predictor", result)
}

/// The commands of the offline lab, which left this binary so that the real-time
/// predictor links neither IPOPT nor plotters.
const LAB: [&str; 4] = ["eval", "relabel", "compare", "sensitivity"];

fn moved(command: &str) -> commands::Failure {
    if command == "train" && !cfg!(feature = "train") {
        commands::Failure::input(
            "this toast-predictor was built without training (the pipeline's build, scripts/setup.sh): \
             `cargo build --release -p toast-predictor` builds it with",
        )
    } else if LAB.contains(&command) {
        commands::Failure::input(format!("`{command}` is a command of the offline lab now: run `toast-lab {command}`"))
    } else {
        commands::Failure::input(format!(
            "unrecognized subcommand `{command}` (commands: train, predict, serve; see --help)"
        ))
    }
}
