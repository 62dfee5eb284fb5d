//! `toast-solver bench`: iterations and IPOPT time over sampled instances.

use super::{Failure, IpoptArgs, Outcome};
use crate::stats::Summary;
use crate::{Solution, Solver, WarmStart};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::collections::BTreeMap;
use toast_planner::{Problem, ProblemSettings, ProblemTask, Registry, Sampler};
use toast_shared::cli::SetArgs;

/// Appends a formatted line to a `String` (which cannot fail).
macro_rules! say {
    ($out:expr, $($arg:tt)*) => {{
        $out.push_str(&format!($($arg)*));
        $out.push('\n');
    }};
}

/// Solve sampled instances cold (the SPEC's cold start) and report success rate and the
/// median / mean / p90 / p99 of IPOPT iterations and time.
///
/// One solver thread: the numbers are single-core IPOPT times. With
/// --warm-from-optimum each solved instance is solved again, warm-started from its own
/// optimum, which bounds what any warm start can gain. With --breakdown, where the time
/// of a mean solve went: function evaluations, and with `--linear-solver faer` the KKT
/// analysis, factorizations and solves (MUMPS's work is not visible from here: it is in
/// IPOPT's part; `--ipopt print_timing_statistics=yes` on `solve` splits it).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Problem (`toast-solver problems` lists them).
    #[arg(long)]
    problem: String,
    /// Number of sampled instances.
    #[arg(long, default_value_t = 40)]
    count: u64,
    /// Seed of the sampling (instance i is a pure function of seed and i).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Also solve each solved instance warm-started from its own optimum.
    #[arg(long)]
    warm_from_optimum: bool,
    /// Print the report as JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Also report where the time of a mean solve went (evaluations, KKT analysis,
    /// factorizations, solves, the rest of IPOPT).
    #[arg(long)]
    breakdown: bool,
    #[command(flatten)]
    set: SetArgs,
    #[command(flatten)]
    ipopt: IpoptArgs,
}

/// Statistics of one kind of start.
#[derive(Debug, Serialize)]
struct StartReport {
    solves: usize,
    solved: usize,
    success_rate: f64,
    statuses: BTreeMap<&'static str, usize>,
    /// Over every solve.
    iterations: Option<Summary>,
    time_s: Option<Summary>,
    /// Over the solves that converged.
    solved_iterations: Option<Summary>,
    solved_time_s: Option<Summary>,
    /// Means per solve, over every solve.
    breakdown: Option<Breakdown>,
}

/// Where the time of a mean solve went, ms (counts per solve).
#[derive(Debug, Serialize)]
struct Breakdown {
    total_ms: f64,
    /// Before IPOPT's first iterate (overlaps the others).
    setup_ms: f64,
    evaluations_ms: f64,
    analyses: f64,
    analysis_ms: f64,
    factorizations: f64,
    factorization_ms: f64,
    regularized_pivots: f64,
    solves: f64,
    /// Iterative refinement steps inside the solves.
    refinements: f64,
    solve_ms: f64,
    /// IPOPT's own work (and MUMPS's, with MUMPS).
    rest_ms: f64,
}

impl Breakdown {
    fn of(solves: &[(f64, crate::SolveWork)]) -> Option<Self> {
        if solves.is_empty() {
            return None;
        }
        let n = solves.len() as f64;
        let mean = |f: &dyn Fn(&(f64, crate::SolveWork)) -> f64| solves.iter().map(f).sum::<f64>() / n;
        let ms = |ns: u64| ns as f64 * 1e-6;
        let total_ms = mean(&|s| s.0 * 1e3);
        let evaluations_ms = mean(&|s| s.1.evaluations.as_secs_f64() * 1e3);
        let analysis_ms = mean(&|s| ms(s.1.kkt.analysis_ns));
        let factorization_ms = mean(&|s| ms(s.1.kkt.factor_ns));
        let solve_ms = mean(&|s| ms(s.1.kkt.solve_ns));
        Some(Self {
            total_ms,
            setup_ms: mean(&|s| s.1.setup.as_secs_f64() * 1e3),
            evaluations_ms,
            analyses: mean(&|s| s.1.kkt.analyses as f64),
            analysis_ms,
            factorizations: mean(&|s| s.1.kkt.factorizations as f64),
            factorization_ms,
            regularized_pivots: mean(&|s| s.1.kkt.regularized_pivots as f64),
            solves: mean(&|s| s.1.kkt.solves as f64),
            refinements: mean(&|s| s.1.kkt.refinements as f64),
            solve_ms,
            rest_ms: total_ms - evaluations_ms - analysis_ms - factorization_ms - solve_ms,
        })
    }
}

#[derive(Debug, Default)]
struct Records {
    statuses: BTreeMap<&'static str, usize>,
    all: Vec<(f64, f64)>,
    solved: Vec<(f64, f64)>,
    work: Vec<(f64, crate::SolveWork)>,
}

impl Records {
    fn push(&mut self, s: &Solution) {
        *self.statuses.entry(s.status.name()).or_default() += 1;
        let r = (s.iterations as f64, s.solve_time.as_secs_f64());
        self.all.push(r);
        self.work.push((r.1, s.work));
        if s.status.is_success() {
            self.solved.push(r);
        }
    }

    fn report(&self) -> StartReport {
        let col =
            |v: &[(f64, f64)], k: usize| -> Vec<f64> { v.iter().map(|r| if k == 0 { r.0 } else { r.1 }).collect() };
        StartReport {
            solves: self.all.len(),
            solved: self.solved.len(),
            success_rate: if self.all.is_empty() { 0.0 } else { self.solved.len() as f64 / self.all.len() as f64 },
            statuses: self.statuses.clone(),
            iterations: Summary::of(&col(&self.all, 0)),
            time_s: Summary::of(&col(&self.all, 1)),
            solved_iterations: Summary::of(&col(&self.solved, 0)),
            solved_time_s: Summary::of(&col(&self.solved, 1)),
            breakdown: Breakdown::of(&self.work),
        }
    }
}

#[derive(Debug, Serialize)]
struct Report {
    problem: &'static str,
    count: u64,
    seed: u64,
    solver_threads: usize,
    cores_available: usize,
    options: crate::SolverOptions,
    cold: StartReport,
    warm_from_optimum: Option<StartReport>,
}

struct Bench<'a>(&'a Args);

impl ProblemTask for Bench<'_> {
    type Output = Outcome;

    fn run<P: Problem>(self, problem: P, _: &ProblemSettings) -> Outcome {
        let args = self.0;
        let options = args.ipopt.options();
        let mut solver = Solver::new(problem.clone(), options.clone()).map_err(super::solver_failure)?;
        let bar = ProgressBar::new(args.count).with_style(
            ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} solved {msg} {elapsed} (eta {eta})")
                .map_err(Failure::internal)?
                .progress_chars("=> "),
        );
        bar.set_prefix(format!("bench {}", problem.name()));
        let (mut cold, mut warm) = (Records::default(), Records::default());
        let mut optimum = Vec::new();
        for i in 0..args.count {
            let theta = problem.sample_theta(&mut Sampler::for_sample(args.seed, i));
            let s = solver.solve_cold(&theta).map_err(Failure::internal)?;
            cold.push(s);
            if args.warm_from_optimum && s.status.is_success() {
                optimum.clear();
                optimum.push(s.clone());
                let w = solver.solve_warm(&theta, WarmStart::from_solution(&optimum[0])).map_err(Failure::internal)?;
                warm.push(w);
            }
            bar.set_message(format!("{}/{}", cold.solved.len(), cold.all.len()));
            bar.inc(1);
        }
        bar.finish_and_clear();
        let report = Report {
            problem: problem.name(),
            count: args.count,
            seed: args.seed,
            solver_threads: 1,
            cores_available: std::thread::available_parallelism().map_or(1, |n| n.get()),
            options,
            cold: cold.report(),
            warm_from_optimum: args.warm_from_optimum.then(|| warm.report()),
        };
        if args.json {
            toast_shared::outln!("{}", serde_json::to_string_pretty(&report).map_err(Failure::internal)?)
        } else {
            let extra = if args.breakdown { breakdown(&report) } else { String::new() };
            toast_shared::out!("{}{extra}", table(&report))
        }
    }
}

/// The table of `r`.
fn table(r: &Report) -> String {
    let mut out = String::new();
    say!(
        out,
        "toast-solver bench: {}, {} sampled instances (seed {}), IPOPT + {} on {} solver thread ({} cores available)",
        r.problem,
        r.count,
        r.seed,
        r.options.linear_solver,
        r.solver_threads,
        r.cores_available
    );
    say!(out, "{:<22} {:>9} | {:>28} | {:>36}", "", "", "IPOPT iterations", "IPOPT wall time, ms");
    say!(
        out,
        "{:<22} {:>9} | {:>6} {:>7} {:>6} {:>6} | {:>8} {:>8} {:>8} {:>8}",
        "start",
        "success",
        "median",
        "mean",
        "p90",
        "p99",
        "median",
        "mean",
        "p90",
        "p99"
    );
    let row = |out: &mut String, name: &str, s: &StartReport, it: &Option<Summary>, t: &Option<Summary>| {
        let success = format!("{}/{}", s.solved, s.solves);
        match (it, t) {
            (Some(i), Some(t)) => say!(
                out,
                "{:<22} {:>9} | {:>6.1} {:>7.2} {:>6.1} {:>6.1} | {:>8.2} {:>8.2} {:>8.2} {:>8.2}",
                name,
                success,
                i.median,
                i.mean,
                i.p90,
                i.p99,
                t.median * 1e3,
                t.mean * 1e3,
                t.p90 * 1e3,
                t.p99 * 1e3
            ),
            _ => say!(out, "{name:<22} {success:>9} | (no solves)"),
        }
    };
    row(&mut out, "cold, all", &r.cold, &r.cold.iterations, &r.cold.time_s);
    row(&mut out, "cold, solved", &r.cold, &r.cold.solved_iterations, &r.cold.solved_time_s);
    if let Some(w) = &r.warm_from_optimum {
        row(&mut out, "warm from optimum", w, &w.iterations, &w.time_s);
    }
    let statuses: Vec<String> = r.cold.statuses.iter().map(|(k, v)| format!("{k} {v}")).collect();
    say!(out, "cold statuses: {}", statuses.join(", "));
    say!(out, "percentiles: {}", toast_shared::stats::PERCENTILE_METHOD);
    out
}

/// Where `r`'s mean solve time went.
fn breakdown(r: &Report) -> String {
    let mut out = String::new();
    say!(out, "\nwhere a mean solve's time went, ms; n: count per solve");
    say!(
        out,
        "{:<18} {:>7} {:>7} {:>6} | {:>4} {:>6} | {:>5} {:>7} | {:>5} {:>6} {:>7} | {:>7}",
        "start",
        "total",
        "set-up",
        "evals",
        "n",
        "anal.",
        "n",
        "factor",
        "n",
        "refine",
        "solve",
        "rest"
    );
    let row = |out: &mut String, name: &str, b: &Option<Breakdown>| {
        if let Some(b) = b {
            say!(
                out,
                "{:<18} {:>7.3} {:>7.3} {:>6.3} | {:>4.2} {:>6.3} | {:>5.1} {:>7.3} | {:>5.1} {:>6.1} {:>7.3} | {:>7.3}",
                name,
                b.total_ms,
                b.setup_ms,
                b.evaluations_ms,
                b.analyses,
                b.analysis_ms,
                b.factorizations,
                b.factorization_ms,
                b.solves,
                b.refinements,
                b.solve_ms,
                b.rest_ms
            );
        }
    };
    row(&mut out, "cold", &r.cold.breakdown);
    if let Some(w) = &r.warm_from_optimum {
        row(&mut out, "warm from optimum", &w.breakdown);
    }
    say!(out, "(set-up: from the call to IPOPT's first iterate, its starting evaluations and KKT work included)");
    if r.options.linear_solver != "faer" {
        say!(out, "(the KKT columns count the faer solver only: MUMPS's work is in `rest`)");
    }
    out
}

/// Runs the command.
pub fn run<R: Registry>(args: Args) -> Outcome {
    args.ipopt.options().validate().map_err(Failure::input)?;
    let given = super::given(&args.set)?;
    R::run(&args.problem, &given, Bench(&args)).map_err(super::problem_failure)?
}
