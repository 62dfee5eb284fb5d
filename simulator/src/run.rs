//! The simulator process's adapter: carries the [`ClosedLoop`]'s problems and
//! trajectories over iceoryx2, keeps the deadline and the pace, runs the A/B phases and
//! writes every cycle's record as it happens.
//!
//! Each cycle: publish the loop's problem, wait for the trajectory of that run and
//! sequence number until the solver deadline, hand it (or nothing) to the loop. The
//! simulator never waits longer than the deadline: a dead solver costs missed cycles,
//! logged, and the loop picks the solver up again when it returns.

use crate::closed_loop::ClosedLoop;
use crate::plant::Plant;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use toast_planner::dataset::ListedInstance;
use toast_planner::files::InstanceFile;
use toast_planner::{EventSchedule, Ocp, ProblemSettings};
use toast_shared::clock::{now_ns, since};
use toast_shared::ipc::{self, Receiver, Sender};
use toast_shared::latency::Stages;
use toast_shared::msg::{ProblemMut, TrajectoryRef};
use toast_shared::{ProblemHeader, Services, TrajectoryHeader};

/// Settings of a run.
#[derive(Debug, Clone)]
pub struct Config {
    /// Service prefix.
    pub prefix: String,
    /// Scenarios per phase.
    pub scenarios: u32,
    /// Seed: scenario `i` starts from the problem's sample `i` of this seed.
    pub seed: u64,
    /// MPC cycles per scenario at most.
    pub cycles: u32,
    /// Cycles per second (None: as fast as the loop goes).
    pub rate: Option<f64>,
    /// How long to wait for a trajectory.
    pub solver_deadline: Duration,
    /// How long to wait for the trajectory of a scenario's first cycle, if not as long
    /// as for the others: a controller computes its first plan before it engages.
    pub start_deadline: Option<Duration>,
    /// How it waits for trajectories.
    pub wait: toast_shared::ipc::Wait,
    /// Where records, histograms and phase markers go.
    pub out: PathBuf,
    /// Phases (A/B runs): the scenario set is run this many times; between phases the
    /// simulator waits for `phase-<k>.go` in `out`.
    pub phases: u32,
    /// Run the phases scenario by scenario ([`rounds`]); the markers are then
    /// `round-<r>.go` / `round-<r>.done`.
    pub interleave: bool,
    /// The plant.
    pub plant: Plant,
    /// Scenario events and when they happen.
    pub events: EventSchedule,
    /// Scenario starts (scenario `i` from `starts[i]`; past the list: sampled).
    pub starts: Vec<Vec<f64>>,
    /// The settings the problem was built with: the wire's fingerprint, and
    /// `instances.jsonl`.
    pub settings: ProblemSettings,
    /// This run's id, sent with every problem: answers of other runs are dropped.
    pub run: u64,
}

/// Why a run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Transport failure.
    #[error(transparent)]
    Ipc(#[from] toast_shared::ipc::IpcError),
    /// Files.
    #[error("{0}")]
    Io(String),
    /// The run's set-up refused before the first cycle (the service prefix, the
    /// scenario starts or events against the problem): bad input.
    #[error("{0}")]
    Setup(String),
    /// The problem during the loop.
    #[error("{0}")]
    Problem(String),
    /// SIGINT or SIGTERM stopped the run before its end.
    #[error("interrupted after {cycles} cycles: the run is incomplete ({marker} written, no last .done)")]
    Interrupted {
        /// Cycles recorded.
        cycles: usize,
        /// The marker file.
        marker: String,
    },
}

/// The marker an interrupted run leaves in its output folder; every reader of the
/// folder (report, scripts) says that the run is incomplete.
pub const INCOMPLETE: &str = "INCOMPLETE";

/// Where the instances of a run go while it runs; renamed to `instances.jsonl` when it
/// ends, so that an interrupted run's partial list is never taken for a whole one.
pub const PARTIAL_INSTANCES: &str = "instances.partial.jsonl";

/// How often the histograms and summary are written during a run.
const SAVE_EVERY: Duration = Duration::from_secs(10);

fn io(path: &Path) -> impl Fn(std::io::Error) -> RunError + '_ {
    move |e| RunError::Io(format!("{}: {e}", path.display()))
}

const STAGES: [&str; 2] = ["solver->simulator transport", "cycle"];

/// One stretch of an A/B run between two hand-overs of the predictor: a phase over some
/// of the scenarios.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Round {
    /// The phase (the predictor) of this stretch.
    pub phase: u32,
    /// The scenarios it runs, in order.
    pub scenarios: std::ops::Range<u32>,
}

/// The order of an A/B run: each phase over the whole scenario set in turn, or, with
/// `interleave`, scenario by scenario, each in every phase before the next. Phases run
/// one after the other take the machine's drift between them into their time ratios;
/// interleaved, every phase meets the same drift, at the cost of more predictor swaps.
/// Drawn as they are run: interleaved, they number `phases * scenarios` (both flags),
/// too many to hold for large ones.
pub fn rounds(phases: u32, scenarios: u32, interleave: bool) -> impl Iterator<Item = Round> {
    let by_scenario = (0..if interleave { scenarios } else { 0 })
        .flat_map(move |s| (0..phases).map(move |phase| Round { phase, scenarios: s..s + 1 }));
    let by_phase = (0..if interleave { 0 } else { phases }).map(move |phase| Round { phase, scenarios: 0..scenarios });
    by_scenario.chain(by_phase)
}

/// The file stem of round `r`'s markers in the output folder: the simulator waits for
/// `<stem>.go` before the round (from the second on) and writes `<stem>.done` after it.
pub fn marker_stem(r: usize, interleave: bool) -> String {
    if interleave { format!("round-{r}") } else { format!("phase-{r}") }
}

/// Runs the configured phases; returns how many cycles ran. Each cycle's record goes to
/// `records.jsonl` and the problem it posed to `instances.jsonl`, and neither is kept
/// here: a run's memory does not grow with its length (a soak runs for hours).
pub fn run<P: Ocp + Clone>(problem: P, cfg: &Config) -> Result<usize, RunError> {
    let services = Services::new(&cfg.prefix).map_err(RunError::Setup)?;
    let mut lp = ClosedLoop::new(problem, &cfg.settings, cfg.seed, cfg.plant)
        .and_then(|lp| lp.with_events(cfg.events.clone()))
        .and_then(|lp| lp.with_starts(cfg.starts.clone()))
        .map_err(|e| RunError::Setup(e.to_string()))?;
    let dims = *lp.dims();
    std::fs::create_dir_all(&cfg.out).map_err(io(&cfg.out))?;
    let records_path = cfg.out.join("records.jsonl");
    let mut records_file = std::io::BufWriter::new(std::fs::File::create(&records_path).map_err(io(&records_path))?);
    let instances_path = cfg.out.join(PARTIAL_INSTANCES);
    let mut instances_file =
        std::io::BufWriter::new(std::fs::File::create(&instances_path).map_err(io(&instances_path))?);
    // Until the run ends the folder says it is incomplete: a kill -9 leaves it so.
    let incomplete = cfg.out.join(INCOMPLETE);
    std::fs::write(&incomplete, "running, or stopped before its end (killed?)\n").map_err(io(&incomplete))?;
    let _ = std::fs::remove_file(cfg.out.join("instances.jsonl"));
    let mut saved = Instant::now();
    let mut interrupted = false;
    let problem_name = lp.problem_name();
    let node = ipc::node("toast-simulator")?;
    let problems = Sender::<ProblemHeader>::open(&node, &services.problem, dims.problem_len())?;
    let trajectories = Receiver::<TrajectoryHeader>::open(&node, &services.trajectory, cfg.wait)?;
    let mut stages = Stages::new("simulator", &STAGES);
    stages.note("solver deadline (ms)", format!("{}", cfg.solver_deadline.as_secs_f64() * 1e3));
    stages.note("rate (Hz)", cfg.rate.map_or("as fast as it goes".into(), |r| r.to_string()));
    stages.note("events", cfg.events.to_string());
    let mut cycles = 0usize;
    let mut seq = 0u64;
    let mut foreign = 0u64;
    let marker = |r: usize, what: &str| cfg.out.join(format!("{}.{what}", marker_stem(r, cfg.interleave)));
    let mut last_round = 0;
    'rounds: for (r, round) in rounds(cfg.phases, cfg.scenarios, cfg.interleave).enumerate() {
        last_round = r;
        let phase = round.phase;
        if r > 0 {
            let done = marker(r - 1, "done");
            std::fs::write(&done, "done\n").map_err(io(&done))?;
            let go = marker(r, "go");
            eprintln!("toast-simulator: {} written; waiting for {}", done.display(), go.display());
            while !go.exists() {
                if ipc::stop_requested(&node) {
                    interrupted = true;
                    break 'rounds;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            trajectories.drain()?;
        }
        for scenario in round.scenarios.clone() {
            lp.start(phase, scenario);
            while lp.step() < cfg.cycles && !lp.reached() {
                if ipc::stop_requested(&node) {
                    interrupted = true;
                    break 'rounds;
                }
                let started = Instant::now();
                seq += 1;
                let wait = match cfg.start_deadline {
                    Some(first) if lp.step() == 0 => first,
                    _ => cfg.solver_deadline,
                };
                let deadline = Instant::now() + wait;
                let sent = problems.send(|h, numbers| {
                    lp.problem(seq, ProblemMut::new(h, numbers, &dims));
                    h.run = cfg.run;
                    h.sent_ns = now_ns();
                    h.deadline_ns = h.sent_ns.saturating_add(u64::try_from(wait.as_nanos()).unwrap_or(u64::MAX));
                    h.sent_ns
                })?;
                let visited = ListedInstance {
                    instance: InstanceFile {
                        problem: problem_name.into(),
                        theta: lp.theta().to_vec(),
                        settings: cfg.settings.clone(),
                    },
                    group: Some(format!("seed{}-phase{phase}-scenario{scenario}", cfg.seed)),
                    step: Some(lp.step()),
                    event: Some(lp.event().to_string()).filter(|e| !e.is_empty()),
                };
                serde_json::to_writer(&mut instances_file, &visited).map_err(|e| RunError::Io(e.to_string()))?;
                instances_file.write_all(b"\n").map_err(io(&instances_path))?;
                // Whole lines reach the file every cycle: a kill leaves no torn one.
                instances_file.flush().map_err(io(&instances_path))?;
                // This cycle's trajectory, until the deadline; older ones are dropped.
                let mut answer = None;
                let mut latency = (0.0, 0.0);
                let mut late = 0;
                while let Some(t) = trajectories.receive_within(deadline.saturating_duration_since(Instant::now()))? {
                    let h = t.user_header();
                    if h.run != cfg.run {
                        foreign += 1;
                        continue;
                    }
                    if h.seq != seq {
                        late += 1;
                        continue;
                    }
                    let got = now_ns();
                    if let Err(e) = TrajectoryRef::new(h, t.payload(), &dims) {
                        eprintln!("toast-simulator: cycle {seq}: refused trajectory: {e}");
                        break;
                    }
                    stages.record(STAGES[0], since(h.sent_ns, got));
                    stages.record(STAGES[1], since(sent, got));
                    latency = (since(sent, got) as f64 / 1e3, since(h.sent_ns, got) as f64 / 1e3);
                    answer = Some(t);
                    break;
                }
                if answer.is_none() {
                    eprintln!("toast-simulator: cycle {seq}: no trajectory within {wait:?}");
                }
                let view = match &answer {
                    Some(t) => TrajectoryRef::new(t.user_header(), t.payload(), &dims).ok(),
                    None => None,
                };
                let mut rec = lp.apply(seq, view.as_ref()).map_err(|e| RunError::Problem(e.to_string()))?;
                drop(answer);
                (rec.cycle_us, rec.solver_to_simulator_us) = latency;
                rec.late = late;
                serde_json::to_writer(&mut records_file, &rec).map_err(|e| RunError::Io(e.to_string()))?;
                records_file.write_all(b"\n").map_err(io(&records_path))?;
                // Each cycle reaches the file at once: a watcher (or a crash) sees it.
                records_file.flush().map_err(io(&records_path))?;
                cycles += 1;
                if saved.elapsed() >= SAVE_EVERY {
                    stages.finish_quietly(&cfg.out).map_err(RunError::Io)?;
                    saved = Instant::now();
                }
                if let Some(rate) = cfg.rate {
                    let period = Duration::from_secs_f64(1.0 / rate);
                    if let Some(rest) = period.checked_sub(started.elapsed())
                        && ipc::pause(&node, rest)
                    {
                        interrupted = true;
                        break 'rounds;
                    }
                }
            }
        }
    }
    records_file.flush().map_err(io(&records_path))?;
    instances_file.flush().map_err(io(&instances_path))?;
    drop(instances_file);
    eprintln!("toast-simulator: {cycles} cycles, dropped {foreign} trajectories of other runs");
    if interrupted {
        let path = cfg.out.join(INCOMPLETE);
        let text = format!("interrupted by a signal after {cycles} cycles; records.jsonl holds them\n");
        std::fs::write(&path, text).map_err(io(&path))?;
        stages.note("complete", "no: interrupted");
        stages.finish(Some(&cfg.out)).map_err(RunError::Io)?;
        return Err(RunError::Interrupted { cycles, marker: path.display().to_string() });
    }
    let whole = cfg.out.join("instances.jsonl");
    std::fs::rename(&instances_path, &whole).map_err(io(&whole))?;
    let last = marker(last_round, "done");
    std::fs::write(&last, "done\n").map_err(io(&last))?;
    std::fs::remove_file(&incomplete).map_err(io(&incomplete))?;
    stages.note("complete", "yes");
    stages.finish(Some(&cfg.out)).map_err(RunError::Io)?;
    Ok(cycles)
}

#[cfg(test)]
mod tests {
    use super::{Round, rounds};

    #[test]
    fn phases_run_in_turn_or_scenario_by_scenario_covering_every_pair_once() {
        let r = |phase, scenarios| Round { phase, scenarios };
        assert_eq!(rounds(2, 3, false).collect::<Vec<_>>(), vec![r(0, 0..3), r(1, 0..3)]);
        let interleaved: Vec<Round> = rounds(2, 3, true).collect();
        assert_eq!(interleaved, vec![r(0, 0..1), r(1, 0..1), r(0, 1..2), r(1, 1..2), r(0, 2..3), r(1, 2..3)]);
        // Either order poses every (phase, scenario) exactly once.
        for interleave in [false, true] {
            let mut pairs: Vec<(u32, u32)> =
                rounds(3, 4, interleave).flat_map(|x| x.scenarios.clone().map(move |s| (x.phase, s))).collect();
            pairs.sort_unstable();
            let all: Vec<(u32, u32)> = (0..3).flat_map(|p| (0..4).map(move |s| (p, s))).collect();
            assert_eq!(pairs, all, "interleave {interleave}");
        }
        // As many rounds as the flags allow, interleaved (u32::MAX squared): drawn one at
        // a time, never held.
        let mut huge = rounds(u32::MAX, u32::MAX, true);
        assert_eq!((huge.next(), huge.next()), (Some(r(0, 0..1)), Some(r(1, 0..1))));
        assert_eq!(rounds(u32::MAX, 3, false).next(), Some(r(0, 0..3)));
    }
}
