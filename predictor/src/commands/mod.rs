//! The subcommands and what they share.

pub mod compare;
pub mod eval;
pub mod predict;
pub mod relabel;
pub mod sensitivity;
pub mod serve;
pub mod train;

use std::fmt::Display;
use toast_predictor::infer::Conditioning;

/// The options that override a model's warm-start conditioning (`eval`, `predict`,
/// `serve`).
#[derive(Debug, clap::Args)]
pub struct ConditioningArgs {
    /// Gauss-Newton repair steps on the predicted controls so that their rollout meets
    /// the terminal, path and state-bound constraints it misses (default: the model's
    /// own setting, its JSON's `repair`; 0: the paper's plain rollout).
    #[arg(long)]
    repair: Option<usize>,
    /// Raise the multipliers of the inequality rows and state bounds that the predicted
    /// point touches (within 1e-3) to at least 1e-2, so that IPOPT's first barrier steps
    /// are not blown up by near-zero slack/multiplier pairs (default: the model's own
    /// setting, its JSON's `floor_duals`).
    #[arg(long, value_name = "BOOL")]
    floor_duals: Option<bool>,
}

impl ConditioningArgs {
    /// The overrides given.
    pub fn get(&self) -> Conditioning {
        Conditioning { repair: self.repair, floor_duals: self.floor_duals }
    }
}

/// Why a command failed, and its exit status.
#[derive(Debug)]
pub struct Failure {
    /// 2 for bad input, 1 otherwise.
    pub code: u8,
    /// One line.
    pub message: String,
}

impl Failure {
    /// Bad input: exit 2.
    pub fn input(message: impl Display) -> Self {
        Self { code: 2, message: message.to_string() }
    }

    /// Anything else: exit 1.
    pub fn internal(message: impl Display) -> Self {
        Self { code: 1, message: message.to_string() }
    }
}

/// Result of a command.
pub type Outcome = Result<(), Failure>;
