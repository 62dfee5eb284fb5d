//! The subcommands, and what they share: errors, problem selection, IPOPT options.

pub mod bench;
pub mod dataset;
pub mod sample;
pub mod serve;
pub mod solve;

use toast_planner::ProblemKind;
use toast_solver::{SolverOptions, WarmOptions};

pub use toast_shared::exit::{Failure, Outcome};

/// Parses a problem name for clap.
pub fn parse_problem(s: &str) -> Result<ProblemKind, String> {
    s.parse().map_err(|e: toast_planner::UnknownProblem| e.to_string())
}

/// IPOPT settings shared by the commands that solve.
#[derive(Debug, Clone, clap::Args)]
pub struct IpoptArgs {
    /// IPOPT convergence tolerance `tol`.
    #[arg(long, default_value = "1e-8")]
    pub tol: f64,
    /// IPOPT iteration limit `max_iter`.
    #[arg(long, default_value_t = 3000)]
    pub max_iter: u32,
    /// Initial barrier parameter `mu_init` of warm-started solves (the SPEC's 1e-6 when
    /// absent). `solve` without --warm applies it to its cold solve.
    #[arg(long)]
    pub mu_init: Option<f64>,
    /// Initial barrier parameter of cold solves (IPOPT's default 0.1 when absent).
    #[arg(long)]
    pub cold_mu_init: Option<f64>,
    /// Linear solver of IPOPT's KKT systems: faer (toast-rt's sparse LDL^T in Rust, the
    /// default where this build has it) or mumps (IPOPT's MUMPS 5.7).
    #[arg(long, value_name = "NAME", default_value = toast_solver::DEFAULT_LINEAR_SOLVER,
          value_parser = clap::builder::PossibleValuesParser::new(toast_solver::LINEAR_SOLVERS))]
    pub linear_solver: String,
    /// IPOPT print level: 0 is silent, 5 prints IPOPT's iteration log (to stdout).
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u8).range(0..=12))]
    pub print_level: u8,
    /// Wall-time budget of each solve, ms (default: none). A solve that runs out returns
    /// its last iterate as `Maximum_WallTime_Exceeded` (checked once per IPOPT
    /// iteration). In `serve` it replaces the budget taken from each cycle's deadline.
    #[arg(long, value_name = "MS")]
    pub max_solve_ms: Option<f64>,
    /// Any other IPOPT option, as NAME=VALUE (repeatable), e.g. --ipopt mumps_pivot_order=5.
    /// Write Number options with a decimal point (1.0, 1e-6).
    #[arg(long = "ipopt", value_name = "NAME=VALUE", value_parser = parse_option)]
    pub extra: Vec<(String, String)>,
}

fn parse_option(s: &str) -> Result<(String, String), String> {
    match s.split_once('=') {
        Some((k, v)) if !k.trim().is_empty() && !v.trim().is_empty() => Ok((k.trim().into(), v.trim().into())),
        _ => Err(format!("`{s}` is not NAME=VALUE")),
    }
}

impl IpoptArgs {
    /// The solver settings these flags describe.
    pub fn options(&self) -> SolverOptions {
        let defaults = WarmOptions::default();
        SolverOptions {
            tol: self.tol,
            max_iter: self.max_iter,
            linear_solver: self.linear_solver.clone(),
            kkt_static_regularization: None,
            print_level: self.print_level,
            cold_mu_init: self.cold_mu_init,
            warm: WarmOptions { mu_init: self.mu_init.unwrap_or(defaults.mu_init), ..defaults },
            max_wall_time_s: self.max_solve_ms.map(|ms| ms / 1e3),
            extra: self.extra.clone(),
        }
    }
}
