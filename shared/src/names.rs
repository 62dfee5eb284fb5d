//! Service names. Every run has a prefix (default `toast`), so that tests, benchmarks
//! and several pipelines can share a machine without hearing each other.

/// The services of one pipeline. Each name is used twice: a publish-subscribe service
/// carrying the payload, and an event service of the same name that wakes the readers.
#[derive(Debug, Clone)]
pub struct Services {
    /// `ProblemMsg`, simulator -> predictor and solver.
    pub problem: String,
    /// `WarmStartMsg`, predictor -> solver.
    pub warm_start: String,
    /// `TrajectoryMsg`, solver -> simulator (and the shift baseline).
    pub trajectory: String,
}

/// The prefix used when none is given.
pub const DEFAULT_PREFIX: &str = "toast";

impl Services {
    /// Names under `prefix` (letters, digits, `-`, `_`).
    pub fn new(prefix: &str) -> Result<Self, String> {
        if prefix.is_empty()
            || prefix.len() > 64
            || !prefix.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(format!("service prefix {prefix:?}: use 1-64 letters, digits, '-' or '_'"));
        }
        Ok(Self {
            problem: format!("{prefix}/problem"),
            warm_start: format!("{prefix}/warm_start"),
            trajectory: format!("{prefix}/trajectory"),
        })
    }
}
