//! The `toast-solver` command line, for any registry of problems: the binary of this
//! crate serves [`toast_planner::Builtin`]; a user's crate calls [`main`] with its own
//! list (docs/your-problem.md).

pub mod bench;
pub mod dataset;
mod problems;
pub mod sample;
pub mod serve;
pub mod solve;

use crate::{SolverError, SolverOptions, WarmOptions};
use clap::{Parser, Subcommand};
use std::process::ExitCode;
use toast_planner::{Problem, ProblemError, ProblemSettings, ProblemTask, Registry};
use toast_shared::cli::SetArgs;

pub use toast_shared::exit::{Failure, Outcome};

/// IPOPT on trajectory optimization problems (SPEC.md; `toast-solver problems` lists
/// those this binary serves).
///
/// Instances and solutions are the JSON files of SPEC.md section 5: an instance is
/// {"problem": NAME, "theta": [...]} with the problem's settings beside them, a
/// solution holds status, cost, iterations, solve_time_s, w, lambda and nu. IPOPT runs
/// on one thread and prints nothing unless --print-level asks.
#[derive(Parser)]
#[command(
    name = "toast-solver",
    version,
    max_term_width = 100,
    after_help = "Example:\n  toast-solver sample --problem rover --seed 1 --count 10 --out inst/\n  toast-solver solve --instance inst/rover-s1-00000.json --out sol.json"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    Problems(problems::Args),
    Sample(sample::Args),
    Solve(solve::Args),
    Bench(bench::Args),
    Dataset(dataset::Args),
    Serve(serve::Args),
    #[command(hide = true)]
    DatasetWorker(dataset::WorkerArgs),
}

/// `toast-solver` for the problems of registry `R`: parses the command line, runs the
/// command, and exits as every toast-rt binary does (0, 2 for bad input with a one-line
/// message, 1 otherwise).
pub fn main<R: Registry>() -> ExitCode {
    // Before the first solve: the resident memory is then its first solves' high-water
    // mark for the life of the process, grown 4 kB at a time (toast_shared::allocator).
    // Neither can fail in a way that matters for the answers: memory, not results.
    let _ = toast_shared::allocator::keep_freed_pages();
    let _ = toast_shared::allocator::no_transparent_huge_pages();
    if let Err(e) = R::check() {
        return toast_shared::exit::finish(
            "toast-solver",
            Err(Failure::internal(format!("the problem registry: {e}"))),
        );
    }
    let result = match toast_shared::cli::parse_or_exit::<Cli>("toast-solver").command {
        Command::Problems(args) => problems::run::<R>(args),
        Command::Sample(args) => sample::run::<R>(args),
        Command::Solve(args) => solve::run::<R>(args),
        Command::Bench(args) => bench::run::<R>(args),
        Command::Dataset(args) => dataset::run::<R>(args),
        Command::Serve(args) => serve::run::<R>(args),
        Command::DatasetWorker(args) => dataset::run_worker_command::<R>(args),
    };
    toast_shared::exit::finish("toast-solver", result)
}

/// The settings `--set` gives.
pub fn given(set: &SetArgs) -> Result<ProblemSettings, Failure> {
    ProblemSettings::parse(&set.set).map_err(|e| Failure::input(format!("--set: {e}")))
}

/// A problem that cannot be had is bad input.
pub fn problem_failure(e: ProblemError) -> Failure {
    Failure::input(e)
}

/// A solver that cannot be built: bad input where the settings or the problem are (an
/// option IPOPT rejects, `--ipopt r_dist=1`), an internal error where IPOPT itself could
/// not be set up.
pub fn solver_failure(e: SolverError) -> Failure {
    match e {
        SolverError::Create(_) => Failure::internal(e),
        SolverError::Options(_) | SolverError::Build(_) | SolverError::Elastic(_) => Failure::input(e),
    }
}

/// Builds a solver of the problem with `options` and drops it: what a command that
/// solves elsewhere (the dataset's workers) checks before it starts them, so that an
/// option IPOPT rejects is refused as bad input, once.
pub struct CheckOptions<'a>(pub &'a SolverOptions);

impl ProblemTask for CheckOptions<'_> {
    type Output = Result<(), SolverError>;

    fn run<P: Problem>(self, problem: P, _: &ProblemSettings) -> Self::Output {
        crate::Solver::new(problem, self.0.clone()).map(|_| ())
    }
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
    #[arg(long, value_name = "NAME", default_value = crate::DEFAULT_LINEAR_SOLVER,
          value_parser = clap::builder::PossibleValuesParser::new(crate::LINEAR_SOLVERS))]
    pub linear_solver: String,
    /// IPOPT print level: 0 is silent, 5 prints IPOPT's iteration log (to stdout).
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u8).range(0..=12))]
    pub print_level: u8,
    /// Wall-time budget of each solve, ms (default: none). A solve that runs out returns
    /// as `Maximum_WallTime_Exceeded` (checked once per IPOPT iteration) its best feasible
    /// iterate (within the problem's iterate tolerance, of least objective), else its
    /// last iterate. In `serve` it replaces the budget taken from each cycle's deadline.
    #[arg(long, value_name = "MS", value_parser = toast_shared::cli::parse_positive_ms)]
    pub max_solve_ms: Option<f64>,
    /// Any other IPOPT option, as NAME=VALUE (repeatable), e.g. --ipopt mumps_pivot_order=5.
    /// Write Number options with a decimal point (1.0, 1e-6).
    #[arg(long = "ipopt", value_name = "NAME=VALUE", value_parser = parse_option)]
    pub extra: Vec<(String, String)>,
    /// Set IPOPT up afresh for every solve instead of keeping its structures between
    /// the solves of one problem where that gives the same answers (the default); for
    /// measuring what the kept structure saves.
    #[arg(long)]
    pub fresh_setup: bool,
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
            keep_structure: !self.fresh_setup,
            elastic: false,
        }
    }
}
