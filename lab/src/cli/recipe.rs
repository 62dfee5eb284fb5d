//! `toast-lab recipe`.

use super::{Failure, Outcome};
use crate::recipe::runner::{LabRunner, Setup};
use crate::recipe::state::{CONDITIONINGS, STATE_FILE, State};
use crate::recipe::{Budget, Request, search};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::marker::PhantomData;
use std::path::PathBuf;
use toast_planner::dataset::MAX_SAMPLES;
use toast_planner::{Problem, ProblemSettings, ProblemTask, Registry};
use toast_predictor::net::Arch;
use toast_shared::cli::SetArgs;
use toast_solver::SolverOptions;

/// Find the training settings of a problem by measurement and train its model: the
/// dataset, a search scored by IPOPT time on validation instances, the model, and a
/// report on fresh seeds, in one resumable command.
///
/// 1. A dataset of --samples instances of seed --seed, solved cold (as `toast-solver
///    dataset`), into OUT/data.
///
/// 2. Trials, in stages, each from the best-scored trial before it: the defaults of
///    `toast-predictor train` (lagrangian-mse, the Lagrangian term in spread units at
///    1e-6, 128x3, --epochs epochs); the losses mse, lagrangian-mse at 1e-4 and
///    primal-mse; networks of 256x3 and 256x4; up to --relabel relabel passes, each of
///    the last labels from the warm starts of the best model trained on them (as
///    `toast-lab relabel`), each trained on, until a pass replaces fewer than 1% of the
///    labels; three times the epochs. Each trained model is scored under six warm-start
///    conditionings (0, 1 or 3 repair steps, with and without the dual floor) by the %
///    less mean IPOPT time than the cold start on samples 0..--val-count of seed
///    --val-seed, solved cold and warm in this process (as `toast-lab heldout`). A
///    trial that would not fit the --budget (estimated from the trials before it,
///    keeping the report's time) is skipped and says so.
///
/// 3. The best score's trial and conditioning become OUT/model.json and
///    OUT/model.safetensors; the JSON's `recipe` records every trial with its scores,
///    the choice and why.
///
/// 4. The report: --report-seeds fresh seeds drawn at random after the choice (no
///    decision saw them), --report-count instances each, as `toast-lab heldout` (its
///    files in OUT/model.heldout/; the seeds recorded).
///
/// Everything is recorded in OUT/recipe.json as each step ends; a trial's training keeps a
/// checkpoint every epoch. Killed, the same command continues where it stopped; with a
/// larger --budget it also runs the trials the budget skipped. OUT/recipe.md tabulates
/// the trials. A directory of another request (other problem, samples, seeds, ...) is
/// refused. Training and solves share the cores this process may use: run nothing else
/// heavy beside it, as its scores are measured times.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The problem (`toast-solver problems` lists them).
    #[arg(long)]
    problem: String,
    #[command(flatten)]
    set: SetArgs,
    /// The recipe's directory (created; the run there is continued).
    #[arg(long)]
    out: PathBuf,
    /// Time the run may take, counted over its steps (those of earlier runs into OUT
    /// included): 2h, 90m, 1h30m, 45s or seconds.
    #[arg(long, default_value = "2h", value_parser = |s: &str| Budget::parse(s))]
    budget: Budget,
    /// Samples of the dataset (its training split trains every trial; 20 at least).
    #[arg(long, default_value_t = 4000, value_parser = clap::value_parser!(u64).range(20..=MAX_SAMPLES))]
    samples: u64,
    /// The dataset's sampling seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The validation instances' sampling seed (not the dataset's).
    #[arg(long, default_value_t = 1)]
    val_seed: u64,
    /// Validation instances each model is scored on.
    #[arg(long, default_value_t = 150, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    val_count: u64,
    /// The network: ff, lstm or transformer.
    #[arg(long, default_value = "ff", value_parser = |s: &str| s.parse::<Arch>())]
    arch: Arch,
    /// Epochs of the trials (the epochs stage tries three times as many; 1 to 100000).
    #[arg(long, default_value_t = toast_predictor::cli::train::DEFAULT_EPOCHS as u64, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    epochs: u64,
    /// Most relabel passes tried (0: none).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(0..=10))]
    relabel: u64,
    /// Fresh seeds of the report (1 to 100).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..=100))]
    report_seeds: u64,
    /// A seed of the report instead of fresh ones (repeatable).
    #[arg(long = "report-seed")]
    report_seed: Vec<u64>,
    /// Instances per seed of the report.
    #[arg(long, default_value_t = 150, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    report_count: u64,
    /// IPOPT's `max_iter` of every solve (dataset, validation, report).
    #[arg(long, default_value_t = 3000, value_parser = clap::value_parser!(u32).range(1..))]
    max_iter: u32,
    /// Linear solver of IPOPT's KKT systems (faer or mumps).
    #[arg(long, default_value = toast_solver::DEFAULT_LINEAR_SOLVER,
          value_parser = clap::builder::PossibleValuesParser::new(toast_solver::LINEAR_SOLVERS))]
    linear_solver: String,
    /// Dataset worker processes (default: the cores this process may use).
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
    jobs: Option<u16>,
    /// Training threads (default: the cores this process may use).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
    threads: Option<u64>,
}

struct Run<'a, R> {
    args: &'a Args,
    registry: PhantomData<R>,
}

impl<R: Registry> ProblemTask for Run<'_, R> {
    type Output = Outcome;

    fn run<P: Problem>(self, problem: P, settings: &ProblemSettings) -> Outcome {
        let a = self.args;
        let report_seeds = if a.report_seed.is_empty() { a.report_seeds } else { a.report_seed.len() as u64 };
        let request = Request {
            problem: a.problem.clone(),
            settings: settings.clone(),
            samples: a.samples,
            seed: a.seed,
            val_seed: a.val_seed,
            val_count: a.val_count,
            arch: a.arch,
            epochs: a.epochs as usize,
            relabel: a.relabel as usize,
            max_iter: a.max_iter,
            linear_solver: a.linear_solver.clone(),
            report_seeds,
            report_count: a.report_count,
        };
        let solver =
            SolverOptions { max_iter: a.max_iter, linear_solver: a.linear_solver.clone(), ..SolverOptions::default() };
        solver.validate().map_err(Failure::input)?;
        // One run per directory.
        let _lock = toast_shared::process::DirLock::acquire(&a.out).map_err(Failure::input)?;
        let mut state = match State::open(&a.out, &request).map_err(Failure::input)? {
            Some(s) => {
                eprintln!(
                    "recipe: continuing {} ({} trials recorded, {:.0} s of steps done)",
                    a.out.join(STATE_FILE).display(),
                    s.trials.len(),
                    s.seconds()
                );
                s
            }
            None => State::new(request.clone()),
        };
        state.save(&a.out).map_err(Failure::internal)?;
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let worker =
            std::env::current_exe().map_err(|e| Failure::internal(format!("cannot find my own executable: {e}")))?;
        let setup = Setup {
            request,
            solver,
            jobs: a.jobs.map_or(cores, usize::from),
            threads: a.threads.map_or(cores, |t| t as usize),
            worker,
            report_seeds: a.report_seed.clone(),
        };
        let runner_bar = bar();
        let mut runner = LabRunner::<R, P>::new(problem, settings.clone(), setup, runner_bar.clone());
        let result = search(&a.out, &mut state, &mut runner, a.budget);
        runner_bar.finish_and_clear();
        result?;
        let md = markdown(&state);
        std::fs::write(a.out.join("recipe.md"), &md)
            .map_err(|e| Failure::output(format!("{}: {e}", a.out.display())))?;
        toast_shared::out!("{md}")?;
        eprintln!("recipe: wrote {}", a.out.display());
        Ok(())
    }
}

/// The trials, the choice and the report as Markdown (`OUT/recipe.md`).
pub fn markdown(s: &State) -> String {
    use std::fmt::Write;
    let r = &s.request;
    let mut m = String::new();
    let _ = writeln!(
        m,
        "# Recipe for {} ({}, settings {}; {} samples of seed {}, validation: {} instances of seed {})\n",
        r.problem, r.arch, r.settings, r.samples, r.seed, r.val_count, r.val_seed
    );
    // The scores' column names their conditionings, in the order they are measured.
    let order = CONDITIONINGS
        .iter()
        .map(|c| format!("{}{}", c.repair, if c.floor_duals { "F" } else { "" }))
        .collect::<Vec<_>>()
        .join(" / ");
    let _ = writeln!(
        m,
        "| trial | stage | settings | trained s | best: repair, floor | less time (%) | fewer iterations (%) | % less time at repair steps (F: with the dual floor) {order} |"
    );
    let _ = writeln!(m, "|---|---|---|---|---|---|---|---|");
    for t in &s.trials {
        let (trained, best) = match (&t.training, t.best()) {
            (Some(tr), Some(b)) => (
                format!("{:.1}", tr.seconds),
                format!(
                    "{}, {} | {:.1} | {:.1}",
                    b.conditioning.repair,
                    b.conditioning.floor_duals,
                    b.time_reduction_percent,
                    b.iteration_reduction_percent
                ),
            ),
            _ => (String::from("-"), format!("{} | | ", t.skipped.as_deref().unwrap_or("not run"))),
        };
        let all = t.scores.iter().map(|x| format!("{:.1}", x.time_reduction_percent)).collect::<Vec<_>>().join(" / ");
        let _ = writeln!(m, "| {} | {} | {} | {trained} | {best} | {all} |", t.id, t.stage, t.spec.describe());
    }
    if let Some(c) = &s.choice {
        let _ = writeln!(
            m,
            "\nChosen: trial {} ({}), repair {}, dual floor {}: {:.1}% less IPOPT time on the validation instances; {}.",
            c.trial,
            c.spec.describe(),
            c.conditioning.repair,
            c.conditioning.floor_duals,
            c.time_reduction_percent,
            c.why
        );
    }
    if let Some(rep) = &s.report {
        let seeds = rep
            .seeds
            .iter()
            .map(|x| format!("{} {:.1}%", x.seed, x.time_reduction_percent))
            .collect::<Vec<_>>()
            .join(", ");
        let (lo, hi) = rep.seeds.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x.time_reduction_percent), b.max(x.time_reduction_percent))
        });
        let _ = writeln!(
            m,
            "\nFresh seeds (drawn after the choice; {} instances each): {seeds}; mean {:.1}% [{lo:.1}, {hi:.1}] less IPOPT time ({}/heldout.md).",
            r.report_count, rep.mean_time_reduction_percent, rep.dir
        );
    }
    let _ = writeln!(m, "\nSteps took {:.0} s.", s.seconds());
    m
}

/// The run's progress bar on a terminal (hidden otherwise: the lines say it).
fn bar() -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(1);
    if let Ok(style) = ProgressStyle::with_template("recipe [{bar:30}] {pos}/{len} steps {elapsed} {wide_msg}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.enable_steady_tick(std::time::Duration::from_millis(500));
    bar
}

/// Runs the command.
pub fn run<R: Registry>(args: Args) -> Outcome {
    if args.val_seed == args.seed {
        return Err(Failure::input(format!(
            "--val-seed {} is the dataset's --seed: the validation instances would be training samples",
            args.val_seed
        )));
    }
    if let Some(s) = args.report_seed.iter().find(|&&s| s == args.seed || s == args.val_seed) {
        return Err(Failure::input(format!(
            "--report-seed {s} is the dataset's or the validation seed: a report needs seeds no decision saw"
        )));
    }
    let mut seen = args.report_seed.clone();
    seen.sort_unstable();
    if seen.windows(2).any(|w| w[0] == w[1]) {
        return Err(Failure::input("--report-seed: a seed given twice"));
    }
    let settings = ProblemSettings::parse(&args.set.set).map_err(|e| Failure::input(format!("--set: {e}")))?;
    R::run(&args.problem, &settings, Run::<R> { args: &args, registry: PhantomData }).map_err(Failure::input)?
}
