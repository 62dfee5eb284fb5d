//! The receding-horizon loop of one scenario at a time, without IPC: what problem to
//! send, what to do with the trajectory that answers it (or with none), how the plant
//! moves. The adapter in [`crate::run`] only carries its messages and keeps the time.

use crate::plant::Plant;
use crate::record::{CycleRecord, LaneRecord};
use toast_planner::{EventSchedule, Mission, Nlp, Ocp, ProblemSettings, Sampler, SolveStatus};
use toast_shared::msg::{Dims, ProblemMut, TrajectoryRef};
use toast_shared::{LaneState, PointKind, WarmSource, WarmUsed, read_name};

/// The status of a cycle without a trajectory.
pub const NO_STATUS: i32 = i32::MIN;

/// Seed offset of the process noise, so that noise and scenario draws never share a
/// stream.
const NOISE_SEED: u64 = 0x05ee_d0f1_015e;

/// Seed offset of the scenario events, their own stream: the same draws in every phase
/// of an A/B run, whatever the predictor.
const EVENT_SEED: u64 = 0x0e7e_0175_eed5;

/// Why a closed loop cannot be set up.
#[derive(Debug, thiserror::Error)]
pub enum LoopError {
    /// The problem cannot be transcribed, lacks what the loop is asked to do, or rejects
    /// a state.
    #[error("{0}")]
    Problem(String),
}

/// The plan being followed: the last good trajectory (its buffer allocated once) and how
/// many of its controls were applied (`None`: no plan yet in this scenario).
struct Plan {
    w: Vec<f64>,
    used: Option<usize>,
}

/// The simulated plant in closed loop with whatever answers its problems.
///
/// Each cycle: [`problem`](Self::problem) writes the current state into `theta` and the
/// message; [`apply`](Self::apply) takes the trajectory of that cycle, if one came in
/// time, applies its first control (without one: the next control of the last good plan,
/// else the problem's safe command), steps the dynamics, adds process noise and returns
/// the cycle's record. Converged trajectories become the plan, and so do the feasible
/// iterates of solves stopped at their budget ([`PointKind::FeasibleIterate`], within
/// the problem's [`iterate_tolerance`](Mission::iterate_tolerance)); other answers leave
/// the last plan in place.
///
/// Scenario events ([`with_events`](Self::with_events)) change the problem at the
/// cycles of their schedule, before it is sent: the record of that cycle names them.
///
/// What the loop asks of the problem beyond its NLP is its [`Mission`]; a problem without
/// one runs with the defaults [`Mission`] documents (no distance, no arrival, the zero
/// command clipped to the bounds, neither noise nor events).
pub struct ClosedLoop<P: Ocp> {
    nlp: Nlp<P>,
    dims: Dims,
    plant: Plant,
    seed: u64,
    u_lo: Vec<f64>,
    u_hi: Vec<f64>,
    theta: Vec<f64>,
    z: Vec<f64>,
    next: Vec<f64>,
    u: Vec<f64>,
    plan: Plan,
    /// The violation within which a feasible iterate is followed ([`Nlp::iterate_tolerance`]).
    tolerance: f64,
    noise: Sampler,
    /// The scheduled events, as names of the problem's events, in its order.
    events: Vec<&'static str>,
    schedule: EventSchedule,
    starts: Vec<Vec<f64>>,
    event_rng: Sampler,
    /// The names of the events that changed this cycle's problem (empty: none).
    event: String,
    plan_states: Vec<f64>,
    phase: u32,
    scenario: u32,
    step: u32,
    reached: bool,
    /// The scenario was stopped by a fault of the plant.
    halted: bool,
}

impl<P: Ocp> ClosedLoop<P> {
    /// A loop over `problem`'s scenarios (built with `settings`): scenario `i` starts
    /// from its sampled instance `i` of `seed`. Refuses noise where the problem gives no
    /// scale of its states ([`Mission::state_scale`]).
    pub fn new(problem: P, settings: &ProblemSettings, seed: u64, plant: Plant) -> Result<Self, LoopError> {
        let nlp = Nlp::new(problem).map_err(|e| LoopError::Problem(e.to_string()))?;
        let layout = nlp.layout();
        let dims = Dims::new(nlp.problem().name(), settings.iter(), nlp.n_theta(), nlp.n_w(), nlp.n_g());
        let scale = nlp.problem().mission().map_or(0, |m| m.state_scale().len());
        if plant.noise > 0.0 && scale != layout.nx {
            return Err(LoopError::Problem(format!(
                "{} gives no scale of its states (Mission::state_scale), which process noise needs",
                nlp.problem().name()
            )));
        }
        let (lower, upper) = nlp.w_bounds();
        let (u_lo, u_hi) = (lower[layout.controls(0)].to_vec(), upper[layout.controls(0)].to_vec());
        Ok(Self {
            dims,
            plant,
            seed,
            u_lo,
            u_hi,
            theta: vec![0.0; nlp.n_theta()],
            z: vec![0.0; layout.nx],
            next: vec![0.0; layout.nx],
            u: vec![0.0; layout.nu],
            plan: Plan { w: vec![0.0; nlp.n_w()], used: None },
            tolerance: nlp.iterate_tolerance(),
            noise: Sampler::for_sample(seed ^ NOISE_SEED, 0),
            events: Vec::new(),
            schedule: EventSchedule::none(),
            starts: Vec::new(),
            event_rng: Sampler::for_sample(seed ^ EVENT_SEED, 0),
            event: String::new(),
            plan_states: Vec::with_capacity(nlp.n_w()),
            phase: 0,
            scenario: 0,
            step: 0,
            reached: false,
            halted: false,
            nlp,
        })
    }

    /// The same loop with scenario events on `schedule`; refuses events the problem
    /// does not have.
    pub fn with_events(mut self, schedule: EventSchedule) -> Result<Self, LoopError> {
        let problem = self.nlp.problem();
        let declared = problem.mission().map_or(&[][..], |m| m.events());
        if let Some(e) = schedule.events().find(|e| !declared.iter().any(|d| d.name == *e)) {
            let names: Vec<&str> = declared.iter().map(|e| e.name).collect();
            let has = if names.is_empty() { "none".into() } else { names.join(", ") };
            return Err(LoopError::Problem(format!("{} has no `{e}` event (it has {has})", problem.name())));
        }
        self.events = declared.iter().map(|d| d.name).filter(|n| schedule.period(n) > 0).collect();
        self.schedule = schedule;
        Ok(self)
    }

    /// The same loop with scenario `i` starting from `starts[i]` (past the list: from
    /// its sampled instance); refuses an instance the problem refuses.
    pub fn with_starts(mut self, starts: Vec<Vec<f64>>) -> Result<Self, LoopError> {
        for (i, theta) in starts.iter().enumerate() {
            self.nlp.check_theta(theta).map_err(|e| LoopError::Problem(format!("start {i}: {e}")))?;
        }
        self.starts = starts;
        Ok(self)
    }

    /// The message sizes of this problem.
    pub fn dims(&self) -> &Dims {
        &self.dims
    }

    /// Starts scenario `scenario` of phase `phase` from its initial instance, with no plan.
    pub fn start(&mut self, phase: u32, scenario: u32) {
        self.theta = match self.starts.get(scenario as usize) {
            Some(theta) => theta.clone(),
            None => self.nlp.problem().sample_theta(&mut Sampler::for_sample(self.seed, scenario as u64)),
        };
        self.noise = Sampler::for_sample(self.seed ^ NOISE_SEED, scenario as u64);
        self.event_rng = Sampler::for_sample(self.seed ^ EVENT_SEED, scenario as u64);
        let nx = self.z.len();
        self.z.copy_from_slice(&self.theta[..nx]);
        self.plan.used = None;
        (self.phase, self.scenario, self.step, self.reached, self.halted) = (phase, scenario, 0, false, false);
    }

    /// The problem's name (`"rover"`, `"pdg"`).
    pub fn problem_name(&self) -> &'static str {
        self.nlp.problem().name()
    }

    fn mission(&self) -> Option<&dyn Mission> {
        self.nlp.problem().mission()
    }

    /// MPC steps taken in this scenario.
    pub fn step(&self) -> u32 {
        self.step
    }

    /// Whether the plant has arrived at the goal ([`Mission::arrived`]), or its scenario
    /// was stopped by a fault ([`CycleRecord::fault`]): either way the scenario is over.
    pub fn reached(&self) -> bool {
        self.reached || self.halted
    }

    /// The command without a plan: the problem's safe command, or zero.
    fn safe_command(&mut self) {
        match self.nlp.problem().mission() {
            Some(m) => m.safe_control(&self.theta, &self.z, &mut self.u),
            None => self.u.fill(0.0),
        }
    }

    /// The current instance: `theta` with the plant's state as its initial state.
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    /// The names of the events that changed this cycle's problem, `+`-joined (empty:
    /// none).
    pub fn event(&self) -> &str {
        &self.event
    }

    /// Writes this cycle's problem into `m` (all but its run and send time) with
    /// sequence `seq`, after the events due at this step.
    pub fn problem(&mut self, seq: u64, m: ProblemMut<'_>) {
        let nx = self.z.len();
        self.event.clear();
        if self.events.iter().any(|e| self.schedule.is_due(e, self.step)) {
            let layout = self.nlp.layout();
            self.plan_states.clear();
            if let Some(k) = self.plan.used.filter(|&k| k < layout.nodes) {
                for t in k..layout.nodes {
                    self.plan_states.extend_from_slice(&self.plan.w[layout.states(t)]);
                }
            }
            for &e in self.events.iter().filter(|e| self.schedule.is_due(e, self.step)) {
                let Some(mission) = self.nlp.problem().mission() else { break };
                if mission.apply_event(e, &mut self.event_rng, &self.plan_states, &mut self.theta, &mut self.z) {
                    if !self.event.is_empty() {
                        self.event.push('+');
                    }
                    self.event.push_str(e);
                }
            }
        }
        self.theta[..nx].copy_from_slice(&self.z);
        m.header.seq = seq;
        m.header.mpc_step = self.step;
        m.header.scenario = self.scenario;
        m.theta.copy_from_slice(&self.theta);
    }

    /// Closes cycle `seq` with `answer`, the checked trajectory of that cycle (`None`: none
    /// came in time, or it was refused): moves the plant one step and returns the
    /// record (its latency fields are the adapter's to fill).
    pub fn apply(&mut self, seq: u64, answer: Option<&TrajectoryRef<'_>>) -> Result<CycleRecord, LoopError> {
        let mut rec = CycleRecord {
            phase: self.phase,
            scenario: self.scenario,
            step: self.step,
            seq,
            answered: false,
            status: NO_STATUS,
            solved: false,
            iterate: false,
            iterations: 0,
            ipopt_us: 0.0,
            setup_us: 0.0,
            warm: "none".into(),
            warm_source: "none".into(),
            predictor: String::new(),
            predictor_compute_us: 0.0,
            applied: "stop".into(),
            cost: None,
            violation: None,
            slack: None,
            cycle_us: 0.0,
            solver_to_simulator_us: 0.0,
            distance: None,
            goal_distance: self.mission().map(|m| m.goal_distance(&self.theta, &self.z)),
            near_goal_within: self.mission().map(|m| m.near_goal_distance()),
            reached: false,
            budget_ms: 0.0,
            timed_out: false,
            late: 0,
            event: (!self.event.is_empty()).then(|| self.event.clone()),
            lane: None,
            lanes: Vec::new(),
            clamped: 0,
            fault: None,
        };
        if let Some(a) = answer {
            let t = a.header;
            rec.answered = true;
            rec.status = t.status;
            rec.solved = SolveStatus::code_is_success(t.status);
            rec.iterations = t.iterations;
            rec.ipopt_us = t.ipopt_ns as f64 / 1e3;
            rec.setup_us = f64::from(t.setup_us);
            rec.warm = WarmUsed::from_code(t.warm).map_or("?", |w| w.name()).into();
            rec.warm_source = WarmSource::from_code(t.warm_source).map_or("none", |w| w.name()).into();
            rec.predictor = read_name(&t.predictor).into();
            rec.predictor_compute_us = t.predictor_compute_ns as f64 / 1e3;
            rec.cost = Some(t.cost);
            rec.violation = Some(t.violation).filter(|v| v.is_finite());
            rec.slack = Some(t.slack).filter(|&s| s > self.tolerance && s.is_finite());
            rec.budget_ms = f64::from(t.budget_us) / 1e3;
            rec.timed_out = SolveStatus::from_code(t.status).is_out_of_time();
            rec.lane = Some(t.lane);
            let ran: Vec<LaneRecord> = t
                .lanes
                .iter()
                .enumerate()
                .filter(|(_, l)| l.state != LaneState::Idle as u32)
                .map(|(k, l)| LaneRecord {
                    lane: k as u32,
                    source: WarmSource::from_code(l.source).map_or("none", |s| s.name()).into(),
                    state: LaneState::from_code(l.state).map_or("?", |s| s.name()).into(),
                    iterations: l.iterations,
                    ipopt_us: f64::from(l.us),
                })
                .collect();
            if ran.len() > 1 {
                rec.lanes = ran;
            }
            // A solve stopped at its budget with a point feasible enough: a new plan.
            rec.iterate = !rec.solved
                && PointKind::from_code(t.point) == Some(PointKind::FeasibleIterate)
                && t.violation <= self.tolerance;
            if rec.solved || rec.iterate {
                self.plan.w.copy_from_slice(a.w);
                self.plan.used = Some(0);
            }
        }
        let layout = self.nlp.layout();
        match self.plan.used {
            Some(k) if k < layout.intervals() => {
                self.u.copy_from_slice(&self.plan.w[layout.controls(k)]);
                rec.applied = match (rec.solved, rec.iterate) {
                    (true, _) => "solver",
                    (false, true) => "iterate",
                    _ => "last-plan",
                }
                .into();
                self.plan.used = Some(k + 1);
            }
            _ => {
                self.safe_command();
                rec.applied = "stop".into();
            }
        }
        // Limits at the actuator: no command outside its bounds, none not finite.
        if self.u.iter().any(|u| !u.is_finite()) {
            self.safe_command();
            rec.applied = "stop".into();
        }
        for ((u, lo), hi) in self.u.iter_mut().zip(&self.u_lo).zip(&self.u_hi) {
            let c = u.clamp(*lo, *hi);
            rec.clamped += u32::from(c != *u);
            *u = c;
        }
        self.nlp.set_theta(&self.theta).map_err(|e| LoopError::Problem(e.to_string()))?;
        self.nlp.step(&self.z, &self.u, &mut self.next);
        self.z.copy_from_slice(&self.next);
        if let Some(m) = self.nlp.problem().mission() {
            self.plant.disturb(&mut self.noise, m.state_scale(), &mut self.z);
        }
        // A state no problem can start from stops the scenario, recorded; the run goes on.
        if let Some(why) = self.nlp.state_outside_bounds(&self.z) {
            rec.fault = Some(format!("the plant stopped: {why}"));
            self.halted = true;
        }
        if let Some(m) = self.nlp.problem().mission()
            && rec.fault.is_none()
        {
            rec.distance = Some(m.goal_distance(&self.theta, &self.z));
            self.reached = m.arrived(&self.theta, &self.z);
        }
        rec.reached = self.reached;
        self.step += 1;
        Ok(rec)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use toast_planner::{Pdg, Rover};
    use toast_shared::msg::Owned;
    use toast_shared::{ProblemHeader, TrajectoryHeader};

    fn trajectory<P: Ocp>(lp: &ClosedLoop<P>, w: &[f64], status: i32) -> Owned<TrajectoryHeader> {
        let mut t: Owned<TrajectoryHeader> = Owned::default();
        let v = t.view_mut(&lp.dims);
        (v.header.status, v.header.iterations, v.header.warm) = (status, 7, WarmUsed::Predictor as u32);
        v.w.copy_from_slice(w);
        t
    }

    /// Poses cycle `seq`'s problem into `m`.
    fn pose<P: Ocp>(lp: &mut ClosedLoop<P>, seq: u64, m: &mut Owned<ProblemHeader>) {
        let dims = lp.dims;
        lp.problem(seq, m.view_mut(&dims));
    }

    fn answer<P: Ocp>(lp: &mut ClosedLoop<P>, seq: u64, t: &Owned<TrajectoryHeader>) -> CycleRecord {
        let dims = lp.dims;
        lp.apply(seq, Some(&t.view(&dims).unwrap())).unwrap()
    }

    fn rover() -> ProblemSettings {
        ProblemSettings::parse(&["r_dist=0.075"]).unwrap()
    }

    fn none() -> ProblemSettings {
        ProblemSettings::new()
    }

    #[test]
    fn a_converged_plan_is_followed_then_its_rest_then_the_safe_command() {
        let mut lp = ClosedLoop::new(Rover::default(), &rover(), 3, Plant { noise: 0.0 }).unwrap();
        lp.start(0, 1);
        let mut m: Owned<ProblemHeader> = Owned::default();
        pose(&mut lp, 1, &mut m);
        let theta = lp.theta().to_vec();
        assert_eq!(m.numbers, theta);
        // The cold start as a "solved" plan: the plant applies its controls in order.
        let mut w = vec![0.0; lp.dims.n_w];
        lp.nlp.problem().cold_start(&theta, &mut w);
        let layout = lp.nlp.layout();
        for (k, u) in [[0.1, 0.2], [0.3, -0.2]].iter().enumerate() {
            w[layout.controls(k)].copy_from_slice(u);
        }
        let t = trajectory(&lp, &w, 0);
        let rec = answer(&mut lp, 1, &t);
        assert_eq!((rec.applied.as_str(), rec.solved, rec.iterations, rec.step), ("solver", true, 7, 0));
        assert_eq!(lp.u, [0.1, 0.2]);
        // No answer: the plan's next control; a failed solve: still the plan.
        pose(&mut lp, 2, &mut m);
        let rec = lp.apply(2, None).unwrap();
        assert_eq!((rec.applied.as_str(), rec.answered, rec.status), ("last-plan", false, NO_STATUS));
        assert_eq!(lp.u, [0.3, -0.2]);
        pose(&mut lp, 3, &mut m);
        let t = trajectory(&lp, &vec![9.0; lp.dims.n_w], -1);
        let rec = answer(&mut lp, 3, &t);
        assert_eq!((rec.applied.as_str(), rec.solved), ("last-plan", false));
        assert_ne!(lp.u[0], 9.0);
        // A new scenario forgets the plan: the safe command (brake, holding the steering).
        lp.start(0, 2);
        pose(&mut lp, 4, &mut m);
        let rec = lp.apply(4, None).unwrap();
        assert_eq!(rec.applied, "stop");
        assert_eq!(lp.u[0], lp.theta()[3]);
    }

    #[test]
    fn a_plan_that_used_the_soft_blocks_slack_is_followed_and_counted() {
        let mut lp = ClosedLoop::new(Rover::default(), &rover(), 3, Plant { noise: 0.0 }).unwrap();
        lp.start(0, 1);
        let mut m: Owned<ProblemHeader> = Owned::default();
        let mut w = vec![0.0; lp.dims.n_w];
        lp.nlp.problem().cold_start(lp.theta(), &mut w);
        let mut records = Vec::new();
        // Slack within the iterate tolerance is no slack; beyond it, the record says how much.
        for (seq, slack) in [(1, 0.0), (2, 1e-6), (3, 3e-4)] {
            pose(&mut lp, seq, &mut m);
            let mut t = trajectory(&lp, &w, SolveStatus::SolveSucceeded.code());
            t.header.slack = slack;
            let rec = answer(&mut lp, seq, &t);
            assert_eq!(rec.applied, "solver", "a converged elastic plan is a plan");
            assert_eq!(rec.slack, (slack > lp.tolerance).then_some(slack));
            records.push(rec);
        }
        let reports = crate::record::phases(&records);
        assert_eq!((reports[0].softened, reports[0].max_slack), (1, 3e-4));
        let table = crate::record::phase_table(&reports, "rover");
        assert!(table.contains("phase 0: 1 answers violated a soft block"), "{table}");
    }

    #[test]
    fn a_feasible_iterate_at_the_budget_is_a_new_plan_and_the_report_counts_each_kind() {
        let mut lp = ClosedLoop::new(Rover::default(), &rover(), 3, Plant { noise: 0.0 }).unwrap();
        lp.start(0, 1);
        let mut m: Owned<ProblemHeader> = Owned::default();
        pose(&mut lp, 1, &mut m);
        let layout = lp.nlp.layout();
        let mut cold = vec![0.0; lp.dims.n_w];
        lp.nlp.problem().cold_start(lp.theta(), &mut cold);
        let plan = |u: [f64; 2]| {
            let mut w = cold.clone();
            for k in 0..layout.intervals() {
                w[layout.controls(k)].copy_from_slice(&u);
            }
            w
        };
        let tol = toast_planner::ITERATE_TOLERANCE;
        assert_eq!(lp.tolerance, tol, "the rover's own");
        // A solve stopped at its budget (Maximum_WallTime_Exceeded) with its point marked.
        let at_budget = |lp: &ClosedLoop<Rover>, u, point: PointKind, violation: f64| {
            let mut t = trajectory(lp, &plan(u), SolveStatus::MaximumWallTimeExceeded.code());
            (t.header.point, t.header.violation) = (point as u32, violation);
            t
        };
        let mut recs = Vec::new();
        let t = trajectory(&lp, &plan([0.1, 0.2]), 0);
        recs.push(answer(&mut lp, 1, &t));
        assert_eq!((recs[0].applied.as_str(), recs[0].iterate), ("solver", false));
        // A feasible iterate: followed from its first control, recorded as such.
        pose(&mut lp, 2, &mut m);
        let t = at_budget(&lp, [0.3, -0.1], PointKind::FeasibleIterate, tol / 2.0);
        let rec = answer(&mut lp, 2, &t);
        assert_eq!((rec.applied.as_str(), rec.solved, rec.iterate, rec.timed_out), ("iterate", false, true, true));
        assert_eq!((rec.violation, lp.u.as_slice()), (Some(tol / 2.0), &[0.3, -0.1][..]));
        recs.push(rec);
        // Marked but beyond the problem's tolerance, or within it but unmarked: no plan;
        // the rest of the iterate's plan moves the plant.
        for (seq, point, violation) in [(3, PointKind::FeasibleIterate, 2.0 * tol), (4, PointKind::Final, 0.0)] {
            pose(&mut lp, seq, &mut m);
            let t = at_budget(&lp, [9.0, 9.0], point, violation);
            let rec = answer(&mut lp, seq, &t);
            assert_eq!((rec.applied.as_str(), rec.iterate), ("last-plan", false), "{point:?} {violation}");
            assert_eq!(lp.u, [0.3, -0.1]);
            recs.push(rec);
        }
        pose(&mut lp, 5, &mut m);
        recs.push(lp.apply(5, None).unwrap());
        assert_eq!((recs[4].applied.as_str(), recs[4].violation), ("last-plan", None));
        let reports = crate::record::phases(&recs);
        let a = reports[0].applied;
        assert_eq!((a.solver, a.iterate, a.last_plan, a.stop), (1, 1, 3, 0));
        assert_eq!(reports[0].missed, 3, "a feasible iterate is no miss");
        let table = crate::record::phase_table(&reports, "rover");
        assert!(
            table.contains("1 converged plans, 1 feasible iterates, 3 times on the rest of the last plan"),
            "{table}"
        );
    }

    #[test]
    fn the_lander_holds_its_weight_and_the_rover_arrives_at_its_goal() {
        let mut lp = ClosedLoop::new(Pdg::default(), &none(), 0, Plant { noise: 0.0 }).unwrap();
        lp.start(0, 0);
        let mut m: Owned<ProblemHeader> = Owned::default();
        pose(&mut lp, 1, &mut m);
        let mass = lp.theta()[6];
        lp.apply(1, None).unwrap();
        assert_eq!(lp.u[..2], [0.0, 0.0]);
        assert!((lp.u[2] - mass * Pdg::default().params.gravity).abs() < 1e-9);

        let mut lp = ClosedLoop::new(Rover::default(), &rover(), 0, Plant { noise: 0.0 }).unwrap();
        lp.start(0, 0);
        let goal = [lp.theta()[6], lp.theta()[7]];
        lp.z[..2].copy_from_slice(&goal);
        lp.z[4] = 0.0;
        pose(&mut lp, 1, &mut m);
        let rec = lp.apply(1, None).unwrap();
        assert!(rec.reached && lp.reached() && rec.distance.unwrap() < 1e-9);
    }

    #[test]
    fn events_change_the_problem_on_schedule_the_same_in_every_phase() {
        let schedule: EventSchedule = "goal=3,slip=4".parse().unwrap();
        let mut lp = ClosedLoop::new(Rover::default(), &rover(), 2, Plant { noise: 0.0 })
            .unwrap()
            .with_events(schedule)
            .unwrap();
        let mut m: Owned<ProblemHeader> = Owned::default();
        let mut run = |lp: &mut ClosedLoop<Rover>, phase: u32| {
            lp.start(phase, 1);
            let mut seen = Vec::new();
            for seq in 0..9 {
                pose(lp, seq, &mut m);
                let before = lp.theta().to_vec();
                let rec = lp.apply(seq, None).unwrap();
                seen.push((rec.event.clone(), before));
            }
            seen
        };
        let a = run(&mut lp, 0);
        let events: Vec<Option<&str>> = a.iter().map(|(e, _)| e.as_deref()).collect();
        let (g, s) = (Some("goal"), Some("slip"));
        assert_eq!(events, [None, None, None, g, s, None, g, None, s]);
        // A goal event moves the goal; a slip moves the rover, not the goal.
        assert_ne!(a[3].1[6..9], a[2].1[6..9]);
        assert_eq!(a[4].1[6..9], a[3].1[6..9]);
        assert!((a[4].1[0] - a[3].1[0]).hypot(a[4].1[1] - a[3].1[1]) > 0.04);
        // Phase 1 sees the same events with the same draws.
        assert_eq!(run(&mut lp, 1), a);
        // A lander has no goal event; starts are checked.
        let pdg = ClosedLoop::new(Pdg::default(), &none(), 0, Plant { noise: 0.0 }).unwrap();
        let e = pdg.with_events("goal=5".parse().unwrap()).err().unwrap();
        assert_eq!(e.to_string(), "pdg has no `goal` event (it has divert, kick)");
        let pdg = ClosedLoop::new(Pdg::default(), &none(), 0, Plant { noise: 0.0 }).unwrap();
        assert!(pdg.with_starts(vec![vec![f64::NAN; 7]]).is_err());
        let start = vec![100.0, 0.0, 1000.0, 0.0, 0.0, -20.0, 3000.0];
        let mut pdg = ClosedLoop::new(Pdg::default(), &none(), 0, Plant { noise: 0.0 })
            .unwrap()
            .with_starts(vec![start.clone()])
            .unwrap();
        pdg.start(0, 0);
        assert_eq!(pdg.theta(), &start[..]);
    }

    #[test]
    fn an_obstacle_appears_on_the_plan_ahead() {
        let rover = Rover::default();
        let mut theta = rover.sample_theta(&mut Sampler::for_sample(0, 0));
        let mut z = theta[..6].to_vec();
        (z[0], z[1], z[2]) = (0.0, 0.0, 0.0);
        (theta[6], theta[7]) = (4.0, 0.0);
        // A straight plan along x, 0.1 m a node.
        let plan: Vec<f64> = (0..30).flat_map(|t| [0.1 * t as f64, 0.0, 0.0, 0.0, 0.1, 0.0]).collect();
        let before = theta.clone();
        assert!(toast_planner::Mission::apply_event(
            &rover,
            "obstacle",
            &mut Sampler::for_sample(1, 0),
            &plan,
            &mut theta,
            &mut z
        ));
        let moved: Vec<usize> = (0..5).filter(|&i| theta[9 + 2 * i] != before[9 + 2 * i]).collect();
        assert_eq!(moved.len(), 1);
        let (ox, oy) = (theta[9 + 2 * moved[0]], theta[10 + 2 * moved[0]]);
        assert!((0.3..=1.2).contains(&ox) && oy.abs() <= 0.05, "{ox} {oy}");
    }

    #[test]
    fn noise_is_seeded_per_scenario_and_scaled_by_the_problem() {
        let run = |noise: f64| {
            let mut lp = ClosedLoop::new(Pdg::default(), &none(), 5, Plant { noise }).unwrap();
            lp.start(0, 2);
            let mut m: Owned<ProblemHeader> = Owned::default();
            pose(&mut lp, 1, &mut m);
            lp.apply(1, None).unwrap();
            lp.z.clone()
        };
        let (quiet, a, b) = (run(0.0), run(0.01), run(0.01));
        assert_eq!(a, b);
        assert_ne!(a, quiet);
        // The mass has no noise scale: only the dynamics move it.
        assert_eq!(a[6], quiet[6]);
    }
}
