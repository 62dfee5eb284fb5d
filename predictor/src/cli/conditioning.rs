//! Command-line options that more than one binary takes: the overrides of a model's
//! warm-start conditioning (`toast-predictor predict` and `serve`, `toast-lab eval`).

use crate::infer::Conditioning;

/// The options that override a model's warm-start conditioning.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ConditioningArgs {
    /// Gauss-Newton repair steps on the predicted controls so that their rollout meets
    /// the terminal, path and state-bound constraints it misses (default: the model's
    /// own setting, its JSON's `repair`; 0: the paper's plain rollout).
    #[arg(long, value_parser = clap::value_parser!(u16).range(0..=toast_planner::MAX_REPAIR_STEPS as i64))]
    repair: Option<u16>,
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
        Conditioning { repair: self.repair.map(usize::from), floor_duals: self.floor_duals }
    }
}
