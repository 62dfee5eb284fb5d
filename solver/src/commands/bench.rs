//! `toast-solver bench`: iterations and IPOPT time over sampled instances.

use super::{Failure, IpoptArgs, Outcome, parse_problem};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::collections::BTreeMap;
use toast_planner::{Ocp, ProblemKind, ProblemTask, Sampler};
use toast_solver::stats::Summary;
use toast_solver::{Solution, Solver, WarmStart};

/// Solve sampled instances cold (the SPEC's cold start) and report success rate and the
/// median / mean / p90 / p99 of IPOPT iterations and time.
///
/// One solver thread: the numbers are single-core IPOPT times. With
/// --warm-from-optimum each solved instance is solved again, warm-started from its own
/// optimum, which bounds what any warm start can gain.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Problem: rover or pdg.
    #[arg(long, value_parser = parse_problem)]
    problem: ProblemKind,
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
    /// Rover obstacle clearance radius r_dist, m (SPEC default 0.075).
    #[arg(long)]
    r_dist: Option<f64>,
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
}

#[derive(Debug, Default)]
struct Records {
    statuses: BTreeMap<&'static str, usize>,
    all: Vec<(f64, f64)>,
    solved: Vec<(f64, f64)>,
}

impl Records {
    fn push(&mut self, s: &Solution) {
        *self.statuses.entry(s.status.name()).or_default() += 1;
        let r = (s.iterations as f64, s.solve_time.as_secs_f64());
        self.all.push(r);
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
    options: toast_solver::SolverOptions,
    cold: StartReport,
    warm_from_optimum: Option<StartReport>,
}

struct Bench<'a>(&'a Args);

impl ProblemTask for Bench<'_> {
    type Output = Outcome;

    fn run<P: Ocp + Clone + 'static>(self, problem: P) -> Outcome {
        let args = self.0;
        let options = args.ipopt.options();
        let mut solver = Solver::new(problem.clone(), options.clone()).map_err(Failure::internal)?;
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
            println!("{}", serde_json::to_string_pretty(&report).map_err(Failure::internal)?);
        } else {
            print_table(&report);
        }
        Ok(())
    }
}

fn print_table(r: &Report) {
    println!(
        "toast-solver bench: {}, {} sampled instances (seed {}), IPOPT + MUMPS on {} solver thread ({} cores available)",
        r.problem, r.count, r.seed, r.solver_threads, r.cores_available
    );
    println!("{:<22} {:>9} | {:>28} | {:>36}", "", "", "IPOPT iterations", "IPOPT wall time, ms");
    println!(
        "{:<22} {:>9} | {:>6} {:>7} {:>6} {:>6} | {:>8} {:>8} {:>8} {:>8}",
        "start", "success", "median", "mean", "p90", "p99", "median", "mean", "p90", "p99"
    );
    let row = |name: &str, s: &StartReport, it: &Option<Summary>, t: &Option<Summary>| {
        let success = format!("{}/{}", s.solved, s.solves);
        match (it, t) {
            (Some(i), Some(t)) => println!(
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
            _ => println!("{name:<22} {success:>9} | (no solves)"),
        }
    };
    row("cold, all", &r.cold, &r.cold.iterations, &r.cold.time_s);
    row("cold, solved", &r.cold, &r.cold.solved_iterations, &r.cold.solved_time_s);
    if let Some(w) = &r.warm_from_optimum {
        row("warm from optimum", w, &w.iterations, &w.time_s);
    }
    let statuses: Vec<String> = r.cold.statuses.iter().map(|(k, v)| format!("{k} {v}")).collect();
    println!("cold statuses: {}", statuses.join(", "));
    println!("percentiles: {}", toast_shared::stats::PERCENTILE_METHOD);
}

/// Runs the command.
pub fn run(args: Args) -> Outcome {
    args.ipopt.options().validate().map_err(Failure::input)?;
    args.problem.run(args.r_dist, Bench(&args)).map_err(|e| Failure::input(format!("--r-dist: {e}")))?
}
