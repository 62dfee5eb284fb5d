//! The `toast-predictor` command line, for any registry of problems: the binary of
//! this crate serves [`toast_planner::Builtin`]; a user's crate calls [`main`] with its
//! own list (docs/your-problem.md).

mod conditioning;
pub mod export;
pub mod predict;
pub mod serve;
#[cfg(feature = "train")]
pub mod train;

pub use conditioning::ConditioningArgs;
pub use toast_shared::exit::{Failure, Outcome};

use clap::{Parser, Subcommand};
use std::process::ExitCode;
use toast_planner::{ProblemError, ProblemSettings, Registry};
use toast_shared::cli::SetArgs;

/// Networks that predict the controls and multipliers of trajectory optimization
/// problems (SPEC.md), trained with the constraint-informed losses, and their warm
/// starts for IPOPT.
#[derive(Parser)]
#[command(
    name = "toast-predictor",
    version,
    max_term_width = 100,
    after_help = "Example:\n  toast-predictor train --data data/rover --arch ff --loss lagrangian-mse --out models/my-rover-ff\n  toast-predictor predict --model models/rover-ff-lagrangian-mse --instance inst/rover-s1-00000.json"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    #[cfg(feature = "train")]
    Train(train::Args),
    Predict(predict::Args),
    Serve(serve::Args),
    Export(export::Args),
    /// Moved: `toast-lab eval`, `relabel`, `compare` and `sensitivity` (the offline lab).
    #[command(external_subcommand)]
    Moved(Vec<String>),
}

/// `toast-predictor` for the problems of registry `R`: parses the command line, runs
/// the command, and exits as every toast-rt binary does (0, 2 for bad input with a
/// one-line message, 1 otherwise).
pub fn main<R: Registry>() -> ExitCode {
    if let Err(e) = R::check() {
        return toast_shared::exit::finish(
            "toast-predictor",
            Err(Failure::internal(format!("the problem registry: {e}"))),
        );
    }
    let result = match toast_shared::cli::parse_or_exit::<Cli>("toast-predictor").command {
        #[cfg(feature = "train")]
        Command::Train(args) => {
            // Before anything starts a thread: the trainer's threads take shares of the
            // batch, and candle's own would contend with them.
            crate::candle_threads::single_threaded_candle();
            train::run::<R>(args)
        }
        Command::Predict(args) => predict::run::<R>(args),
        Command::Serve(args) => serve::run::<R>(args),
        Command::Export(args) => export::run(args),
        Command::Moved(words) => Err(moved(words.first().map_or("", String::as_str))),
    };
    toast_shared::exit::finish("toast-predictor", result)
}

/// The settings `--set` gives.
pub fn given(set: &SetArgs) -> Result<ProblemSettings, Failure> {
    ProblemSettings::parse(&set.set).map_err(|e| Failure::input(format!("--set: {e}")))
}

/// A problem that cannot be had is bad input.
pub fn problem_failure(e: ProblemError) -> Failure {
    Failure::input(e)
}

/// The commands of the offline lab, which left this binary so that the real-time
/// predictor links neither IPOPT nor plotters.
const LAB: [&str; 4] = ["eval", "relabel", "compare", "sensitivity"];

fn moved(command: &str) -> Failure {
    if command == "train" && !cfg!(feature = "train") {
        Failure::input(
            "this toast-predictor was built without training (the pipeline's build, scripts/setup.sh): \
             `cargo build --release -p toast-predictor` builds it with",
        )
    } else if LAB.contains(&command) {
        Failure::input(format!("`{command}` is a command of the offline lab now: run `toast-lab {command}`"))
    } else {
        Failure::input(format!(
            "unrecognized subcommand `{command}` (commands: train, predict, serve, export; see --help)"
        ))
    }
}
