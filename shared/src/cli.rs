//! Command-line pieces every binary shares.

/// The settings of a command's problem: `--set NAME=VALUE`, repeatable (parsed and
/// checked against the problem's declared settings by `toast_planner::ProblemSettings`).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct SetArgs {
    /// A setting of the problem, NAME=VALUE (repeatable), e.g. --set r_dist=0.1 for the
    /// rover's obstacle clearance radius. `toast-solver problems` lists every problem's
    /// settings and defaults.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
}
