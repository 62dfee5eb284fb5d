//! The checklist of a new problem (docs/your-problem.md), run: its sizes and what its
//! functions return, convergence from its cold start, a warm start from the optimum,
//! the agreement of IPOPT's two linear solvers, and its exact derivatives
//! ([`toast_planner::check::derivatives`]). `toast-lab check --problem NAME`.

use toast_planner::{Nlp, Ocp, Problem, Sampler, SolveStatus};
use toast_shared::stats::{quantile, sorted};
use toast_solver::{Solver, SolverOptions, WarmStart};

/// What the checks ask.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckOptions {
    /// Instances sampled (sample `i` of `seed`, as `toast-solver bench` draws them).
    pub count: u64,
    /// Their sampling seed.
    pub seed: u64,
    /// The share of the instances that must converge from the cold start.
    pub min_cold_success: f64,
    /// The most IPOPT iterations a solve warm-started from its own optimum may take.
    pub max_warm_iterations: usize,
    /// The IPOPT settings of every solve (the linear solver: the one checked against
    /// MUMPS).
    pub solver: SolverOptions,
}

impl Default for CheckOptions {
    fn default() -> Self {
        Self { count: 40, seed: 0, min_cold_success: 0.5, max_warm_iterations: 2, solver: SolverOptions::default() }
    }
}

/// How a check ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// It holds.
    Pass,
    /// It does not: the detail says what is wrong.
    Fail,
    /// It could not run (an earlier check failed, or this build cannot run it).
    Skip,
}

impl Verdict {
    /// `PASS`, `FAIL`, `SKIP`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Pass => "PASS",
            Self::Fail => "FAIL",
            Self::Skip => "SKIP",
        }
    }
}

/// One check of the list.
#[derive(Debug, Clone, PartialEq)]
pub struct Item {
    /// `sizes`, `cold`, `warm`, `mumps`, `derivatives`.
    pub name: &'static str,
    /// How it ended.
    pub verdict: Verdict,
    /// What was seen, on one line.
    pub detail: String,
}

impl std::fmt::Display for Item {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} {:<11} {}", self.verdict.name(), self.name, self.detail)
    }
}

/// The checks' names, in the order they run.
pub const CHECKS: [&str; 5] = ["sizes", "cold", "warm", "mumps", "derivatives"];

/// Runs the checklist on `problem`, handing each check to `done` as it ends (the same
/// items are returned, in [`CHECKS`] order). A check that cannot run because an earlier
/// one failed is skipped; nothing here is an error of the command: every finding is an
/// item.
pub fn check<P: Problem>(problem: P, options: &CheckOptions, mut done: impl FnMut(&Item)) -> Vec<Item> {
    let mut items = Vec::new();
    let mut push = |item: Item, items: &mut Vec<Item>| {
        done(&item);
        items.push(item);
    };
    let sizes = sizes(&problem, options);
    let transcribed = sizes.verdict == Verdict::Pass;
    push(sizes, &mut items);
    let thetas: Vec<Vec<f64>> =
        (0..options.count).map(|i| problem.sample_theta(&mut Sampler::for_sample(options.seed, i))).collect();
    let cold = if transcribed { Some(solve_all(&problem, &options.solver, &thetas)) } else { None };
    let (cold_item, optima) = match &cold {
        None => (skip("cold", "the sizes check failed"), Vec::new()),
        Some(Err(e)) => (fail("cold", format!("IPOPT could not be set up: {e}")), Vec::new()),
        Some(Ok((outcomes, optima))) => (cold_verdict(outcomes, options), optima.clone()),
    };
    push(cold_item, &mut items);
    push(warm(&problem, options, &thetas, &optima), &mut items);
    push(mumps(&problem, options, &thetas, &cold), &mut items);
    let derivatives = if transcribed {
        match toast_planner::check::derivatives(problem) {
            Ok(report) => pass("derivatives", report.to_string()),
            Err(e) => fail("derivatives", e.to_string()),
        }
    } else {
        skip("derivatives", "the sizes check failed")
    };
    push(derivatives, &mut items);
    items
}

fn item(name: &'static str, verdict: Verdict, detail: impl Into<String>) -> Item {
    Item { name, verdict, detail: detail.into() }
}

fn pass(name: &'static str, detail: impl Into<String>) -> Item {
    item(name, Verdict::Pass, detail)
}

fn fail(name: &'static str, detail: impl Into<String>) -> Item {
    item(name, Verdict::Fail, detail)
}

fn skip(name: &'static str, detail: impl Into<String>) -> Item {
    item(name, Verdict::Skip, detail)
}

/// The problem transcribes; its names fit its layout; every sample is a finite theta of
/// the right length whose initial state has `nx` numbers and whose cold start is finite;
/// every bound pair is ordered.
fn sizes<P: Ocp + Clone>(problem: &P, options: &CheckOptions) -> Item {
    let mut nlp = match Nlp::new(problem.clone()) {
        Ok(nlp) => nlp,
        Err(e) => return fail("sizes", format!("the problem does not transcribe: {e}")),
    };
    let l = nlp.layout();
    let line = format!(
        "{}: nx {}, nu {}, N {}; theta {}, w {}, g {}",
        problem.name(),
        l.nx,
        l.nu,
        l.nodes,
        nlp.n_theta(),
        nlp.n_w(),
        nlp.n_g()
    );
    let wrong = |why: String| fail("sizes", format!("{line}; {why}"));
    for (what, got, want) in
        [("state_names", problem.state_names().len(), l.nx), ("control_names", problem.control_names().len(), l.nu)]
    {
        if got != want {
            return wrong(format!("{what} has {got} names for {want} numbers"));
        }
    }
    let (lo, hi) = nlp.w_bounds();
    if let Some(j) = (0..lo.len()).find(|&j| !ordered(lo[j], hi[j])) {
        return wrong(format!("the bounds of w[{j}] are [{}, {}]", lo[j], hi[j]));
    }
    let (lo, hi) = nlp.g_bounds();
    if let Some(i) = (0..lo.len()).find(|&i| !ordered(lo[i], hi[i])) {
        return wrong(format!("the bounds of constraint row {i} are [{}, {}]", lo[i], hi[i]));
    }
    let mut w = vec![0.0; nlp.n_w()];
    let mut screened = 0;
    for i in 0..options.count {
        let theta = problem.sample_theta(&mut Sampler::for_sample(options.seed, i));
        if let Err(e) = nlp.set_theta(&theta) {
            return wrong(format!("sample {i} of seed {}: {e}", options.seed));
        }
        let z0 = problem.initial_state(&theta).len();
        if z0 != l.nx {
            return wrong(format!("initial_state of sample {i} has {z0} numbers for nx {}", l.nx));
        }
        nlp.cold_start(&mut w);
        if let Some(j) = w.iter().position(|x| !x.is_finite()) {
            return wrong(format!("the cold start of sample {i} has w[{j}] = {}", w[j]));
        }
        if nlp.infeasibility(&theta).is_some() {
            screened += 1;
        }
    }
    let screened = if screened > 0 {
        format!(" ({screened} of them infeasible by the problem's own screen)")
    } else {
        String::new()
    };
    pass(
        "sizes",
        format!("{line}; names, bounds, {} samples and their cold starts consistent{screened}", options.count),
    )
}

/// Whether `lo <= hi` (neither NaN).
fn ordered(lo: f64, hi: f64) -> bool {
    lo.partial_cmp(&hi).is_some_and(|o| o.is_le())
}

/// What one cold solve ended as.
#[derive(Debug, Clone, Copy)]
struct Outcome {
    status: Option<SolveStatus>,
    iterations: usize,
}

type Solved = (Vec<Outcome>, Vec<Option<toast_solver::Solution>>);

/// Every instance solved cold with `options`: the outcomes, and the solutions of those
/// that converged.
fn solve_all<P: Ocp + Clone>(problem: &P, options: &SolverOptions, thetas: &[Vec<f64>]) -> Result<Solved, String> {
    let mut solver = Solver::new(problem.clone(), options.clone()).map_err(|e| e.to_string())?;
    let (mut outcomes, mut optima) = (Vec::new(), Vec::new());
    for theta in thetas {
        match solver.solve_cold(theta) {
            Ok(s) => {
                outcomes.push(Outcome { status: Some(s.status), iterations: s.iterations });
                optima.push(s.status.is_success().then(|| s.clone()));
            }
            Err(_) => {
                outcomes.push(Outcome { status: None, iterations: 0 });
                optima.push(None);
            }
        }
    }
    Ok((outcomes, optima))
}

fn status_name(s: Option<SolveStatus>) -> &'static str {
    s.map_or("refused", SolveStatus::name)
}

/// `Infeasible_Problem_Detected 3, Maximum_Iterations_Exceeded 1`: the statuses that are
/// not success, by count.
fn failures(outcomes: &[Outcome]) -> String {
    let mut counts: Vec<(&str, usize)> = Vec::new();
    for o in outcomes.iter().filter(|o| !o.status.is_some_and(SolveStatus::is_success)) {
        let name = status_name(o.status);
        match counts.iter_mut().find(|(n, _)| *n == name) {
            Some(c) => c.1 += 1,
            None => counts.push((name, 1)),
        }
    }
    counts.iter().map(|(n, c)| format!("{n} {c}")).collect::<Vec<_>>().join(", ")
}

fn cold_verdict(outcomes: &[Outcome], options: &CheckOptions) -> Item {
    let solved: Vec<f64> = outcomes
        .iter()
        .filter(|o| o.status.is_some_and(SolveStatus::is_success))
        .map(|o| o.iterations as f64)
        .collect();
    let n = outcomes.len();
    let share = if n == 0 { 0.0 } else { solved.len() as f64 / n as f64 };
    let mut detail = format!("{}/{n} converged from the cold start ({})", solved.len(), options.solver.linear_solver);
    if !solved.is_empty() {
        let it = sorted(solved.clone());
        detail += &format!("; iterations median {}, max {}", quantile(&it, 0.5), quantile(&it, 1.0));
    }
    if solved.len() < n {
        detail += &format!("; the others: {}", failures(outcomes));
    }
    if share >= options.min_cold_success && n > 0 {
        pass("cold", detail)
    } else {
        let infeasible = outcomes.iter().filter(|o| o.status == Some(SolveStatus::InfeasibleProblemDetected)).count();
        let why = if 2 * infeasible > n - solved.len() {
            "most of the others proven infeasible: the sampler draws instances without a feasible point"
        } else {
            "check the cold start (a guess IPOPT can start from) and the sampler"
        };
        fail(
            "cold",
            format!("{detail}; fewer than {:.0}% (--min-cold-success): {why}", 100.0 * options.min_cold_success),
        )
    }
}

/// Each converged instance solved again, warm-started from its own optimum.
fn warm<P: Ocp + Clone>(
    problem: &P,
    options: &CheckOptions,
    thetas: &[Vec<f64>],
    optima: &[Option<toast_solver::Solution>],
) -> Item {
    if optima.iter().all(Option::is_none) {
        return skip("warm", "no instance converged from the cold start");
    }
    let mut solver = match Solver::new(problem.clone(), options.solver.clone()) {
        Ok(s) => s,
        Err(e) => return fail("warm", format!("IPOPT could not be set up: {e}")),
    };
    let (mut solves, mut worst, mut over) = (0, (0, 0), Vec::new());
    for (i, (theta, optimum)) in thetas.iter().zip(optima).enumerate() {
        let Some(optimum) = optimum else { continue };
        solves += 1;
        let (status, iterations) = match solver.solve_warm(theta, WarmStart::from_solution(optimum)) {
            Ok(s) => (Some(s.status), s.iterations),
            Err(_) => (None, 0),
        };
        if iterations >= worst.1 {
            worst = (i, iterations);
        }
        if !status.is_some_and(SolveStatus::is_success) || iterations > options.max_warm_iterations {
            over.push(format!("sample {i}: {} in {iterations}", status_name(status)));
        }
    }
    let most = options.max_warm_iterations;
    if over.is_empty() {
        pass(
            "warm",
            format!(
                "{solves}/{solves} converged again warm-started from their optimum, in at most {most} iterations (max {}, sample {})",
                worst.1, worst.0
            ),
        )
    } else {
        let shown: Vec<&str> = over.iter().take(3).map(String::as_str).collect();
        fail(
            "warm",
            format!(
                "{} of {solves} warm-started from their optimum did not converge in at most {most} iterations ({}{}): \
                 an optimum IPOPT leaves is no KKT point of the NLP it is given, so the derivatives (see the \
                 derivatives check) or the rows differ between the solves",
                over.len(),
                shown.join(", "),
                if over.len() > shown.len() { ", ..." } else { "" }
            ),
        )
    }
}

/// The cold solves again with MUMPS: the same outcome, instance by instance.
fn mumps<P: Ocp + Clone>(
    problem: &P,
    options: &CheckOptions,
    thetas: &[Vec<f64>],
    cold: &Option<Result<Solved, String>>,
) -> Item {
    let Some(Ok((first, _))) = cold else { return skip("mumps", "the cold solves did not run") };
    let used = &options.solver.linear_solver;
    if used == "mumps" {
        return skip("mumps", "the cold solves were MUMPS's already (--linear-solver mumps, or no faer in this build)");
    }
    let with = SolverOptions { linear_solver: "mumps".into(), ..options.solver.clone() };
    let second = match solve_all(problem, &with, thetas) {
        Ok((outcomes, _)) => outcomes,
        Err(e) => return fail("mumps", format!("IPOPT with MUMPS could not be set up: {e}")),
    };
    let converged = |o: &Outcome| o.status.is_some_and(SolveStatus::is_success);
    let differ: Vec<String> = first
        .iter()
        .zip(&second)
        .enumerate()
        .filter(|(_, (a, b))| converged(a) != converged(b))
        .map(|(i, (a, b))| format!("sample {i}: {used} {}, mumps {}", status_name(a.status), status_name(b.status)))
        .collect();
    let mean = |v: &[Outcome]| {
        let it: Vec<f64> = v.iter().filter(|o| converged(o)).map(|o| o.iterations as f64).collect();
        if it.is_empty() { f64::NAN } else { it.iter().sum::<f64>() / it.len() as f64 }
    };
    let n = first.len();
    let iterations = format!("mean iterations of the converged: {used} {:.1}, mumps {:.1}", mean(first), mean(&second));
    if differ.is_empty() {
        pass("mumps", format!("{n}/{n} converged or failed alike with MUMPS; {iterations}"))
    } else {
        let shown: Vec<&str> = differ.iter().take(3).map(String::as_str).collect();
        fail(
            "mumps",
            format!(
                "{} of {n} ended otherwise with MUMPS ({}{}); {iterations}: measure Ocp::kkt_static_regularization \
                 against MUMPS (docs/linear-solver.md)",
                differ.len(),
                shown.join(", "),
                if differ.len() > shown.len() { ", ..." } else { "" }
            ),
        )
    }
}
