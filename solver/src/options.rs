//! IPOPT settings of `SPEC.md` section 8, validated, with their defaults beside them.

use serde::{Deserialize, Serialize};

/// The linear solvers of the KKT systems: `faer`, toast-rt's sparse LDL^T in Rust
/// (`toast-kkt`, through a hook of the IPOPT that scripts/build-ipopt.sh builds), and
/// IPOPT's MUMPS.
pub const LINEAR_SOLVERS: [&str; 2] = ["faer", "mumps"];

/// `faer` where this build's IPOPT has the hook (measured about twice as fast as MUMPS
/// on both problems, docs/linear-solver.md), `mumps` otherwise (Debian's IPOPT).
pub const DEFAULT_LINEAR_SOLVER: &str = if crate::kkt_ffi::AVAILABLE { "faer" } else { "mumps" };

/// Settings of a [`crate::Solver`]. `Default` is the SPEC's, with the linear solver
/// [`DEFAULT_LINEAR_SOLVER`] (the SPEC names MUMPS; both give IPOPT's iterates).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverOptions {
    /// IPOPT `tol` (1e-8).
    pub tol: f64,
    /// IPOPT `max_iter` (3000).
    pub max_iter: u32,
    /// IPOPT `linear_solver`: [`DEFAULT_LINEAR_SOLVER`], or one of [`LINEAR_SOLVERS`].
    pub linear_solver: String,
    /// Static regularization of the constraint rows in `faer`'s factorizations (`None`:
    /// the problem's [`Ocp::kkt_static_regularization`](toast_planner::Ocp::kkt_static_regularization)).
    /// Ignored by MUMPS.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kkt_static_regularization: Option<f64>,
    /// IPOPT `print_level` (0: silent; 5 is IPOPT's usual iteration log, on stdout).
    pub print_level: u8,
    /// `mu_init` of cold solves (`None`: IPOPT's default, 0.1).
    pub cold_mu_init: Option<f64>,
    /// Settings of warm-started solves.
    pub warm: WarmOptions,
    /// Wall-time budget of every solve, seconds (`None`: none). A solve that runs out
    /// ends as `Maximum_WallTime_Exceeded` with its last iterate
    /// ([`crate::Solver::set_time_budget`]). Not written when `None`, so the settings of
    /// solves without a budget stay as they were.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_wall_time_s: Option<f64>,
    /// Further IPOPT options as `(name, value)`, applied last. A value that parses as an
    /// integer is set as an Integer option, one that parses as a number as a Number
    /// option (write `1.0`, not `1`, for a Number), anything else as a String option.
    pub extra: Vec<(String, String)>,
    /// Keep IPOPT's structures between the solves of one solver (its spaces and bound
    /// classification, the linear solver's structure: IPOPT's `warm_start_same_structure`,
    /// which this setting manages) wherever the bounds have the same pattern; the answers
    /// are a new set-up's, bit for bit (solver/tests/reuse.rs). `false`: IPOPT sets
    /// itself up again for every solve. Not written when `true`.
    #[serde(skip_serializing_if = "is_true")]
    pub keep_structure: bool,
    /// Solve the elastic problem: the rows of the blocks the problem's mission lets a
    /// real-time solve soften ([`Mission::soft_blocks`](toast_planner::Mission::soft_blocks))
    /// get slacks with their exact L1 penalty, so an instance without a feasible plan
    /// ends at the plan of least weighted violation ([`crate::Solution::slack`]) instead of
    /// a proof of infeasibility. The serving solver's default; offline solves stay hard.
    /// Not written when `false`.
    #[serde(skip_serializing_if = "is_false")]
    pub elastic: bool,
}

fn is_false(b: &bool) -> bool {
    !*b
}

fn is_true(b: &bool) -> bool {
    *b
}

impl Default for SolverOptions {
    fn default() -> Self {
        Self {
            tol: 1e-8,
            max_iter: 3000,
            linear_solver: DEFAULT_LINEAR_SOLVER.into(),
            kkt_static_regularization: None,
            print_level: 0,
            cold_mu_init: None,
            warm: WarmOptions::default(),
            max_wall_time_s: None,
            extra: Vec::new(),
            keep_structure: true,
            elastic: false,
        }
    }
}

/// IPOPT's warm-start options (`warm_start_init_point yes` plus these).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WarmOptions {
    /// `mu_init` (1e-6: start near the end of the barrier path).
    pub mu_init: f64,
    /// `warm_start_bound_push` (1e-9).
    pub bound_push: f64,
    /// `warm_start_bound_frac` (1e-9).
    pub bound_frac: f64,
    /// `warm_start_slack_bound_push` (1e-9).
    pub slack_bound_push: f64,
    /// `warm_start_slack_bound_frac` (1e-9).
    pub slack_bound_frac: f64,
    /// `warm_start_mult_bound_push` (1e-9).
    pub mult_bound_push: f64,
}

impl Default for WarmOptions {
    fn default() -> Self {
        Self {
            mu_init: 1e-6,
            bound_push: 1e-9,
            bound_frac: 1e-9,
            slack_bound_push: 1e-9,
            slack_bound_frac: 1e-9,
            mult_bound_push: 1e-9,
        }
    }
}

/// A setting out of its range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OptionsError {
    /// A numeric setting out of its range.
    #[error("solver option `{name}` = {value} is out of range ({range})")]
    OutOfRange {
        /// IPOPT's option name.
        name: &'static str,
        /// The value.
        value: f64,
        /// The allowed range.
        range: &'static str,
    },
    /// A linear solver this build does not have.
    #[error("linear solver `{name}` is not available in this build ({available})")]
    LinearSolver {
        /// The name asked for.
        name: String,
        /// What there is.
        available: String,
    },
    /// IPOPT refused an option.
    #[error("IPOPT rejected option `{name}` = {value}")]
    Rejected {
        /// IPOPT's option name.
        name: String,
        /// The value, as text.
        value: String,
    },
}

impl SolverOptions {
    /// Checks every setting against IPOPT's ranges.
    pub fn validate(&self) -> Result<(), OptionsError> {
        let positive = |name, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(OptionsError::OutOfRange { name, value, range: "finite, > 0" })
            }
        };
        let fraction = |name, value: f64| {
            if value > 0.0 && value <= 0.5 {
                Ok(())
            } else {
                Err(OptionsError::OutOfRange { name, value, range: "0 < x <= 0.5" })
            }
        };
        let available: Vec<&str> =
            LINEAR_SOLVERS.into_iter().filter(|&s| s != "faer" || crate::kkt_ffi::AVAILABLE).collect();
        if !available.contains(&self.linear_solver.as_str()) {
            return Err(OptionsError::LinearSolver {
                name: self.linear_solver.clone(),
                available: available.join(", "),
            });
        }
        positive("tol", self.tol)?;
        if let Some(r) = self.kkt_static_regularization
            && !(r.is_finite() && (1e-16..=1e-4).contains(&r))
        {
            return Err(OptionsError::OutOfRange {
                name: "kkt_static_regularization",
                value: r,
                range: "1e-16 ..= 1e-4",
            });
        }
        if let Some(t) = self.max_wall_time_s {
            positive("max_wall_time_s", t)?;
        }
        if let Some(mu) = self.cold_mu_init {
            positive("mu_init", mu)?;
        }
        if self.print_level > 12 {
            return Err(OptionsError::OutOfRange {
                name: "print_level",
                value: self.print_level.into(),
                range: "0..=12",
            });
        }
        let w = &self.warm;
        positive("mu_init", w.mu_init)?;
        positive("warm_start_bound_push", w.bound_push)?;
        fraction("warm_start_bound_frac", w.bound_frac)?;
        positive("warm_start_slack_bound_push", w.slack_bound_push)?;
        fraction("warm_start_slack_bound_frac", w.slack_bound_frac)?;
        positive("warm_start_mult_bound_push", w.mult_bound_push)
    }
}
