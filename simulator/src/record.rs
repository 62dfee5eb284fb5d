//! One record per MPC cycle (`records.jsonl`), and the reports built from them.

use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use toast_shared::latency::Summary;
use toast_shared::stats::{quantile, sorted};

/// What happened in one cycle.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct CycleRecord {
    /// Phase of an A/B run (0 otherwise).
    pub phase: u32,
    /// Scenario index.
    pub scenario: u32,
    /// MPC step within the scenario.
    pub step: u32,
    /// Problem sequence number.
    pub seq: u64,
    /// Whether a trajectory for this problem arrived before the deadline.
    pub answered: bool,
    /// IPOPT status code (`i32::MIN` without a trajectory).
    pub status: i32,
    /// Whether IPOPT converged.
    pub solved: bool,
    /// Whether the answer is a solve's feasible iterate at its budget, within the
    /// problem's iterate tolerance (followed as a plan; absent in older records).
    #[serde(default)]
    pub iterate: bool,
    /// IPOPT iterations.
    pub iterations: u32,
    /// IPOPT wall time, microseconds.
    pub ipopt_us: f64,
    /// Of it, the time before IPOPT's first iterate: its set-up, the start's evaluations
    /// and initial multipliers (`toast_solver::SolveWork::setup`), microseconds (absent
    /// in older records).
    #[serde(default)]
    pub setup_us: f64,
    /// What the solver started from: predictor, fallback-late, fallback-invalid, none.
    pub warm: String,
    /// The warm start's source (network, cold, shift) or `"none"`.
    pub warm_source: String,
    /// The predictor of the phase: the one whose warm start was used, else the one serving
    /// the solver when its own lane answered (empty only before any predictor spoke).
    pub predictor: String,
    /// Prediction time of that warm start, microseconds.
    pub predictor_compute_us: f64,
    /// What moved the plant: `solver` (a converged plan), `iterate` (a feasible iterate
    /// of a solve stopped at its budget), `last-plan` (the rest of the last plan followed),
    /// or `stop` (the safe command).
    pub applied: String,
    /// Objective of the trajectory (none without one).
    pub cost: Option<f64>,
    /// The trajectory's constraint violation as the solver measured it, in the problem's
    /// units (none without a trajectory or a point; absent in older records).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub violation: Option<f64>,
    /// How far the answer violates the rows its solve was allowed to soften (the
    /// problem's soft blocks, `Mission::soft_blocks`), where that is beyond the problem's
    /// iterate tolerance: the cycle used slack. Absent otherwise, and in older records.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slack: Option<f64>,
    /// Problem sent -> trajectory received, microseconds (0 without one).
    pub cycle_us: f64,
    /// Solver send -> simulator receive, microseconds.
    pub solver_to_simulator_us: f64,
    /// Distance to the goal after the step (none where the problem has no goal distance,
    /// [`toast_planner::Mission`]).
    #[serde(default)]
    pub distance: Option<f64>,
    /// Distance to the goal of this cycle's problem, before the step (absent in older
    /// records).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal_distance: Option<f64>,
    /// The problem's near-goal distance ([`toast_planner::Mission::near_goal_distance`]):
    /// a cycle after the start whose `goal_distance` is below it is of the `near-goal`
    /// class (absent without a mission, and in older records, which are read with the
    /// default, [`toast_planner::NEAR_GOAL_DISTANCE`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub near_goal_within: Option<f64>,
    /// Whether the goal was reached at this step.
    pub reached: bool,
    /// The solve's wall-time budget, ms (0: none; absent in older records).
    #[serde(default)]
    pub budget_ms: f64,
    /// Whether the solve ran out of its budget (its point is no plan).
    #[serde(default)]
    pub timed_out: bool,
    /// Trajectories of earlier cycles that arrived during this cycle's wait, dropped.
    #[serde(default)]
    pub late: u32,
    /// The scenario events that changed this cycle's problem, `+`-joined (none: a
    /// steady cycle, or the first of its scenario; absent in older records).
    #[serde(default)]
    pub event: Option<String>,
    /// Control components clamped into their bounds before the plant applied them (a plan
    /// may hold values outside them; absent in older records).
    #[serde(default)]
    pub clamped: u32,
    /// Why the plant stopped the scenario at this step (a state not finite or outside its
    /// bounds): the scenario ends here, the run goes on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fault: Option<String>,
    /// The solver's lane whose solve answered (0: its own start, 1: the predictor's warm
    /// start; absent without a trajectory, and in older records).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lane: Option<u32>,
    /// What each lane of the solver did for this problem where more than one ran (a
    /// race), as the trajectory reported it when it went out.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lanes: Vec<LaneRecord>,
}

/// One lane of the solver in a cycle: its start, how it ended (or how far it was when
/// the answer went out), its iterations and IPOPT time.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct LaneRecord {
    /// The lane (0: the solver's own start, 1: the predictor's).
    pub lane: u32,
    /// Its start's source (`shift`, `cold`, `network`, ...).
    pub source: String,
    /// `converged`, `failed`, `outrun`, `running`, `refused`.
    pub state: String,
    /// IPOPT iterations (so far, where running).
    pub iterations: u32,
    /// IPOPT wall time, microseconds (so far, where running).
    pub ipopt_us: f64,
}

/// Reads `records.jsonl`.
pub fn read_records(path: &Path) -> Result<Vec<CycleRecord>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| serde_json::from_str(l).map_err(|e| format!("{}:{}: {e}", path.display(), i + 1)))
        .collect()
}

/// Reads every `*-summary.json` in `dir`, in process order simulator, predictor, solver.
pub fn read_summaries(dir: &Path) -> Result<Vec<Summary>, String> {
    let mut out = Vec::new();
    let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.ends_with("-summary.json") {
            let text = std::fs::read_to_string(entry.path()).map_err(|e| format!("{name}: {e}"))?;
            out.push(serde_json::from_str::<Summary>(&text).map_err(|e| format!("{name}: {e}"))?);
        }
    }
    let rank = |p: &str| ["simulator", "predictor", "solver"].iter().position(|q| *q == p).unwrap_or(9);
    out.sort_by_key(|s| rank(&s.process));
    Ok(out)
}

/// Mean, median and p99 of some values (percentiles by
/// [`toast_shared::stats::PERCENTILE_METHOD`]).
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq)]
pub struct Stats {
    /// Mean.
    pub mean: f64,
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest value.
    #[serde(default)]
    pub max: f64,
}

impl Stats {
    /// Statistics of `v` (NaN when empty).
    pub fn of(v: Vec<f64>) -> Self {
        let v = sorted(v);
        let mean = if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 };
        Self { mean, p50: quantile(&v, 0.5), p99: quantile(&v, 0.99), max: quantile(&v, 1.0) }
    }
}

/// The numbers of one phase (one predictor) of a run.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PhaseReport {
    /// Phase index.
    pub phase: u32,
    /// Predictor names seen in the phase's warm starts.
    pub predictors: Vec<String>,
    /// Cycles run.
    pub cycles: usize,
    /// Cycles answered by the solver in time.
    pub answered: usize,
    /// Cycles whose solve converged.
    pub solved: usize,
    /// Cycles the solver solved from its own cold start (late or malformed warm start).
    pub fallbacks: usize,
    /// Cycles moved without a new plan: by the rest of the last plan or the stop command
    /// (a feasible iterate is a new plan).
    pub missed: usize,
    /// What moved the plant, by kind (absent in older reports).
    #[serde(default)]
    pub applied: Applied,
    /// Scenarios that reached the goal.
    pub reached: usize,
    /// Cycles whose solve ran out of its time budget.
    #[serde(default)]
    pub timed_out: usize,
    /// Trajectories that arrived after their cycle's deadline, dropped.
    #[serde(default)]
    pub late: usize,
    /// IPOPT iterations over answered cycles.
    pub iterations: Stats,
    /// IPOPT time over answered cycles, ms.
    pub ipopt_ms: Stats,
    /// Whole cycle latency over answered cycles, ms.
    pub cycle_ms: Stats,
    /// Share of the mean cycle that is neither IPOPT nor prediction (transport, waits,
    /// copies), in percent.
    pub overhead_percent: f64,
    /// Share of the mean cycle that is IPOPT before its first iterate
    /// ([`CycleRecord::setup_us`]), in percent (absent in older reports).
    #[serde(default)]
    pub setup_percent: f64,
    /// The same phase by kind of cycle ([`CycleClass`]).
    #[serde(default)]
    pub classes: Vec<ClassReport>,
    /// Cycles both of the solver's lanes solved (a race: the portfolio, or a late warm
    /// start against the cold start).
    #[serde(default)]
    pub raced: usize,
    /// Cycles the solver's own start answered (in a race, or falling back).
    #[serde(default)]
    pub own_won: usize,
    /// Cycles the predictor's start answered, counted in phases that raced (elsewhere
    /// every answer is the predictor's and the count says nothing).
    #[serde(default)]
    pub predictor_won: usize,
    /// Cycles whose answer used slack ([`CycleRecord::slack`]): a plan that violates a
    /// soft block because no plan within the budget met it (absent in older reports).
    #[serde(default)]
    pub softened: usize,
    /// The largest slack used (0 where none was).
    #[serde(default)]
    pub max_slack: f64,
}

/// What moved the plant over some cycles, by kind ([`CycleRecord::applied`]).
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq, Eq)]
pub struct Applied {
    /// A converged plan (`solver`).
    pub solver: usize,
    /// A feasible iterate of a solve stopped at its budget (`iterate`).
    pub iterate: usize,
    /// The rest of the last plan followed (`last-plan`).
    pub last_plan: usize,
    /// The safe command (`stop`, or a kind this build does not know).
    pub stop: usize,
}

impl Applied {
    /// The kinds of `rs`.
    pub fn of<'a>(rs: impl IntoIterator<Item = &'a CycleRecord>) -> Self {
        let mut a = Self::default();
        for r in rs {
            match r.applied.as_str() {
                "solver" => a.solver += 1,
                "iterate" => a.iterate += 1,
                "last-plan" => a.last_plan += 1,
                _ => a.stop += 1,
            }
        }
        a
    }

    /// Cycles moved without a new plan: the last plan's rest or the safe command.
    pub fn missed(&self) -> usize {
        self.last_plan + self.stop
    }
}

/// The class name of the cycles after the start that begin within the problem's
/// near-goal distance of the goal ([`CycleRecord::near_goal`]).
pub const NEAR_GOAL_CLASS: &str = "near-goal";

impl CycleRecord {
    /// The near-goal distance of this cycle's problem: its record's, or for a record
    /// without one the default, [`toast_planner::NEAR_GOAL_DISTANCE`].
    pub fn near_goal_distance(&self) -> f64 {
        self.near_goal_within.unwrap_or(toast_planner::NEAR_GOAL_DISTANCE)
    }

    /// Whether the cycle is of the `near-goal` class: after the start, beginning nearer
    /// the goal than the problem's [`near_goal_distance`](Self::near_goal_distance)
    /// ([`toast_planner::Mission::near_goal_distance`]: below it, a network trained on
    /// sampled instances alone is outside its data).
    pub fn near_goal(&self) -> bool {
        self.step > 0 && self.goal_distance.is_some_and(|d| d < self.near_goal_distance())
    }
}

/// The class name of the cycles whose problem some phase solved, shown where some other
/// cycle's problem no phase solved: such a problem (a lander past its last feasible
/// landing) costs every phase its deadline alike, whatever the warm start, and would
/// make the other classes' means.
pub const SOLVABLE_CLASS: &str = "solvable";

/// The kind of a cycle, for the split of a phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CycleClass {
    /// The first cycle of a scenario: no plan yet.
    Start,
    /// A scenario event changed the problem.
    Event,
    /// Neither: the last plan is as good as its own prediction.
    Steady,
}

impl CycleClass {
    /// The class of `r`.
    pub fn of(r: &CycleRecord) -> Self {
        if r.step == 0 {
            Self::Start
        } else if r.event.is_some() {
            Self::Event
        } else {
            Self::Steady
        }
    }

    /// The name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::Start => "start",
            Self::Event => "event",
            Self::Steady => "steady",
        }
    }
}

/// The numbers of one kind of cycle of a phase: `class` is `steady`, `event` (every
/// event cycle), `start`, or an event's name (`event:goal`) where several kinds happen.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ClassReport {
    /// Which cycles.
    pub class: String,
    /// Cycles.
    pub cycles: usize,
    /// Solved from the solver's own cold start.
    pub fallbacks: usize,
    /// Moved by a feasible iterate of a solve stopped at its budget (absent in older
    /// reports).
    #[serde(default)]
    pub iterates: usize,
    /// Moved without a new plan (the last plan's rest, the safe command).
    pub missed: usize,
    /// IPOPT iterations over answered cycles.
    pub iterations: Stats,
    /// IPOPT time over answered cycles, ms.
    pub ipopt_ms: Stats,
    /// Whole cycle latency over answered cycles, ms (absent in older reports).
    #[serde(default)]
    pub cycle_ms: Stats,
    /// Of the `near-goal` class: the near-goal distance of its cycles, in the problem's
    /// length unit (absent for the other classes, and in older reports).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub within: Option<f64>,
}

impl ClassReport {
    fn of(class: String, rs: &[&CycleRecord]) -> Self {
        let answered: Vec<&&CycleRecord> = rs.iter().filter(|r| r.answered).collect();
        let applied = Applied::of(rs.iter().copied());
        Self {
            class,
            cycles: rs.len(),
            fallbacks: rs.iter().filter(|r| r.warm.starts_with("fallback")).count(),
            iterates: applied.iterate,
            missed: applied.missed(),
            iterations: Stats::of(answered.iter().map(|r| r.iterations as f64).collect()),
            ipopt_ms: Stats::of(answered.iter().map(|r| r.ipopt_us / 1e3).collect()),
            cycle_ms: Stats::of(answered.iter().map(|r| r.cycle_us / 1e3).collect()),
            within: None,
        }
    }

    /// A phase's classes: steady, event and start cycles (those that occur), then each
    /// event kind apart where more than one occurs, then the cycles after the start that
    /// begin within the problem's near-goal distance of the goal (`near-goal`, of any
    /// class, [`CycleRecord::near_goal`]), then, where
    /// `solvable` is not every cycle, the cycles it holds (`solvable`, of any class).
    fn split(rs: &[&CycleRecord], solvable: &dyn Fn(&CycleRecord) -> bool) -> Vec<Self> {
        let mut out = Vec::new();
        for class in [CycleClass::Steady, CycleClass::Event, CycleClass::Start] {
            let of: Vec<&CycleRecord> = rs.iter().copied().filter(|r| CycleClass::of(r) == class).collect();
            if !of.is_empty() {
                out.push(Self::of(class.name().into(), &of));
            }
        }
        let mut kinds: Vec<&str> = rs.iter().filter(|r| r.step > 0).filter_map(|r| r.event.as_deref()).collect();
        kinds.sort();
        kinds.dedup();
        if kinds.len() > 1 {
            for k in kinds {
                let of: Vec<&CycleRecord> =
                    rs.iter().copied().filter(|r| r.step > 0 && r.event.as_deref() == Some(k)).collect();
                out.push(Self::of(format!("event:{k}"), &of));
            }
        }
        let near: Vec<&CycleRecord> = rs.iter().copied().filter(|r| r.near_goal()).collect();
        if !near.is_empty() {
            let within = near.iter().map(|r| r.near_goal_distance()).fold(f64::NEG_INFINITY, f64::max);
            out.push(Self { within: Some(within), ..Self::of(NEAR_GOAL_CLASS.into(), &near) });
        }
        let some: Vec<&CycleRecord> = rs.iter().copied().filter(|r| solvable(r)).collect();
        if some.len() < rs.len() {
            out.push(Self::of(SOLVABLE_CLASS.into(), &some));
        }
        out
    }
}

impl PhaseReport {
    /// The phase's predictor names for tables, `+`-joined.
    fn label(&self) -> String {
        if self.predictors.is_empty() { "(none)".to_string() } else { self.predictors.join("+") }
    }

    /// The first of `reports` whose predictors include `name`.
    fn find<'a>(reports: &'a [PhaseReport], name: &str) -> Option<&'a PhaseReport> {
        reports.iter().find(|r| r.predictors.iter().any(|p| p == name))
    }
}

/// Groups records by phase.
pub fn phases(records: &[CycleRecord]) -> Vec<PhaseReport> {
    let mut by: BTreeMap<u32, Vec<&CycleRecord>> = BTreeMap::new();
    for r in records {
        by.entry(r.phase).or_default().push(r);
    }
    // A cycle is one (scenario, step) in every phase: the phases run the same scenarios.
    let solved: BTreeSet<(u32, u32)> = records.iter().filter(|r| r.solved).map(|r| (r.scenario, r.step)).collect();
    let solvable = |r: &CycleRecord| solved.contains(&(r.scenario, r.step));
    by.into_iter()
        .map(|(phase, rs)| {
            let answered: Vec<&&CycleRecord> = rs.iter().filter(|r| r.answered).collect();
            let mut predictors: Vec<String> =
                rs.iter().filter(|r| !r.predictor.is_empty()).map(|r| r.predictor.clone()).collect();
            predictors.sort();
            predictors.dedup();
            let col = |f: &dyn Fn(&CycleRecord) -> f64| answered.iter().map(|r| f(r)).collect::<Vec<f64>>();
            let cycle: f64 = answered.iter().map(|r| r.cycle_us).sum();
            let busy: f64 = answered.iter().map(|r| r.ipopt_us + r.predictor_compute_us).sum();
            let setup: f64 = answered.iter().map(|r| r.setup_us).sum();
            let share = |part: f64| if cycle > 0.0 { 100.0 * part.max(0.0) / cycle } else { f64::NAN };
            let raced = rs.iter().filter(|r| r.lanes.len() > 1).count();
            let applied = Applied::of(rs.iter().copied());
            PhaseReport {
                phase,
                predictors,
                cycles: rs.len(),
                answered: answered.len(),
                solved: rs.iter().filter(|r| r.solved).count(),
                fallbacks: rs.iter().filter(|r| r.warm.starts_with("fallback")).count(),
                missed: applied.missed(),
                applied,
                reached: rs.iter().filter(|r| r.reached).count(),
                timed_out: rs.iter().filter(|r| r.timed_out).count(),
                late: rs.iter().map(|r| r.late as usize).sum(),
                iterations: Stats::of(col(&|r| r.iterations as f64)),
                ipopt_ms: Stats::of(col(&|r| r.ipopt_us / 1e3)),
                cycle_ms: Stats::of(col(&|r| r.cycle_us / 1e3)),
                overhead_percent: share(cycle - busy),
                setup_percent: share(setup),
                classes: ClassReport::split(&rs, &solvable),
                raced,
                own_won: rs.iter().filter(|r| r.warm == "own").count(),
                predictor_won: if raced > 0 { rs.iter().filter(|r| r.warm == "predictor").count() } else { 0 },
                softened: rs.iter().filter(|r| r.slack.is_some()).count(),
                max_slack: rs.iter().filter_map(|r| r.slack).fold(0.0, f64::max),
            }
        })
        .collect()
}

/// The paper's claimed mean IPOPT time reduction against the cold start, percent.
pub fn paper_claim(problem: &str) -> Option<f64> {
    match problem {
        "rover" => Some(63.0),
        "pdg" => Some(30.0),
        _ => None,
    }
}

/// The phase table: one row per phase, the speedup of mean IPOPT time and iterations
/// against `baseline` (the phase whose predictor is `cold`, if any).
pub fn phase_table(reports: &[PhaseReport], problem: &str) -> String {
    let cold = PhaseReport::find(reports, "cold");
    let mut out = format!(
        "{:<6} {:<28} {:>6} {:>5} {:>5} {:>5} {:>5} {:>5} {:>5} {:>7} {:>6} {:>6} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>7} {:>8}\n",
        "phase",
        "predictor",
        "cycles",
        "fall",
        "iter",
        "miss",
        "out",
        "late",
        "goal",
        "it mean",
        "it p50",
        "it p99",
        "ms mean",
        "ms p50",
        "ms p99",
        "ms max",
        "cyc mean",
        "cyc p50",
        "cyc p99",
        "cyc max",
        "speedup",
        "ovh %",
        "set-up %"
    );
    for r in reports {
        let speedup = cold
            .filter(|c| c.phase != r.phase)
            .map_or("-".to_string(), |c| format!("{:.0}%", 100.0 * (1.0 - r.ipopt_ms.mean / c.ipopt_ms.mean)));
        out += &format!(
            "{:<6} {:<28} {:>6} {:>5} {:>5} {:>5} {:>5} {:>5} {:>5} {:>7.1} {:>6.0} {:>6.0} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>8} {:>7.2} {:>8.1}\n",
            r.phase,
            r.label(),
            r.cycles,
            r.fallbacks,
            r.applied.iterate,
            r.missed,
            r.timed_out,
            r.late,
            r.reached,
            r.iterations.mean,
            r.iterations.p50,
            r.iterations.p99,
            r.ipopt_ms.mean,
            r.ipopt_ms.p50,
            r.ipopt_ms.p99,
            r.ipopt_ms.max,
            r.cycle_ms.mean,
            r.cycle_ms.p50,
            r.cycle_ms.p99,
            r.cycle_ms.max,
            speedup,
            r.overhead_percent,
            r.setup_percent
        );
    }
    if let Some(claim) = paper_claim(problem) {
        out += &format!(
            "speedup = 1 - mean IPOPT time / mean of the cold phase; the paper claims {claim:.0}% for {problem} \
             (against its cold start, on its own hardware)\n"
        );
    }
    for r in reports.iter().filter(|r| r.raced > 0) {
        out += &format!(
            "phase {}: {} of {} cycles solved on both of the solver's lanes; the solver's own start answered {}, \
             the predictor's {}\n",
            r.phase, r.raced, r.cycles, r.own_won, r.predictor_won
        );
    }
    for r in reports.iter().filter(|r| r.softened > 0) {
        out += &format!(
            "phase {}: {} answers violated a soft block (the elastic solve found no plan that meets it), by at most {:.3e}\n",
            r.phase, r.softened, r.max_slack
        );
    }
    for r in reports {
        let a = &r.applied;
        out += &format!(
            "phase {}: the plant moved on {} converged plans, {} feasible iterates, {} times on the rest of the last \
             plan, {} on the safe command\n",
            r.phase, a.solver, a.iterate, a.last_plan, a.stop
        );
    }
    out += "fall: solved from the solver's own cold start; iter: the plant moved on a feasible iterate of a solve \
            stopped at its budget (a new plan); miss: the plant moved without a new plan (the last plan's rest or \
            the safe command); out: the solve ran out of its time budget; late: trajectories dropped after their \
            deadline; cyc: the cycle, problem sent to trajectory received, ms; ovh %: the share of the mean cycle \
            that is neither IPOPT nor prediction (transport, waits, copies: the hops are in the stage table); \
            set-up %: the share that is IPOPT before its first iterate (set-up, the start's evaluations and \
            multipliers)\n";
    out += &format!("percentiles: {}\n", toast_shared::stats::PERCENTILE_METHOD);
    out
}

/// The phases split by kind of cycle ([`ClassReport`]), with each class's mean IPOPT
/// time and iterations against the same class of the phase whose predictor is `shift`
/// (the baseline a warm start must beat where the last plan is good), if any.
pub fn class_table(reports: &[PhaseReport]) -> String {
    let shift = PhaseReport::find(reports, "shift");
    let cold = PhaseReport::find(reports, "cold");
    let mut out = format!(
        "{:<6} {:<28} {:<15} {:>6} {:>5} {:>5} {:>5} {:>7} {:>6} {:>6} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>9} {:>9} {:>8}\n",
        "phase",
        "predictor",
        "class",
        "cycles",
        "fall",
        "iter",
        "miss",
        "it mean",
        "it p50",
        "it p99",
        "ms mean",
        "ms p50",
        "ms p99",
        "cyc p50",
        "cyc p99",
        "cyc max",
        "ms/shift",
        "it/shift",
        "it/cold"
    );
    for r in reports {
        for c in &r.classes {
            let same = |p: Option<&PhaseReport>| {
                p.filter(|s| s.phase != r.phase)
                    .and_then(|s| s.classes.iter().find(|b| b.class == c.class))
                    .map(|b| (b.ipopt_ms.mean, b.iterations.mean))
            };
            let (base, base_cold) = (same(shift), same(cold));
            let ratio = |a: f64, b: Option<f64>| b.map_or("-".to_string(), |b| format!("{:.2}x", a / b));
            out += &format!(
                "{:<6} {:<28} {:<15} {:>6} {:>5} {:>5} {:>5} {:>7.1} {:>6.0} {:>6.0} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>9} {:>9} {:>8}\n",
                r.phase,
                r.label(),
                c.class,
                c.cycles,
                c.fallbacks,
                c.iterates,
                c.missed,
                c.iterations.mean,
                c.iterations.p50,
                c.iterations.p99,
                c.ipopt_ms.mean,
                c.ipopt_ms.p50,
                c.ipopt_ms.p99,
                c.cycle_ms.p50,
                c.cycle_ms.p99,
                c.cycle_ms.max,
                ratio(c.ipopt_ms.mean, base.map(|b| b.0)),
                ratio(c.iterations.mean, base.map(|b| b.1)),
                ratio(c.iterations.mean, base_cold.map(|b| b.1)),
            );
        }
    }
    let within =
        reports.iter().flat_map(|r| &r.classes).find_map(|c| c.within).unwrap_or(toast_planner::NEAR_GOAL_DISTANCE);
    out += &format!(
        "start: a scenario's first cycle (no plan yet); event: a scenario event changed the problem; \
         steady: neither; {NEAR_GOAL_CLASS}: after the start, within {within} of the goal (the problem's near-goal distance, in its length unit; any class); \
         {SOLVABLE_CLASS} (where some are not): cycles some phase solved (any class). x/shift, x/cold: mean against the same cycles of the shift or cold phase\n"
    );
    out
}

/// The per-stage table of every process's summary.
pub fn stage_table(summaries: &[Summary]) -> String {
    let mut out = format!(
        "{:<10} {:<31} {:>9} {:>9} {:>9} {:>9} {:>9} {:>7}\n",
        "process", "stage (us)", "p50", "p90", "p99", "p99.9", "max", "count"
    );
    for s in summaries {
        for st in &s.stages {
            out += &format!(
                "{:<10} {:<31} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>7}\n",
                s.process, st.stage, st.p50_us, st.p90_us, st.p99_us, st.p999_us, st.max_us, st.count
            );
        }
    }
    out += "percentiles: HdrHistogram's (3 significant digits), of every recorded value\n";
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(phase: u32, step: u32, event: Option<&str>, iterations: u32, predictor: &str) -> CycleRecord {
        CycleRecord {
            phase,
            scenario: 0,
            step,
            seq: 0,
            answered: true,
            status: 0,
            solved: true,
            iterate: false,
            iterations,
            ipopt_us: 1e3 * f64::from(iterations),
            setup_us: 100.0,
            warm: "predictor".into(),
            warm_source: "shift".into(),
            predictor: predictor.into(),
            predictor_compute_us: 0.0,
            applied: "solver".into(),
            cost: Some(1.0),
            violation: Some(0.0),
            slack: None,
            cycle_us: 0.0,
            solver_to_simulator_us: 0.0,
            distance: Some(1.0),
            goal_distance: Some(4.0),
            near_goal_within: None,
            reached: false,
            budget_ms: 0.0,
            timed_out: false,
            late: 0,
            event: event.map(String::from),
            lane: Some(0),
            lanes: Vec::new(),
            clamped: 0,
            fault: None,
        }
    }

    #[test]
    fn a_phase_splits_into_steady_event_and_start_cycles_against_the_shift_phase() {
        let mut rs = vec![
            record(0, 0, None, 40, "shift"),
            record(0, 1, None, 4, "shift"),
            record(0, 2, Some("goal"), 30, "shift"),
            record(0, 3, Some("slip"), 10, "shift"),
            record(1, 0, None, 10, "select:m"),
            record(1, 1, None, 4, "select:m"),
            record(1, 2, Some("goal"), 15, "select:m"),
            record(1, 3, Some("slip"), 5, "select:m"),
        ];
        // The slip cycles start near the goal, and so does the first (not counted).
        for k in [0, 3, 4, 7] {
            rs[k].goal_distance = Some(2.0);
        }
        let reports = phases(&rs);
        let classes: Vec<(&str, usize, f64)> =
            reports[1].classes.iter().map(|c| (c.class.as_str(), c.cycles, c.iterations.mean)).collect();
        assert_eq!(
            classes,
            [
                ("steady", 1, 4.0),
                ("event", 2, 10.0),
                ("start", 1, 10.0),
                ("event:goal", 1, 15.0),
                ("event:slip", 1, 5.0),
                ("near-goal", 1, 5.0)
            ]
        );
        let table = class_table(&reports);
        // The select phase's event cycles take half the shift's iterations.
        let row = table.lines().find(|l| l.starts_with('1') && l.contains(" event ")).unwrap();
        assert!(row.ends_with("0.50x        -"), "{row}");
        // Older records without the field read as steady.
        let old: CycleRecord = serde_json::from_str(
            &serde_json::to_string(&record(0, 5, None, 1, "x")).unwrap().replace(",\"event\":null", ""),
        )
        .unwrap();
        assert_eq!(CycleClass::of(&old), CycleClass::Steady);
        // Every cycle solved somewhere: no solvable class.
        assert!(reports.iter().all(|r| r.classes.iter().all(|c| c.class != SOLVABLE_CLASS)));
    }

    #[test]
    fn the_shares_of_the_mean_cycle_are_set_up_and_what_is_neither_ipopt_nor_prediction() {
        // Cycles of 4 and 8 ms: IPOPT 2 and 4 ms (of them 0.1 ms set-up each), prediction
        // 1 ms each: 12 ms of cycles, 8 of them busy, 0.2 set-up.
        let mut rs = vec![record(0, 0, None, 2, "m"), record(0, 1, None, 4, "m")];
        for (r, cycle) in rs.iter_mut().zip([4e3, 8e3]) {
            (r.cycle_us, r.predictor_compute_us) = (cycle, 1e3);
        }
        let p = &phases(&rs)[0];
        assert!((p.overhead_percent - 100.0 * 4.0 / 12.0).abs() < 1e-9, "{}", p.overhead_percent);
        assert!((p.setup_percent - 100.0 * 0.2 / 12.0).abs() < 1e-9, "{}", p.setup_percent);
        assert!(phase_table(&phases(&rs), "car").contains("set-up %"));
        // Records without the field read as no set-up.
        let line = serde_json::to_string(&rs[0]).unwrap().replace(",\"setup_us\":100.0", "");
        assert_eq!(serde_json::from_str::<CycleRecord>(&line).unwrap().setup_us, 0.0);
    }

    #[test]
    fn the_near_goal_class_takes_the_problems_distance_and_older_records_the_default() {
        // At 4 from the goal: outside the default 3, inside a problem's 5.
        let mut rs =
            vec![record(0, 0, None, 40, "shift"), record(0, 1, None, 4, "shift"), record(0, 2, None, 6, "shift")];
        assert!(!rs[1].near_goal() && rs[1].near_goal_distance() == toast_planner::NEAR_GOAL_DISTANCE);
        assert!(phases(&rs)[0].classes.iter().all(|c| c.class != NEAR_GOAL_CLASS));
        assert!(
            class_table(&phases(&rs)).contains(&format!("within {} of the goal", toast_planner::NEAR_GOAL_DISTANCE))
        );
        for r in &mut rs {
            r.near_goal_within = Some(5.0);
        }
        let reports = phases(&rs);
        let near = reports[0].classes.iter().find(|c| c.class == NEAR_GOAL_CLASS).unwrap();
        assert_eq!((near.cycles, near.iterations.mean, near.within), (2, 5.0, Some(5.0)));
        assert!(class_table(&reports).contains("within 5 of the goal"), "{}", class_table(&reports));
        // The record carries it; a record without the field reads as the default.
        let line = serde_json::to_string(&rs[1]).unwrap();
        assert!(line.contains("\"near_goal_within\":5.0"), "{line}");
        let old: CycleRecord = serde_json::from_str(&line.replace(",\"near_goal_within\":5.0", "")).unwrap();
        assert_eq!(old.near_goal_within, None);
    }

    #[test]
    fn cycles_no_phase_solved_are_split_off_and_one_phase_solving_counts() {
        let mut rs = vec![
            record(0, 0, None, 40, "shift"),
            record(0, 1, None, 3000, "shift"),
            record(0, 2, None, 3000, "shift"),
            record(1, 0, None, 10, "select:m"),
            record(1, 1, None, 20, "select:m"),
            record(1, 2, None, 3000, "select:m"),
        ];
        // Step 2 no phase solved; step 1 only the select phase did.
        for k in [1, 2, 5] {
            rs[k].solved = false;
        }
        let reports = phases(&rs);
        let solvable = |p: usize| reports[p].classes.iter().find(|c| c.class == SOLVABLE_CLASS).unwrap();
        assert_eq!((solvable(0).cycles, solvable(0).iterations.mean), (2, 1520.0));
        assert_eq!((solvable(1).cycles, solvable(1).iterations.mean), (2, 15.0));
        let table = class_table(&reports);
        let row = table.lines().find(|l| l.starts_with('1') && l.contains(" solvable ")).unwrap();
        assert!(row.contains(" 0.01x "), "{row}");
    }
}
