//! The `toast-simulator` command line (the plant process of the pipeline and its
//! reports), for any registry of problems: the binary of this crate serves
//! [`toast_planner::Builtin`]; a user's crate calls [`main`] with its own list
//! (docs/your-problem.md).

use crate::plant::Plant;
use crate::record::{class_table, phase_table, phases, read_records, read_summaries, stage_table};
use crate::run::{Config, marker_stem, rounds, run};
use crate::starts::read_starts;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;
use toast_planner::{EventSchedule, Ocp, Problem, ProblemSettings, ProblemTask, Registry};
use toast_shared::cli::SetArgs;
use toast_shared::exit::{Failure, Outcome};
use toast_shared::{out, outln};

/// The plant and receding-horizon loop of toast-rt, talking to `toast-predictor serve`
/// and `toast-solver serve` over iceoryx2 shared memory (see scripts/run.sh).
#[derive(Parser)]
#[command(
    name = "toast-simulator",
    version,
    max_term_width = 100,
    after_help = "Example (the simulator, the predictor and the solver on two cores):\n  scripts/run.sh --problem rover --predictor shift"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    Run(RunArgs),
    Report(ReportArgs),
    Seeds(SeedsArgs),
    Rounds(RoundsArgs),
    /// Remove the iceoryx2 shared-memory resources left by processes that died (every
    /// toast-rt process also does this at start). Prints how many were removed.
    Cleanup,
}

/// Print the order in which `run --phases N` runs its rounds, one line each: round,
/// phase, first scenario, end scenario (exclusive), and the stem of the round's marker
/// files (`<stem>.go`, `<stem>.done`). scripts/ab.sh starts each round's predictor by it.
#[derive(Debug, clap::Args)]
struct RoundsArgs {
    /// Phases (as `run --phases`).
    #[arg(long)]
    phases: u32,
    /// Scenarios (as `run --scenarios`).
    #[arg(long)]
    scenarios: u32,
    /// Scenario by scenario (as `run --interleave`).
    #[arg(long)]
    interleave: bool,
}

/// Run seeded scenarios in closed loop: each cycle sends the current state as a
/// ProblemMsg, applies the first control of the TrajectoryMsg that answers it, steps the
/// dynamics. Without a trajectory by --solver-deadline-ms the plant follows the rest of
/// the last good trajectory, else a safe command (rover: brake; lander: hold weight),
/// and the record says so. Writes OUT/records.jsonl (one line per cycle),
/// OUT/instances.jsonl (the problem each cycle posed: an instance list for
/// `toast-solver dataset --instances`) and the simulator's latency histograms.
#[derive(Debug, clap::Args)]
struct RunArgs {
    /// Problem (`toast-solver problems` lists them): rover (drive to the goal among
    /// obstacles), pdg (land at the origin), or another of this binary's registry.
    #[arg(long)]
    problem: String,
    /// Scenarios (scenario i starts from the problem's sampled instance i of --seed).
    #[arg(long, default_value_t = 3)]
    scenarios: u32,
    /// Seed of the scenarios.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// MPC cycles per scenario at most (a scenario also ends at its goal). Default: one
    /// horizon, N-1 cycles (rover 60, pdg 20), the plant then having flown the OCP's T_f.
    /// Past it a fixed-T_f plan only recedes: the lander hovers toward a landing that stays
    /// 30 s away until none is feasible (docs/history/closed-loop.md).
    #[arg(long)]
    cycles: Option<u32>,
    /// Cycles per second (default: as fast as the loop goes).
    #[arg(long, value_parser = toast_shared::cli::parse_rate)]
    rate: Option<f64>,
    /// Process noise: standard deviation per step as a fraction of each state's scale
    /// (at most 10).
    #[arg(long, default_value_t = 0.0, value_parser = |s: &str| toast_shared::cli::parse_unit(s, 10.0))]
    noise: f64,
    /// How long to wait for the solver's trajectory, ms (default: the period with --rate,
    /// so that a hung solver costs the plant one period per cycle on its last plan, never
    /// a stall; 5000 without). Sent with each problem: the solver budgets its solve by it.
    /// Trajectories that come later are dropped and counted.
    #[arg(long, value_parser = toast_shared::cli::parse_positive_ms)]
    solver_deadline_ms: Option<f64>,
    /// How long to wait for the trajectory of a scenario's first cycle, ms (default: as
    /// long as for every cycle). A controller computes its first plan before it engages:
    /// a loop paced faster than a cold solve can still start (`scripts/rate-sweep.sh`
    /// gives 5000).
    #[arg(long, value_parser = toast_shared::cli::parse_positive_ms)]
    start_deadline_ms: Option<f64>,
    #[command(flatten)]
    wait: toast_shared::cli::WaitArgs,
    /// Stop (as on SIGTERM: the run is then incomplete) when the process that started
    /// this one exits: what the launch scripts pass.
    #[arg(long)]
    exit_with_parent: bool,
    /// This run's id, sent with every problem (default: drawn at random): the solver and
    /// predictor given the same --run serve it alone, and trajectories of other runs are
    /// dropped.
    #[arg(long)]
    run: Option<u64>,
    /// Service name prefix shared by the processes of one pipeline.
    #[arg(long, default_value = toast_shared::names::DEFAULT_PREFIX)]
    prefix: String,
    /// Output directory.
    #[arg(long, default_value = "out/run")]
    out: PathBuf,
    /// Run the scenario set this many times (A/B runs): after phase k the simulator
    /// writes OUT/phase-k.done and waits for OUT/phase-(k+1).go.
    #[arg(long, default_value_t = 1)]
    phases: u32,
    /// Run the phases scenario by scenario: scenario 0 in every phase, then scenario 1,
    /// and so on, so that the machine's drift falls on every phase alike (the time
    /// ratios of phases run one after the other carry it). The simulator then writes
    /// OUT/round-r.done after round r (phase r % phases of scenario r / phases) and waits
    /// for OUT/round-(r+1).go.
    #[arg(long)]
    interleave: bool,
    #[command(flatten)]
    set: SetArgs,
    /// Scenario events, each every K cycles of a scenario (0 or absent: never), drawn
    /// from their own seeded stream so that every phase sees the same; the problem's
    /// own (`toast-solver problems` lists them): rover `goal` (a new goal 3-6 m ahead),
    /// `obstacle` (one appears on the plan), `slip` (a jump of position and heading);
    /// pdg `divert` (the site moves 100-300 m), `kick` (the velocity jumps 2-8 m/s).
    /// E.g. `goal=10,obstacle=15,slip=0`.
    #[arg(long, default_value = "none")]
    events: EventSchedule,
    /// Scenario starts: a directory of instance files (`toast-solver sample`, e.g. with
    /// --feasible), scenario i from the i-th by name; at least --scenarios of them.
    /// Without it scenario i starts from sample i of --seed.
    #[arg(long)]
    starts: Option<PathBuf>,
}

/// Print the tables of a finished run: every process's per-stage latency percentiles
/// (from DIR/*-summary.json) and the per-phase IPOPT iterations, times, fallbacks and
/// cycle latency (from DIR/records.jsonl), with the speedup against a cold phase.
#[derive(Debug, clap::Args)]
struct ReportArgs {
    /// The run's output directory.
    #[arg(long)]
    dir: PathBuf,
    /// Problem name, for the paper's claim (rover and pdg have one).
    #[arg(long)]
    problem: String,
    /// Also write the phase numbers as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Also draw every stage's latency by percentile into this PNG.
    #[arg(long)]
    plot: Option<PathBuf>,
}

/// Set finished runs of the same A/B on several seeds side by side: per phase, its mean
/// IPOPT time, mean and median cycle, iterations and its steady and event cycles' IPOPT
/// time as ratios to the baseline phase of the same seed, per seed and their mean
/// [min, max] (scripts/ab-seeds.sh runs the seeds and calls this).
#[derive(Debug, clap::Args)]
struct SeedsArgs {
    /// A finished run's output directory (its records.jsonl); one per seed, named by it.
    #[arg(long = "dir", required = true)]
    dirs: Vec<PathBuf>,
    /// The phase the others are divided by (a predictor name as in the report).
    #[arg(long, default_value = "shift")]
    baseline: String,
    /// Also write the ratios as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

struct Task<'a>(&'a RunArgs);

impl ProblemTask for Task<'_> {
    type Output = Outcome;

    fn run<P: Problem>(self, problem: P, settings: &ProblemSettings) -> Self::Output {
        let a = self.0;
        let cfg = Config {
            prefix: a.prefix.clone(),
            scenarios: a.scenarios,
            seed: a.seed,
            cycles: a.cycles.unwrap_or_else(|| horizon_cycles(&problem)),
            rate: a.rate,
            solver_deadline: Duration::from_secs_f64(solver_deadline_ms(a) / 1e3),
            start_deadline: a.start_deadline_ms.map(|ms| Duration::from_secs_f64(ms / 1e3)),
            wait: a.wait.wait(),
            out: a.out.clone(),
            phases: a.phases.max(1),
            interleave: a.interleave,
            plant: Plant { noise: a.noise },
            events: a.events.clone(),
            starts: match &a.starts {
                Some(dir) => read_starts(dir, problem.name(), a.scenarios).map_err(Failure::input)?,
                None => Vec::new(),
            },
            settings: settings.clone(),
            run: a.run.unwrap_or_else(toast_shared::clock::run_id),
        };
        let name = problem.name();
        match run(problem, &cfg) {
            Ok(_) => {}
            // Stopped by a signal: not a success, and not a crash either.
            Err(e @ crate::run::RunError::Interrupted { .. }) => {
                return Err(Failure { code: 130, message: e.to_string() });
            }
            // The run's outputs (its --out folder and files) refused by the system.
            Err(e @ crate::run::RunError::Io(_)) => return Err(Failure::output(e)),
            // A prefix, starts or events the problem refuses: one line, exit 2.
            Err(e @ crate::run::RunError::Setup(_)) => return Err(Failure::input(e)),
            Err(e) => return Err(Failure::internal(e)),
        }
        // The tables from the file the run wrote (the run keeps no records in memory).
        let records = read_records(&cfg.out.join("records.jsonl")).map_err(Failure::internal)?;
        let reports = phases(&records);
        out!("{}{}", phase_table(&reports, name), class_table(&reports))
    }
}

/// One horizon of plant steps: the plant moves one OCP interval per cycle.
fn horizon_cycles<P: Ocp>(problem: &P) -> u32 {
    u32::try_from(problem.layout().nodes.saturating_sub(1)).unwrap_or(u32::MAX)
}

/// The solver deadline: as given, else the period at --rate, else 5 s.
fn solver_deadline_ms(a: &RunArgs) -> f64 {
    a.solver_deadline_ms.unwrap_or_else(|| a.rate.map_or(5000.0, |r| 1e3 / r))
}

/// `toast-simulator` for the problems of registry `R`: parses the command line, runs the
/// command, and exits as every toast-rt binary does (0, 2 for bad input with a one-line
/// message, 1 otherwise).
pub fn main<R: Registry>() -> ExitCode {
    // As the solver and the predictor: freed pages kept, 4 kB pages, so that the resident
    // memory is flat after the first scenarios (toast_shared::allocator; with the C
    // library's malloc it dipped by 1.4-1.9 MB at the same cycle of every 30-minute
    // soak, and came back). Memory, not results: neither can fail in a way that matters.
    let _ = toast_shared::allocator::keep_freed_pages();
    let _ = toast_shared::allocator::no_transparent_huge_pages();
    if let Err(e) = R::check() {
        return toast_shared::exit::finish(
            "toast-simulator",
            Err(Failure::internal(format!("the problem registry: {e}"))),
        );
    }
    let result = match toast_shared::cli::parse_or_exit::<Cli>("toast-simulator").command {
        Command::Run(a) => (|| {
            if a.exit_with_parent {
                toast_shared::process::exit_with_parent().map_err(Failure::internal)?;
            }
            if a.rate.is_some_and(|r| !(r.is_finite() && r > 0.0)) || !(a.noise.is_finite() && a.noise >= 0.0) {
                return Err(Failure::input("--rate must be positive and --noise non-negative"));
            }
            let deadline = solver_deadline_ms(&a);
            if !(deadline.is_finite() && deadline > 0.0) {
                return Err(Failure::input(format!("--solver-deadline-ms {deadline} is not a duration")));
            }
            let given = ProblemSettings::parse(&a.set.set).map_err(|e| Failure::input(format!("--set: {e}")))?;
            R::run(&a.problem, &given, Task(&a)).map_err(Failure::input)?
        })(),
        Command::Rounds(a) => (|| {
            for (r, round) in rounds(a.phases, a.scenarios, a.interleave).enumerate() {
                let (first, end) = (round.scenarios.start, round.scenarios.end);
                outln!("{r} {} {first} {end} {}", round.phase, marker_stem(r, a.interleave))?;
            }
            Ok(())
        })(),
        Command::Cleanup => toast_shared::ipc::remove_dead_nodes()
            .map_err(Failure::internal)
            .and_then(|n| outln!("removed the stale resources of {n} dead process(es)")),
        Command::Report(a) => (|| {
            let records = read_records(&a.dir.join("records.jsonl")).map_err(Failure::input)?;
            if let Ok(why) = std::fs::read_to_string(a.dir.join(crate::run::INCOMPLETE)) {
                outln!("INCOMPLETE RUN: {} ({} cycles recorded)\n", why.trim(), records.len())?;
            }
            let summaries = read_summaries(&a.dir).map_err(Failure::input)?;
            let reports = phases(&records);
            out!("{}\n{}\n{}", stage_table(&summaries), phase_table(&reports, &a.problem), class_table(&reports))?;
            if let Some(path) = &a.plot {
                let title = format!("toast-rt pipeline latency by stage, {}", a.problem);
                // The tables above are the result; a missing font only costs the figure.
                match crate::plot::latency_figure(&summaries, &title, path) {
                    Ok(()) => outln!("latency figure: {}", path.display())?,
                    Err(e) => eprintln!("toast-simulator: figure not drawn: {e}"),
                }
            }
            if let Some(path) = &a.json {
                let json = serde_json::to_string_pretty(&reports).map_err(Failure::internal)?;
                std::fs::write(path, json + "\n").map_err(|e| Failure::output(format!("{}: {e}", path.display())))?;
            }
            Ok(())
        })(),
        Command::Seeds(a) => (|| {
            let mut runs = Vec::new();
            let mut seeds = Vec::new();
            for dir in &a.dirs {
                if let Ok(why) = std::fs::read_to_string(dir.join(crate::run::INCOMPLETE)) {
                    return Err(Failure::input(format!("{}: an incomplete run ({})", dir.display(), why.trim())));
                }
                runs.push(phases(&read_records(&dir.join("records.jsonl")).map_err(Failure::input)?));
                seeds.push(dir.file_name().map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into()));
            }
            let across = crate::seeds::across(&runs, &a.baseline).map_err(Failure::input)?;
            out!("{}", crate::seeds::across_table(&across, &seeds, &a.baseline))?;
            if let Some(path) = &a.json {
                let json = serde_json::json!({ "baseline": a.baseline, "runs": seeds, "phases": across });
                let text = serde_json::to_string_pretty(&json).map_err(Failure::internal)?;
                std::fs::write(path, text + "\n").map_err(|e| Failure::output(format!("{}: {e}", path.display())))?;
            }
            Ok(())
        })(),
    };
    toast_shared::exit::finish("toast-simulator", result)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scenario_lasts_one_horizon_by_default() {
        assert_eq!(horizon_cycles(&toast_planner::Rover::default()), 60);
        assert_eq!(horizon_cycles(&toast_planner::Pdg::default()), 20);
        let a = Cli::try_parse_from(["toast-simulator", "run", "--problem", "pdg"]).unwrap();
        let Command::Run(a) = a.command else { panic!("not run") };
        assert_eq!(a.cycles, None);
    }
}
