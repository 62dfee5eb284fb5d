//! The `toast-lab` command line, for any registry of problems: the binary of this crate
//! serves [`toast_planner::Builtin`]; a user's crate calls [`main`] with its own list
//! (docs/your-problem.md).

pub mod candidates;
pub mod check;
pub mod compare;
pub mod eval;
pub mod heldout;
pub mod recipe;
pub mod relabel;
pub mod sensitivity;

pub use toast_shared::exit::{Failure, Outcome};

use clap::{Parser, Subcommand};
use std::process::ExitCode;
use toast_planner::Registry;

/// The offline lab of toast-rt: what the learned warm starts of `toast-predictor` models
/// do for IPOPT on held-out instances, measured and set beside the paper's tables.
#[derive(Parser)]
#[command(
    name = "toast-lab",
    version,
    max_term_width = 100,
    after_help = "Example:\n  toast-lab eval --model models/rover-ff-lagrangian-mse --data data/rover --solve"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    Eval(eval::Args),
    Heldout(heldout::Args),
    Candidates(candidates::Args),
    Relabel(relabel::Args),
    Compare(compare::Args),
    Sensitivity(sensitivity::Args),
    Check(check::Args),
    Recipe(recipe::Args),
    /// The dataset worker process the recipe's dataset starts (as toast-solver's).
    #[command(hide = true)]
    DatasetWorker(toast_solver::cli::dataset::WorkerArgs),
}

/// `toast-lab` for the problems of registry `R`: parses the command line, runs the
/// command, and exits as every toast-rt binary does (0, 2 for bad input with a one-line
/// message, 1 otherwise).
pub fn main<R: Registry>() -> ExitCode {
    if let Err(e) = R::check() {
        return toast_shared::exit::finish("toast-lab", Err(Failure::internal(format!("the problem registry: {e}"))));
    }
    let command = toast_shared::cli::parse_or_exit::<Cli>("toast-lab").command;
    if matches!(command, Command::Recipe(_)) {
        // Before anything starts a thread, as `toast-predictor train` does: the
        // recipe trains in this process.
        toast_predictor::single_threaded_candle();
    }
    let result = match command {
        Command::Eval(args) => eval::run::<R>(args),
        Command::Heldout(args) => heldout::run::<R>(args),
        Command::Candidates(args) => candidates::run::<R>(args),
        Command::Relabel(args) => relabel::run::<R>(args),
        Command::Compare(args) => compare::run::<R>(args),
        Command::Sensitivity(args) => sensitivity::run(args),
        Command::Check(args) => check::run::<R>(args),
        Command::Recipe(args) => recipe::run::<R>(args),
        Command::DatasetWorker(args) => toast_solver::cli::dataset::run_worker_command::<R>(args),
    };
    toast_shared::exit::finish("toast-lab", result)
}
