//! The solver process's policy, without IPC: what each problem is solved from, on which
//! lane, and what is answered. The `serve` command carries the messages.
//!
//! Two lanes, each an IPOPT of its own on a thread of its own (solves with faer run
//! concurrently; the FFI's invariant 5):
//! - the **own lane**, on the caller's thread, solves from the solver's own start: the
//!   shift of its last converged answer to the cycle before (prepared as soon as that
//!   answer went out, off the critical path), or the cold start;
//! - the **predictor's lane**, on a thread of its own, solves from each warm start the
//!   predictor sends the moment it arrives ([`Inbox`]).
//!
//! A predictor that asks for a race ([`warm_flags::RACE`]: the portfolio) has both start
//! at once: the first lane to converge answers ([`Outbox`]) and the other stops at its
//! next iteration. Otherwise the own lane waits for the predictor's lane, at most half
//! the problem's budget and the warm-start deadline, and solves from the cold start only
//! if no warm start came (a late one still races it). No solve outlives the problem's
//! budget, and one that reaches it answers with its best feasible iterate where it has
//! one; a problem the planner finds infeasible without solving is answered at once.

use crate::{Interrupt, Solution, SolveStatus, Solver, SolverError, SolverOptions, WarmStart};
use crossbeam_channel::{Receiver, RecvTimeoutError, Sender};
use parking_lot::Mutex;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use thiserror::Error;
use toast_planner::{Nlp, Ocp, ProblemSettings};
use toast_shared::msg::{Dims, LANES, Malformed, Owned, ProblemRef, TrajectoryMut, WarmStartRef};
use toast_shared::{
    LaneReport, LaneState, NAME_LEN, PointKind, ProblemHeader, WarmSource, WarmStartHeader, WarmUsed, warm_flags,
};

/// The own lane's index in [`LaneReport`]s.
pub const OWN_LANE: usize = 0;
/// The predictor's lane's index.
pub const PREDICTOR_LANE: usize = 1;

/// One answer, as a lane hands it to the [`Outbox`]: everything of the trajectory but the
/// process's clock readings of receipt and send.
#[derive(Debug)]
pub struct Answer<'a> {
    /// The problem answered.
    pub problem: &'a ProblemHeader,
    /// The solve (for a screened problem: no solve, `status` says so).
    pub solution: Option<&'a Solution>,
    /// How it ended.
    pub status: SolveStatus,
    /// The lane whose solve it is.
    pub lane: usize,
    /// What it started from.
    pub used: WarmUsed,
    /// Its start's source.
    pub source: Option<WarmSource>,
    /// The warm start's header, where the predictor's lane answers.
    pub warm: Option<&'a WarmStartHeader>,
    /// The predictor serving the solver (its announcement's or last warm start's name),
    /// named where the own lane answers: a record always names its phase's predictor.
    pub serving: [u8; NAME_LEN],
    /// Clock reading (the shared clock) when the warm start was taken, 0 if none.
    pub warm_received_ns: u64,
    /// The solve's budget.
    pub budget: Option<Duration>,
    /// What every lane did, at the time of the answer.
    pub lanes: [LaneReport; LANES],
}

impl Answer<'_> {
    /// Writes the trajectory of this answer into `t`: everything but the process's clock
    /// readings (`problem_received_ns`, `warm_received_ns` is the lane's, `sent_ns`, and
    /// `wait_ns`).
    pub fn write(&self, t: TrajectoryMut<'_>) {
        let (p, h) = (self.problem, t.header);
        (h.run, h.seq, h.problem_sent_ns) = (p.run, p.seq, p.sent_ns);
        h.warm = self.used as u32;
        h.lane = self.lane as u32;
        h.budget_us = self.budget.map_or(0, |b| u32::try_from(b.as_micros()).unwrap_or(u32::MAX));
        h.warm_source = self.source.map_or(0, |s| s as u32);
        h.lanes = self.lanes;
        match self.warm {
            Some(w) => {
                (h.warm_sent_ns, h.warm_received_ns, h.predictor_compute_ns) =
                    (w.sent_ns, self.warm_received_ns, w.compute_ns);
                h.predictor = w.predictor;
            }
            None => {
                (h.warm_sent_ns, h.warm_received_ns, h.predictor_compute_ns) = (0, 0, 0);
                h.predictor = self.serving;
            }
        }
        h.status = self.status.code();
        match self.solution {
            Some(s) => {
                (h.cost, h.iterations, h.ipopt_ns) = (s.cost, s.iterations as u32, s.solve_time.as_nanos() as u64);
                h.violation = if s.violation.is_nan() { f64::INFINITY } else { s.violation };
                h.point = point_kind(s) as u32;
                h.setup_us = u32::try_from(s.work.setup.as_micros()).unwrap_or(u32::MAX);
                h.slack = if s.slack.is_nan() { f64::INFINITY } else { s.slack };
                t.w.copy_from_slice(&s.w);
                t.lambda.copy_from_slice(&s.lambda);
                t.nu.copy_from_slice(&s.nu);
            }
            None => {
                (h.cost, h.iterations, h.ipopt_ns) = (0.0, 0, 0);
                (h.violation, h.point, h.setup_us, h.slack) = (f64::INFINITY, PointKind::Final as u32, 0, 0.0);
            }
        }
    }
}

/// What the point of `s` is on the wire.
fn point_kind(s: &Solution) -> PointKind {
    if s.feasible_iterate.is_some() { PointKind::FeasibleIterate } else { PointKind::Final }
}

/// Where answers go: the adapter's trajectory publisher. Called from either lane's thread.
pub trait Outbox: Send + Sync {
    /// Sends `answer`; an error is the transport's.
    fn send(&self, answer: &Answer<'_>) -> Result<(), String>;
}

/// Where the predictor's warm starts come from: the adapter's subscriber, read by the
/// predictor's lane only.
pub trait Inbox: Send {
    /// Waits at most `timeout` for the next warm start and hands its header and numbers to
    /// `take` (in place, in shared memory); `Ok(false)` when none came.
    fn next(&mut self, timeout: Duration, take: &mut dyn FnMut(&WarmStartHeader, &[f64])) -> Result<bool, String>;
}

/// Wakes the predictor's lane from its wait on the [`Inbox`] (the adapter notifies the
/// warm-start event the lane waits on): a warm start that came before its problem is
/// judged the moment the problem opens.
pub type Waker = Box<dyn Fn() + Send + Sync>;

/// How one problem was answered, for the process's tallies and latency table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Answered {
    /// The answering lane.
    pub lane: usize,
    /// What the answer started from.
    pub used: WarmUsed,
    /// How it ended.
    pub status: SolveStatus,
    /// IPOPT's wall time of the answering solve, nanoseconds (0 if none ran).
    pub ipopt_ns: u64,
    /// Whether the problem was a race.
    pub raced: bool,
    /// Time spent waiting for the predictor's warm start before solving cold, ns.
    pub waited_ns: u64,
    /// The answer is a solve's feasible iterate at its budget ([`PointKind::FeasibleIterate`]).
    pub iterate: bool,
}

/// Why a [`SolveServer`] cannot be built, or stopped.
#[derive(Debug, Error)]
pub enum ServeError {
    /// IPOPT could not be set up for the problem.
    #[error(transparent)]
    Solver(#[from] SolverError),
    /// A lane's thread could not be started or died.
    #[error("lane: {0}")]
    Lane(String),
    /// The outbox failed.
    #[error("sending: {0}")]
    Send(String),
}

/// The problem being solved, as the predictor's lane needs it to judge a warm start.
#[derive(Debug, Clone, Default)]
struct Current {
    /// Job number (one per problem; 0: none yet).
    job: u64,
    /// Whether warm starts are still taken for it.
    open: bool,
    header: ProblemHeader,
    theta: Vec<f64>,
    deadline: Option<Instant>,
    budget: Option<Duration>,
    /// The predictor's lane may answer without converging (no race, nobody else solves).
    predictor_answers_failures: bool,
}

/// What a lane tells the coordinator.
#[derive(Debug, Clone, Copy)]
enum LaneEvent {
    /// The predictor's lane took a warm start for `job` (or refused one).
    Started { job: u64, refused: bool },
    /// It finished `job`: how, and whether its solve was the answer (and a feasible
    /// iterate).
    Done { job: u64, status: SolveStatus, ipopt_ns: u64, answered: bool, iterate: bool },
}

/// Where the server's messages come from and go to.
pub struct Mailboxes {
    /// The predictor's warm starts, read by the predictor lane.
    pub inbox: Box<dyn Inbox>,
    /// Where answers go.
    pub outbox: Box<dyn Outbox>,
    /// Wakes the predictor lane out of [`Inbox`]'s wait (at shutdown).
    pub waker: Waker,
}

/// State both lanes share.
struct Shared {
    /// The last job answered: a lane answers job `k` only if it raises this to `k` first.
    answered: AtomicU64,
    /// Solves of jobs below it stop ([`Interrupt`]).
    stop_below: Arc<AtomicU64>,
    current: Mutex<Current>,
    lanes: Mutex<[LaneReport; LANES]>,
    /// The flags of the last warm start seen ([`warm_flags`]): whether to race.
    flags: AtomicU32,
    /// The name of the predictor serving now: its announcement's, or its last taken warm
    /// start's (a new phase's predictor announces itself before its first cycle).
    serving: Mutex<[u8; NAME_LEN]>,
    shutdown: AtomicBool,
    outbox: Box<dyn Outbox>,
    /// The last converged answer (either lane's), for the own lane's shift.
    last: Mutex<Plan>,
    /// Warm starts refused as malformed, and taken for a problem no longer open.
    refused: AtomicU64,
    stale: AtomicU64,
    /// The predictor's lane's feasible iterate of a problem the own lane solves too,
    /// which it leaves to the own lane to answer with or not ([`Shared::finish`]).
    spare: Mutex<Spare>,
}

/// What a lane's solve started from, as its answer reports it.
#[derive(Clone, Copy)]
struct Start<'a> {
    used: WarmUsed,
    source: WarmSource,
    /// The warm start's header, for the predictor's lane.
    warm: Option<&'a WarmStartHeader>,
    /// Clock reading when the warm start was taken, 0 for the own lane.
    warm_received_ns: u64,
}

impl<'a> Start<'a> {
    fn own(used: WarmUsed, source: WarmSource) -> Self {
        Start { used, source, warm: None, warm_received_ns: 0 }
    }

    fn predictor(source: WarmSource, warm: &'a WarmStartHeader, warm_received_ns: u64) -> Self {
        Start { used: WarmUsed::Predictor, source, warm: Some(warm), warm_received_ns }
    }
}

/// A feasible iterate of the predictor's lane kept for the own lane's choice, its buffers
/// allocated once.
struct Spare {
    /// The job it is of (0: none).
    job: u64,
    solution: Solution,
    source: WarmSource,
    warm: WarmStartHeader,
    warm_received_ns: u64,
}

/// A converged answer: which problem it answered and its point.
#[derive(Debug, Clone, Default)]
struct Plan {
    run: u64,
    seq: u64,
    scenario: u32,
    valid: bool,
    w: Vec<f64>,
    lambda: Vec<f64>,
    nu: Vec<f64>,
}

impl Shared {
    /// Records lane `lane`'s state for job `job` (ignored if the job is over).
    fn report(&self, job: u64, lane: usize, r: LaneReport) {
        if self.current.lock().job == job {
            self.lanes.lock()[lane] = r;
        }
    }

    /// Lane `lane` finished `job` with `s`: answers if it is the first to converge (or,
    /// where it may, the first to end), and keeps a converged point as the plan to shift.
    ///
    /// An unconverged end answers only where `may_answer_failure` and no other lane is
    /// left to answer better: the predictor's lane leaves it to the own lane wherever that
    /// one solves the same problem (a race, or a warm start that came after the own lane
    /// had started cold), keeping a feasible iterate aside ([`Shared::spare`]) for the own
    /// lane's choice (`SolveServer::serve`: converged, else the feasible iterate of lower
    /// objective, else the own lane's end).
    fn finish(
        &self,
        job: u64,
        lane: usize,
        s: &Solution,
        start: Start<'_>,
        may_answer_failure: bool,
    ) -> Result<bool, String> {
        let converged = s.status.is_success();
        self.report(job, lane, lane_report(start.source, lane_state(s), s));
        let own_lane_solves = lane != OWN_LANE && self.lanes.lock()[OWN_LANE].state != LaneState::Idle as u32;
        if !converged && (!may_answer_failure || own_lane_solves) {
            if lane == PREDICTOR_LANE && s.feasible_iterate.is_some() {
                let current = self.current.lock().job == job;
                if current && self.answered.load(Ordering::Acquire) < job {
                    let mut spare = self.spare.lock();
                    spare.solution.copy_from(s);
                    (spare.job, spare.source, spare.warm_received_ns) = (job, start.source, start.warm_received_ns);
                    if let Some(w) = start.warm {
                        spare.warm = *w;
                    }
                }
            }
            return Ok(false);
        }
        self.answer(job, lane, s, start)
    }

    /// Answers `job` with lane `lane`'s `s` if no lane has answered it yet; keeps a
    /// converged point as the plan to shift.
    fn answer(&self, job: u64, lane: usize, s: &Solution, start: Start<'_>) -> Result<bool, String> {
        let converged = s.status.is_success();
        if self.answered.fetch_max(job, Ordering::AcqRel) >= job {
            return Ok(false);
        }
        // First: the others stop at their next iteration.
        self.stop_below.fetch_max(job + 1, Ordering::AcqRel);
        let (problem, budget, lanes) = {
            let c = self.current.lock();
            (c.header, c.budget, *self.lanes.lock())
        };
        if converged {
            let mut last = self.last.lock();
            (last.run, last.seq, last.scenario, last.valid) = (problem.run, problem.seq, problem.scenario, true);
            last.w.clone_from(&s.w);
            last.lambda.clone_from(&s.lambda);
            last.nu.clone_from(&s.nu);
        }
        let answer = Answer {
            problem: &problem,
            solution: Some(s),
            status: s.status,
            lane,
            used: start.used,
            source: Some(start.source),
            warm: start.warm,
            serving: *self.serving.lock(),
            warm_received_ns: start.warm_received_ns,
            budget,
            lanes,
        };
        self.outbox.send(&answer)?;
        Ok(true)
    }
}

/// Whether the predictor's lane's unconverged `spare` answers rather than the own lane's
/// unconverged `own`: it is a feasible iterate, and `own` is none or of a higher
/// objective (the rule within one solve, `Solution::feasible_iterate`; of the elastic
/// problem where it is solved, so that a plan through a soft block pays for it).
fn spare_is_better(own: &Solution, spare: &Solution) -> bool {
    spare.feasible_iterate.is_some()
        && (own.feasible_iterate.is_none() || spare.cost + spare.penalty < own.cost + own.penalty)
}

/// How a lane's solve ended.
fn lane_state(s: &Solution) -> LaneState {
    match s.status {
        st if st.is_success() => LaneState::Converged,
        SolveStatus::Outrun => LaneState::Outrun,
        _ if s.feasible_iterate.is_some() => LaneState::Iterate,
        _ => LaneState::Failed,
    }
}

fn lane_report(source: WarmSource, state: LaneState, s: &Solution) -> LaneReport {
    LaneReport {
        source: source as u32,
        state: state as u32,
        iterations: u32::try_from(s.iterations).unwrap_or(u32::MAX),
        us: u32::try_from(s.solve_time.as_micros()).unwrap_or(u32::MAX),
    }
}

/// The own lane's start buffers and the shift prepared in them.
struct OwnStart {
    w: Vec<f64>,
    lambda: Vec<f64>,
    nu: Vec<f64>,
    /// The shift of the plan of problem (run, seq, scenario) is in the buffers.
    shift_of: Option<(u64, u64, u32)>,
}

/// The solver process's algorithm: IPOPT on two lanes for each problem, from the solver's
/// own start and from the predictor's warm starts, within each problem's budget.
///
/// No solve outlives its problem's budget: what is left until the problem's deadline less
/// the reply margin, or the fixed budget of the options
/// ([`SolverOptions::max_wall_time_s`]). A solve that runs out (of its time or its
/// iterations, [`SolveStatus::is_budget_stop`]) answers under its own status with its
/// best feasible iterate ([`Solution::feasible_iterate`], marked
/// [`PointKind::FeasibleIterate`]: a plan the plant follows) where one was within the
/// problem's tolerance, else with its last iterate, which no one takes for a plan. Where
/// both lanes solved and neither converged, the feasible iterate of lower objective
/// answers.
/// A problem that cannot be feasible ([`Nlp::infeasibility`]: the lander short of fuel)
/// is answered at once as [`SolveStatus::ScreenedInfeasible`] where the server screens.
pub struct SolveServer<P: Ocp> {
    own: Solver<P>,
    nlp: Nlp<P>,
    dims: Dims,
    margin: Duration,
    warm_deadline: Duration,
    screen: bool,
    shared: Arc<Shared>,
    events: Receiver<LaneEvent>,
    predictor_lane: Option<JoinHandle<()>>,
    waker: Waker,
    start: OwnStart,
    theta: Vec<f64>,
    next_job: u64,
}

impl<P: Ocp + Clone + 'static> SolveServer<P> {
    /// The server of `problem` (built with `settings`) with IPOPT's `options`: its own
    /// lane here, the predictor's on a new thread reading the inbox of `mail`.
    /// `margin` of each cycle is kept for the reply; the solver waits at most
    /// `warm_deadline` for a warm start where the predictor does not race.
    pub fn new(
        problem: P,
        settings: &ProblemSettings,
        options: SolverOptions,
        margin: Duration,
        warm_deadline: Duration,
        mail: Mailboxes,
    ) -> Result<Self, ServeError> {
        let Mailboxes { inbox, outbox, waker } = mail;
        let own = Solver::new(problem.clone(), options.clone())?;
        let lane = Solver::new(problem.clone(), options)?;
        let spare = Spare {
            job: 0,
            solution: lane.solution().clone(),
            source: WarmSource::Network,
            warm: WarmStartHeader::default(),
            warm_received_ns: 0,
        };
        let nlp = own.nlp().clone();
        let dims = Dims::new(nlp.problem().name(), settings.iter(), nlp.n_theta(), nlp.n_w(), nlp.n_g());
        let (n, m) = (dims.n_w, dims.n_g);
        let shared = Arc::new(Shared {
            answered: AtomicU64::new(0),
            stop_below: Arc::new(AtomicU64::new(0)),
            current: Mutex::new(Current { theta: vec![0.0; dims.n_theta], ..Current::default() }),
            lanes: Mutex::new([LaneReport::default(); LANES]),
            flags: AtomicU32::new(0),
            serving: Mutex::new([0; NAME_LEN]),
            shutdown: AtomicBool::new(false),
            outbox,
            last: Mutex::new(Plan { w: vec![0.0; n], lambda: vec![0.0; m], nu: vec![0.0; n], ..Plan::default() }),
            refused: AtomicU64::new(0),
            stale: AtomicU64::new(0),
            spare: Mutex::new(spare),
        });
        let (tx, events) = crossbeam_channel::unbounded();
        let lane_shared = shared.clone();
        let predictor_lane = std::thread::Builder::new()
            .name("predictor-lane".into())
            .spawn(move || predictor_lane(lane, dims, lane_shared, inbox, tx))
            .map_err(|e| ServeError::Lane(e.to_string()))?;
        Ok(Self {
            own,
            nlp,
            dims,
            margin,
            warm_deadline,
            screen: true,
            shared,
            events,
            predictor_lane: Some(predictor_lane),
            waker,
            start: OwnStart { w: vec![0.0; n], lambda: vec![0.0; m], nu: vec![0.0; n], shift_of: None },
            theta: vec![0.0; dims.n_theta],
            next_job: 0,
        })
    }
}

impl<P: Ocp> SolveServer<P> {
    /// Whether problems that cannot be feasible are answered without a solve (the
    /// default) or solved like any other.
    pub fn with_screen(mut self, screen: bool) -> Self {
        self.screen = screen;
        self
    }

    /// The message sizes of this problem.
    pub fn dims(&self) -> &Dims {
        &self.dims
    }

    /// Warm starts refused as malformed, and warm starts of problems no longer open.
    pub fn warm_tallies(&self) -> (u64, u64) {
        (self.shared.refused.load(Ordering::Relaxed), self.shared.stale.load(Ordering::Relaxed))
    }

    /// The budget of a solve of `problem` starting at `now_ns` (the shared clock): the
    /// options' fixed budget if set, else what is left until the problem's deadline less
    /// the margin (zero if nothing is left), else none.
    pub fn budget(&self, problem: &ProblemRef<'_>, now_ns: u64) -> Option<Duration> {
        if let Some(s) = self.own.options().max_wall_time_s {
            return Some(Duration::from_secs_f64(s));
        }
        let deadline = problem.header.deadline_ns;
        (deadline > 0).then(|| Duration::from_nanos(deadline.saturating_sub(now_ns)).saturating_sub(self.margin))
    }

    /// Prepares the own lane's next start off the critical path: the shift of the last
    /// converged answer, if it has not been shifted yet. Call it while waiting for the
    /// next problem.
    pub fn prepare(&mut self) {
        let last = self.shared.last.lock();
        let key = (last.run, last.seq, last.scenario);
        if last.valid && self.start.shift_of != Some(key) {
            let s = &mut self.start;
            self.nlp.shift(&last.w, &last.lambda, &last.nu, &mut s.w, &mut s.lambda, &mut s.nu);
            s.shift_of = Some(key);
        }
    }

    /// Answers `problem` (checked: [`ProblemRef::new`]), received at `received_ns` (the
    /// shared clock): sets it up for the predictor's lane, races or waits as the
    /// predictor asked, and returns once it is answered (through the outbox).
    pub fn serve(&mut self, problem: &ProblemRef<'_>, received_ns: u64) -> Result<Answered, ServeError> {
        self.next_job += 1;
        let job = self.next_job;
        let h = *problem.header;
        self.theta.copy_from_slice(problem.theta);
        let budget = self.budget(problem, received_ns);
        let started = Instant::now();
        let deadline = budget.map(|b| started + b);
        let raced = self.shared.flags.load(Ordering::Acquire) & warm_flags::RACE != 0;
        {
            let mut c = self.shared.current.lock();
            (c.job, c.open, c.header, c.deadline, c.budget) = (job, true, h, deadline, budget);
            c.theta.copy_from_slice(problem.theta);
            c.predictor_answers_failures = !raced;
            *self.shared.lanes.lock() = [LaneReport::default(); LANES];
        }
        // Jobs before this one stop (a lane still on an old one); a warm start that came
        // ahead of this problem is judged now.
        self.shared.stop_below.fetch_max(job, Ordering::AcqRel);
        (self.waker)();
        let screened = if self.screen { self.nlp.infeasibility(&self.theta) } else { None };
        if let Some(why) = screened {
            eprintln!("toast-solver: problem {}: not solved, cannot be feasible: {why}", h.seq);
            self.close(job);
            return self.answer_screened(job, &h, budget);
        }
        let interrupt = Some(Interrupt { flag: self.shared.stop_below.clone(), job });
        self.own.set_interrupt(interrupt);
        let mut waited_ns = 0;
        let own_start = if raced {
            self.own_start(&h)
        } else {
            // Wait for the predictor's lane to take a warm start: at most the deadline,
            // and at most half the budget, so that a cold solve still fits.
            let cap = budget.map_or(self.warm_deadline, |b| self.warm_deadline.min(b / 2));
            let taken = self.wait_started(job, started + cap);
            waited_ns = started.elapsed().as_nanos() as u64;
            match taken {
                Some(false) => match self.wait_for_predictor(job, deadline, waited_ns, false)? {
                    Some(theirs) => return Ok(theirs),
                    // It ended without an answer (an error): the cold start.
                    None => Some((WarmUsed::FallbackInvalid, WarmSource::Cold)),
                },
                Some(true) => Some((WarmUsed::FallbackInvalid, WarmSource::Cold)),
                None => Some((WarmUsed::FallbackLate, WarmSource::Cold)),
            }
        };
        let (used, source) = own_start.unwrap_or((WarmUsed::FallbackLate, WarmSource::Cold));
        self.own.set_time_budget(deadline.map(|d| d.saturating_duration_since(Instant::now())));
        self.shared.lanes.lock()[OWN_LANE] =
            LaneReport { source: source as u32, state: LaneState::Running as u32, ..LaneReport::default() };
        let solved = match source {
            WarmSource::Shift => {
                let s = &self.start;
                self.own.solve_warm(&self.theta, WarmStart { w: &s.w, lambda: &s.lambda, nu: &s.nu })
            }
            _ => self.own.solve_cold(&self.theta),
        };
        let own_used = if raced { WarmUsed::Own } else { used };
        let (status, ipopt_ns, answered) = match solved {
            // The own lane answers a failure only once no warm start is solving.
            Ok(s) => (
                s.status,
                s.solve_time.as_nanos() as u64,
                self.shared.finish(job, OWN_LANE, s, Start::own(own_used, source), false).map_err(ServeError::Send)?,
            ),
            Err(e) => {
                eprintln!("toast-solver: problem {}: {e}", h.seq);
                self.close(job);
                return self.answer_failed(job, &h, budget, waited_ns);
            }
        };
        let iterate = self.own.solution().feasible_iterate.is_some();
        let ours = Answered { lane: OWN_LANE, used: own_used, status, ipopt_ns, raced, waited_ns, iterate };
        if answered {
            self.close(job);
            return Ok(ours);
        }
        // Not converged, or the predictor's lane converged first: its answer, or ours.
        if let Some(theirs) = self.wait_for_predictor(job, deadline, waited_ns, raced)? {
            return Ok(theirs);
        }
        // Neither converged: the feasible iterate of lower objective (the predictor's
        // lane kept its own aside), else the own lane's end.
        let s = self.own.solution();
        let theirs = {
            let spare = self.shared.spare.lock();
            if spare.job == job && spare_is_better(s, &spare.solution) {
                let sent = self
                    .shared
                    .answer(
                        job,
                        PREDICTOR_LANE,
                        &spare.solution,
                        Start::predictor(spare.source, &spare.warm, spare.warm_received_ns),
                    )
                    .map_err(ServeError::Send)?;
                Some(Answered {
                    lane: PREDICTOR_LANE,
                    used: WarmUsed::Predictor,
                    status: spare.solution.status,
                    ipopt_ns: spare.solution.solve_time.as_nanos() as u64,
                    raced,
                    waited_ns,
                    iterate: true,
                })
                .filter(|_| sent)
            } else {
                None
            }
        };
        if let Some(theirs) = theirs {
            self.close(job);
            return Ok(theirs);
        }
        let answered =
            self.shared.finish(job, OWN_LANE, s, Start::own(own_used, source), true).map_err(ServeError::Send)?;
        self.close(job);
        Ok(if answered { ours } else { Answered { status: SolveStatus::Outrun, iterate: false, ..ours } })
    }

    /// The own lane's start in a race: the shift of the plan that answered the cycle
    /// just before in the same scenario, prepared already; else the cold start.
    fn own_start(&mut self, h: &ProblemHeader) -> Option<(WarmUsed, WarmSource)> {
        self.prepare();
        let fresh = h.mpc_step > 0
            && h.seq > 0
            && self
                .start
                .shift_of
                // `checked_add`: a problem numbered u64::MAX has no next one (the seq is
                // any word a message carries).
                .is_some_and(|(run, seq, scenario)| {
                    run == h.run && seq.checked_add(1) == Some(h.seq) && scenario == h.scenario
                });
        Some((WarmUsed::Own, if fresh { WarmSource::Shift } else { WarmSource::Cold }))
    }

    /// Waits until `until` for the predictor's lane to take a warm start of `job`:
    /// `Some(false)` taken, `Some(true)` refused (malformed), `None` none came.
    fn wait_started(&mut self, job: u64, until: Instant) -> Option<bool> {
        loop {
            let left = until.saturating_duration_since(Instant::now());
            match self.events.recv_timeout(left) {
                Ok(LaneEvent::Started { job: j, refused }) if j == job => return Some(refused),
                Ok(LaneEvent::Done { job: j, .. }) if j == job => return Some(false),
                Ok(_) => continue,
                Err(_) => return None,
            }
        }
    }

    /// Waits for the predictor's lane to finish `job`, if it is solving it (until the
    /// deadline and a grace of one iteration); its answer, if it gave one.
    fn wait_for_predictor(
        &mut self,
        job: u64,
        deadline: Option<Instant>,
        waited_ns: u64,
        raced: bool,
    ) -> Result<Option<Answered>, ServeError> {
        // The lane took a warm start of this job if it reported on it (its Done event may
        // be waiting already).
        let state = self.shared.lanes.lock()[PREDICTOR_LANE].state;
        if state == LaneState::Idle as u32 || state == LaneState::Refused as u32 {
            return Ok(None);
        }
        let until = deadline.map(|d| d + Duration::from_millis(50));
        loop {
            let left = until.map_or(Duration::from_secs(3600), |u| u.saturating_duration_since(Instant::now()));
            match self.events.recv_timeout(left) {
                Ok(LaneEvent::Done { job: j, status, ipopt_ns, answered, iterate }) if j == job => {
                    if !answered {
                        return Ok(None);
                    }
                    self.close(job);
                    return Ok(Some(Answered {
                        lane: PREDICTOR_LANE,
                        used: WarmUsed::Predictor,
                        status,
                        ipopt_ns,
                        raced,
                        waited_ns,
                        iterate,
                    }));
                }
                Ok(_) => continue,
                Err(RecvTimeoutError::Timeout) => return Ok(None),
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(ServeError::Lane("the predictor's lane died".into()));
                }
            }
        }
    }

    /// No more warm starts for `job`; lanes still on it stop.
    fn close(&self, job: u64) {
        self.shared.current.lock().open = false;
        self.shared.stop_below.fetch_max(job + 1, Ordering::AcqRel);
    }

    fn answer_screened(&self, job: u64, h: &ProblemHeader, budget: Option<Duration>) -> Result<Answered, ServeError> {
        self.answer_without_solve(job, h, budget, SolveStatus::ScreenedInfeasible, 0)
    }

    fn answer_failed(
        &self,
        job: u64,
        h: &ProblemHeader,
        budget: Option<Duration>,
        waited_ns: u64,
    ) -> Result<Answered, ServeError> {
        self.answer_without_solve(job, h, budget, SolveStatus::InternalError, waited_ns)
    }

    fn answer_without_solve(
        &self,
        job: u64,
        h: &ProblemHeader,
        budget: Option<Duration>,
        status: SolveStatus,
        waited_ns: u64,
    ) -> Result<Answered, ServeError> {
        if self.shared.answered.fetch_max(job, Ordering::AcqRel) < job {
            let answer = Answer {
                problem: h,
                solution: None,
                status,
                lane: OWN_LANE,
                used: WarmUsed::FallbackLate,
                source: None,
                warm: None,
                serving: *self.shared.serving.lock(),
                warm_received_ns: 0,
                budget,
                lanes: *self.shared.lanes.lock(),
            };
            self.shared.outbox.send(&answer).map_err(ServeError::Send)?;
        }
        Ok(Answered {
            lane: OWN_LANE,
            used: WarmUsed::FallbackLate,
            status,
            ipopt_ns: 0,
            raced: false,
            waited_ns,
            iterate: false,
        })
    }
}

impl<P: Ocp> Drop for SolveServer<P> {
    fn drop(&mut self) {
        self.shared.shutdown.store(true, Ordering::Release);
        self.shared.stop_below.store(u64::MAX, Ordering::Release);
        if let Some(t) = self.predictor_lane.take() {
            let _ = t.join();
        }
    }
}

/// Where a warm start stands against the problem being solved.
enum Fit {
    /// For the open problem, not answered yet.
    Current,
    /// For a problem the coordinator has not opened yet (it came before the problem was
    /// taken: a fast predictor), or of another run: kept until the next problem opens.
    Ahead,
    /// For a problem already closed or answered.
    Stale,
}

fn fit(h: &WarmStartHeader, c: &Current, answered: u64) -> Fit {
    if h.run == c.header.run && h.seq == c.header.seq {
        if c.open && answered < c.job { Fit::Current } else { Fit::Stale }
    } else if h.run != c.header.run || h.seq > c.header.seq {
        Fit::Ahead
    } else {
        Fit::Stale
    }
}

/// The predictor's lane's start, copied out of shared memory.
struct LaneStart {
    w: Vec<f64>,
    lambda: Vec<f64>,
    nu: Vec<f64>,
    theta: Vec<f64>,
}

/// What became of a warm start.
enum Judged {
    /// Dropped: its problem is over.
    Stale,
    /// Kept: its problem has not opened yet.
    Ahead,
    /// Copied into the lane's start: job, header, deadline, whether the lane answers
    /// failures too.
    Taken(u64, WarmStartHeader, Option<Instant>, bool),
    /// For the open problem, but malformed.
    Refused(u64, Malformed),
}

fn judge(shared: &Shared, dims: &Dims, h: &WarmStartHeader, numbers: &[f64], into: &mut LaneStart) -> Judged {
    let c = shared.current.lock();
    match fit(h, &c, shared.answered.load(Ordering::Acquire)) {
        Fit::Stale => Judged::Stale,
        Fit::Ahead => Judged::Ahead,
        Fit::Current => {
            let problem = ProblemRef { header: &c.header, theta: &c.theta };
            match WarmStartRef::new(h, numbers, &problem, dims) {
                Ok(v) => {
                    into.w.copy_from_slice(v.w);
                    into.lambda.copy_from_slice(v.lambda);
                    into.nu.copy_from_slice(v.nu);
                    into.theta.copy_from_slice(&c.theta);
                    Judged::Taken(c.job, *h, c.deadline, c.predictor_answers_failures)
                }
                Err(e) => Judged::Refused(c.job, e),
            }
        }
    }
}

/// The predictor's lane: takes each warm start for the problem being solved the moment it
/// arrives (or, where it came before the problem was taken, the moment the problem is)
/// and solves from it; records the flags of every warm start it sees.
fn predictor_lane<P: Ocp>(
    mut solver: Solver<P>,
    dims: Dims,
    shared: Arc<Shared>,
    mut inbox: Box<dyn Inbox>,
    events: Sender<LaneEvent>,
) {
    let (n, m) = (dims.n_w, dims.n_g);
    let mut start =
        LaneStart { w: vec![0.0; n], lambda: vec![0.0; m], nu: vec![0.0; n], theta: vec![0.0; dims.n_theta] };
    let mut pending: Owned<WarmStartHeader> = Owned::new(WarmStartHeader::default(), dims.warm_len());
    let mut pending_since: Option<Instant> = None;
    while !shared.shutdown.load(Ordering::Acquire) {
        let mut judged = Judged::Stale;
        // A warm start that came ahead of its problem: judged again once it opens (the
        // coordinator wakes this lane), dropped after a second.
        if let Some(since) = pending_since {
            judged = judge(&shared, &dims, &pending.header, &pending.numbers, &mut start);
            pending_since = match judged {
                Judged::Ahead if since.elapsed() < Duration::from_secs(1) => Some(since),
                _ => None,
            };
        }
        if matches!(judged, Judged::Stale | Judged::Ahead) {
            let timeout = if pending_since.is_some() { Duration::from_millis(1) } else { Duration::from_millis(100) };
            let got = inbox.next(timeout, &mut |h, numbers| {
                // How the predictor wants to be served: its announcement (of this problem,
                // before any cycle), or a warm start it sent for the open problem.
                if h.flags & warm_flags::HELLO != 0 {
                    if h.problem == dims.problem && h.seq == 0 {
                        shared.flags.store(h.flags & !warm_flags::HELLO, Ordering::Release);
                        *shared.serving.lock() = h.predictor;
                    }
                    return;
                }
                judged = judge(&shared, &dims, h, numbers, &mut start);
                if matches!(judged, Judged::Taken(..)) {
                    shared.flags.store(h.flags, Ordering::Release);
                    *shared.serving.lock() = h.predictor;
                }
                match judged {
                    Judged::Ahead => {
                        pending.copy_from(h, numbers);
                        pending_since = Some(Instant::now());
                    }
                    Judged::Stale => {
                        shared.stale.fetch_add(1, Ordering::Relaxed);
                    }
                    _ => {}
                }
            });
            if let Err(e) = got {
                eprintln!("toast-solver: predictor's lane: {e}");
                std::thread::sleep(Duration::from_millis(10));
                continue;
            }
        }
        let (job, header, deadline, may_answer_failure) = match judged {
            Judged::Taken(job, h, deadline, may) => (job, h, deadline, may),
            Judged::Refused(job, e) => {
                shared.refused.fetch_add(1, Ordering::Relaxed);
                eprintln!("toast-solver: refused warm start: {e}");
                shared.report(
                    job,
                    PREDICTOR_LANE,
                    LaneReport { state: LaneState::Refused as u32, ..LaneReport::default() },
                );
                let _ = events.send(LaneEvent::Started { job, refused: true });
                continue;
            }
            Judged::Stale | Judged::Ahead => continue,
        };
        let received_ns = toast_shared::clock::now_ns();
        let source = WarmSource::from_code(header.source).unwrap_or(WarmSource::Network);
        shared.report(
            job,
            PREDICTOR_LANE,
            LaneReport { source: source as u32, state: LaneState::Running as u32, ..LaneReport::default() },
        );
        let _ = events.send(LaneEvent::Started { job, refused: false });
        solver.set_interrupt(Some(Interrupt { flag: shared.stop_below.clone(), job }));
        solver.set_time_budget(deadline.map(|d| d.saturating_duration_since(Instant::now())));
        let s = &start;
        let solved = solver.solve_warm(&s.theta, WarmStart { w: &s.w, lambda: &s.lambda, nu: &s.nu });
        let (status, ipopt_ns, answered, iterate) = match solved {
            Ok(s) => {
                let answered = shared
                    .finish(job, PREDICTOR_LANE, s, Start::predictor(source, &header, received_ns), may_answer_failure)
                    .unwrap_or_else(|e| {
                        eprintln!("toast-solver: sending: {e}");
                        false
                    });
                (s.status, s.solve_time.as_nanos() as u64, answered, s.feasible_iterate.is_some())
            }
            Err(e) => {
                eprintln!("toast-solver: problem {}: {e}", header.seq);
                (SolveStatus::InternalError, 0, false, false)
            }
        };
        let _ = events.send(LaneEvent::Done { job, status, ipopt_ns, answered, iterate });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use toast_planner::{Mission, Ocp, Pdg, Sampler};
    use toast_shared::{TrajectoryHeader, write_name};

    const MARGIN: Duration = Duration::from_millis(5);

    /// Warm starts pushed by the test, read by the predictor's lane.
    struct Queue(Receiver<Owned<WarmStartHeader>>);

    impl Inbox for Queue {
        fn next(&mut self, timeout: Duration, take: &mut dyn FnMut(&WarmStartHeader, &[f64])) -> Result<bool, String> {
            match self.0.recv_timeout(timeout) {
                Ok(m) => {
                    take(&m.header, &m.numbers);
                    Ok(true)
                }
                Err(_) => Ok(false),
            }
        }
    }

    /// Every answer, as the simulator would receive it.
    #[derive(Clone)]
    struct Sent(Arc<Mutex<Vec<Owned<TrajectoryHeader>>>>, Dims);

    impl Outbox for Sent {
        fn send(&self, a: &Answer<'_>) -> Result<(), String> {
            let mut t: Owned<TrajectoryHeader> = Owned::default();
            a.write(t.view_mut(&self.1));
            self.0.lock().push(t);
            Ok(())
        }
    }

    struct Rig {
        server: SolveServer<Pdg>,
        warm: Sender<Owned<WarmStartHeader>>,
        sent: Sent,
    }

    fn rig(options: SolverOptions, warm_deadline: Duration) -> Rig {
        let (warm, rx) = crossbeam_channel::unbounded();
        let p = Pdg::default();
        let nlp = Nlp::new(p.clone()).unwrap();
        let dims = Dims::new("pdg", [], nlp.n_theta(), nlp.n_w(), nlp.n_g());
        let sent = Sent(Arc::default(), dims);
        let server = SolveServer::new(
            p,
            &ProblemSettings::new(),
            options,
            MARGIN,
            warm_deadline,
            Mailboxes { inbox: Box::new(Queue(rx)), outbox: Box::new(sent.clone()), waker: Box::new(|| {}) },
        )
        .unwrap();
        Rig { server, warm, sent }
    }

    fn problem(d: &Dims, seq: u64, index: u64, step: u32) -> Owned<ProblemHeader> {
        let theta = Pdg::default().sample_theta(&mut Sampler::for_sample(11, index));
        let mut p: Owned<ProblemHeader> = Owned::default();
        let v = p.view_mut(d);
        (v.header.run, v.header.seq, v.header.mpc_step) = (77, seq, step);
        v.theta.copy_from_slice(&theta);
        p
    }

    /// A warm start for `p` with the given point and flags.
    fn warm_for(
        d: &Dims,
        p: &Owned<ProblemHeader>,
        point: Option<(&[f64], &[f64], &[f64])>,
        flags: u32,
    ) -> Owned<WarmStartHeader> {
        let mut m: Owned<WarmStartHeader> = Owned::default();
        let v = m.view_mut(d);
        (v.header.run, v.header.seq, v.header.flags) = (p.header.run, p.header.seq, flags);
        v.header.source = WarmSource::Network as u32;
        v.theta.copy_from_slice(&p.numbers);
        if let Some((w, l, n)) = point {
            v.w.copy_from_slice(w);
            v.lambda.copy_from_slice(l);
            v.nu.copy_from_slice(n);
        }
        write_name(&mut v.header.predictor, "test");
        m
    }

    fn serve(r: &mut Rig, p: &Owned<ProblemHeader>) -> (Answered, Owned<TrajectoryHeader>) {
        let d = *r.server.dims();
        let a = r.server.serve(&p.view(&d).unwrap(), toast_shared::clock::now_ns()).unwrap();
        let t = r.sent.0.lock().pop().expect("an answer");
        assert!(r.sent.0.lock().is_empty(), "one answer per problem");
        (a, t)
    }

    /// The first sampled instance that converges from the cold start, and its answer
    /// (about 40% of raw PDG draws are infeasible). No predictor: the solver waits its
    /// short warm deadline, then solves cold.
    fn solvable(r: &mut Rig, seq: u64) -> (Owned<ProblemHeader>, Owned<TrajectoryHeader>) {
        let d = *r.server.dims();
        for index in 0..20 {
            let p = problem(&d, seq, index, 0);
            let (a, t) = serve(r, &p);
            if a.status.is_success() {
                return (p, t);
            }
        }
        panic!("no solvable PDG instance in 20 draws");
    }

    #[test]
    fn without_a_warm_start_the_solver_solves_cold_after_its_wait() {
        let mut r = rig(SolverOptions::default(), Duration::from_millis(20));
        let (_, t) = solvable(&mut r, 5);
        assert_eq!((t.header.warm, t.header.warm_source), (WarmUsed::FallbackLate as u32, WarmSource::Cold as u32));
        assert_eq!((t.header.seq, t.header.run, t.header.lane), (5, 77, OWN_LANE as u32));
    }

    #[test]
    fn a_warm_start_of_the_optimum_is_taken_even_before_its_problem_and_converges_at_once() {
        let mut r = rig(SolverOptions::default(), Duration::from_secs(5));
        let d = *r.server.dims();
        let (p, cold) = {
            let mut r2 = rig(SolverOptions::default(), Duration::from_millis(10));
            solvable(&mut r2, 6)
        };
        let c = cold.view(&d).unwrap();
        // The warm start is there before the problem is served (a fast predictor).
        r.warm.send(warm_for(&d, &p, Some((c.w, c.lambda, c.nu)), 0)).unwrap();
        let (a, t) = serve(&mut r, &p);
        assert_eq!((a.lane, a.used), (PREDICTOR_LANE, WarmUsed::Predictor));
        assert!(a.status.is_success() && t.header.iterations < cold.header.iterations / 2, "{}", t.header.iterations);
        assert!((t.header.cost - cold.header.cost).abs() <= 1e-6 * cold.header.cost.abs());
        assert_eq!(
            (t.header.warm_source, toast_shared::read_name(&t.header.predictor)),
            (WarmSource::Network as u32, "test")
        );
        assert_eq!(t.header.lanes[PREDICTOR_LANE].state, LaneState::Converged as u32);
    }

    #[test]
    fn garbage_and_foreign_warm_starts_never_answer() {
        let mut r = rig(SolverOptions::default(), Duration::from_millis(50));
        let d = *r.server.dims();
        let (p, _) = solvable(&mut r, 1);
        let p = {
            let mut p = p;
            p.header.seq = 9;
            p
        };
        // Another run's warm start is kept aside and then dropped; a NaN is refused.
        let mut foreign = warm_for(&d, &p, None, 0);
        foreign.header.run = 78;
        r.warm.send(foreign).unwrap();
        let mut nan = warm_for(&d, &p, None, 0);
        nan.numbers[d.n_theta + 3] = f64::NAN;
        r.warm.send(nan).unwrap();
        let (a, t) = serve(&mut r, &p);
        assert_eq!(a.lane, OWN_LANE);
        assert_eq!(t.header.warm, WarmUsed::FallbackInvalid as u32, "the NaN warm start is named");
        let (bad, _) = r.server.warm_tallies();
        assert_eq!(bad, 1);
    }

    #[test]
    fn a_race_answers_from_the_first_to_converge_and_shifts_its_own_last_answer() {
        let mut r = rig(SolverOptions::default(), Duration::from_secs(5));
        let d = *r.server.dims();
        let (first, _) = solvable(&mut r, 1);
        // A racing predictor announces itself; it then sends nothing: the own lane answers.
        let mut hello = warm_for(&d, &first, None, warm_flags::RACE | warm_flags::HELLO);
        hello.header.seq = 0;
        r.warm.send(hello).unwrap();
        std::thread::sleep(Duration::from_millis(50));
        let mut p = first.clone();
        (p.header.seq, p.header.mpc_step) = (2, 0);
        let (a, t) = serve(&mut r, &p);
        assert!(a.raced && a.lane == OWN_LANE && a.used == WarmUsed::Own);
        assert_eq!(t.header.warm_source, WarmSource::Cold as u32, "a scenario's first cycle races from the cold start");
        assert_eq!(
            toast_shared::read_name(&t.header.predictor),
            "test",
            "the own lane's answer names the predictor serving"
        );
        // The next cycle of the same scenario: its own start is the shift of that answer.
        r.server.prepare();
        (p.header.seq, p.header.mpc_step) = (3, 1);
        let (a, t) = serve(&mut r, &p);
        assert!(a.raced && a.lane == OWN_LANE && a.status.is_success());
        assert_eq!(t.header.warm_source, WarmSource::Shift as u32);
        // A warm start of the optimum for the next cycle wins against the shift, or ties.
        let c = t.view(&d).unwrap();
        (p.header.seq, p.header.mpc_step) = (4, 2);
        r.warm.send(warm_for(&d, &p, Some((c.w, c.lambda, c.nu)), warm_flags::RACE)).unwrap();
        let (a, t) = serve(&mut r, &p);
        assert!(a.raced && a.status.is_success());
        let other = 1 - a.lane;
        let loser = t.header.lanes[other].state;
        assert!(
            [LaneState::Running, LaneState::Outrun, LaneState::Converged, LaneState::Idle]
                .iter()
                .any(|s| *s as u32 == loser),
            "{loser}"
        );
    }

    #[test]
    fn a_warm_start_stopped_at_its_budget_answers_its_feasible_iterate_marked_as_such() {
        let d = *rig(SolverOptions::default(), Duration::from_millis(10)).server.dims();
        let (p, optimum) = solvable(&mut rig(SolverOptions::default(), Duration::from_millis(10)), 6);
        let o = optimum.view(&d).unwrap();
        // An iteration limit of 0: every solve stops at its start.
        let mut r = rig(SolverOptions { max_iter: 0, ..SolverOptions::default() }, Duration::from_secs(5));
        r.warm.send(warm_for(&d, &p, Some((o.w, o.lambda, o.nu)), 0)).unwrap();
        let (a, t) = serve(&mut r, &p);
        assert_eq!((a.lane, a.status, a.iterate), (PREDICTOR_LANE, SolveStatus::MaximumIterationsExceeded, true));
        let h = t.header;
        assert_eq!(
            (h.status, h.point),
            (SolveStatus::MaximumIterationsExceeded.code(), PointKind::FeasibleIterate as u32)
        );
        assert!(h.violation <= Pdg::default().iterate_tolerance(), "{}", h.violation);
        assert_eq!(h.lanes[PREDICTOR_LANE].state, LaneState::Iterate as u32);
        assert!(t.view(&d).is_ok(), "the simulator's check passes it");
        // The cold start, far from feasible, stopped at once: its last iterate, unmarked.
        let mut next = p.clone();
        next.header.seq = p.header.seq + 1;
        let mut cold = vec![0.0; d.n_w];
        Pdg::default().cold_start(&next.numbers, &mut cold);
        let (lambda, nu) = (vec![0.0; d.n_g], vec![0.0; d.n_w]);
        r.warm.send(warm_for(&d, &next, Some((&cold, &lambda, &nu)), 0)).unwrap();
        let (a, t) = serve(&mut r, &next);
        assert_eq!((a.status, a.iterate), (SolveStatus::MaximumIterationsExceeded, false));
        assert_eq!(t.header.point, PointKind::Final as u32);
        assert!(t.header.violation > Pdg::default().iterate_tolerance(), "{}", t.header.violation);
        assert_eq!(t.header.lanes[PREDICTOR_LANE].state, LaneState::Failed as u32);
    }

    #[test]
    fn of_two_unconverged_lanes_the_feasible_iterate_of_lower_objective_answers() {
        let solution = |iterate: Option<usize>, cost: f64| Solution {
            status: SolveStatus::MaximumWallTimeExceeded,
            cost,
            iterations: 3,
            solve_time: Duration::ZERO,
            work: Default::default(),
            w: vec![],
            lambda: vec![],
            nu: vec![],
            violation: if iterate.is_some() { 0.0 } else { 1.0 },
            feasible_iterate: iterate,
            slack: 0.0,
            penalty: 0.0,
        };
        let (own_none, own_2) = (solution(None, 1.0), solution(Some(2), 5.0));
        assert!(spare_is_better(&own_none, &solution(Some(1), 9.0)), "a feasible iterate over none");
        assert!(!spare_is_better(&own_none, &solution(None, 0.5)), "no iterate over no iterate: the own lane's");
        assert!(spare_is_better(&own_2, &solution(Some(1), 4.0)), "the lower objective");
        assert!(!spare_is_better(&own_2, &solution(Some(1), 5.0)), "a tie is the own lane's");
        assert!(!spare_is_better(&own_2, &solution(None, 0.1)), "an infeasible point never");
        // Elastic: a plan through a soft block pays its penalty.
        let through = Solution { slack: 3e-4, penalty: 3.0, ..solution(Some(1), 4.0) };
        assert!(!spare_is_better(&own_2, &through), "4 + 3 over 5");
    }

    #[test]
    fn a_lander_short_of_fuel_is_screened_and_ipopt_agrees_that_it_is_infeasible() {
        // An iteration limit that keeps the unscreened solve short (it would run
        // to 3000 or declare infeasibility).
        let options = SolverOptions { max_iter: 300, ..SolverOptions::default() };
        let mut r = rig(options.clone(), Duration::from_millis(10));
        let (mut p, _) = solvable(&mut r, 1);
        p.header.seq = 2;
        // 240 kg of propellant, where the minimum thrust burns 244.7 over the horizon.
        p.numbers[6] = Pdg::default().params.dry_mass + 240.0;
        let (a, t) = serve(&mut r, &p);
        assert_eq!((a.status, a.ipopt_ns, t.header.iterations), (SolveStatus::ScreenedInfeasible, 0, 0));
        assert!(!SolveStatus::code_is_success(t.header.status));
        // Unscreened, IPOPT solves it and cannot converge.
        let mut r = rig(options, Duration::from_millis(10));
        r.server = r.server.with_screen(false);
        let (a, t) = serve(&mut r, &p);
        assert!(!a.status.is_success() && a.status != SolveStatus::ScreenedInfeasible, "{:?}", a.status);
        assert!(t.header.iterations > 0);
    }

    #[test]
    fn the_budget_is_what_is_left_of_the_cycle_or_the_fixed_one() {
        let r = rig(SolverOptions::default(), Duration::from_millis(10));
        let d = *r.server.dims();
        let mut p = problem(&d, 1, 0, 0);
        assert_eq!(r.server.budget(&p.view(&d).unwrap(), 1_000), None);
        p.header.deadline_ns = 100_000_000;
        let pv = p.view(&d).unwrap();
        assert_eq!(r.server.budget(&pv, 20_000_000), Some(Duration::from_millis(75)));
        assert_eq!(r.server.budget(&pv, 99_000_000), Some(Duration::ZERO));
        assert_eq!(r.server.budget(&pv, 200_000_000), Some(Duration::ZERO));
        let fixed =
            rig(SolverOptions { max_wall_time_s: Some(0.05), ..SolverOptions::default() }, Duration::from_millis(10));
        assert_eq!(fixed.server.budget(&pv, 99_000_000), Some(Duration::from_millis(50)));
    }

    #[test]
    fn the_wait_for_a_warm_start_leaves_half_the_budget_to_the_cold_solve() {
        // A 40 ms budget and a 1 s warm deadline: the solver waits 20 ms, not 1 s.
        let mut r = rig(SolverOptions::default(), Duration::from_secs(1));
        let d = *r.server.dims();
        let mut p = problem(&d, 1, 0, 0);
        let now = toast_shared::clock::now_ns();
        p.header.deadline_ns = now + 45_000_000;
        let started = Instant::now();
        let a = r.server.serve(&p.view(&d).unwrap(), now).unwrap();
        assert!(a.waited_ns >= 19_000_000 && a.waited_ns < 30_000_000, "{}", a.waited_ns);
        assert!(started.elapsed() < Duration::from_millis(200));
    }
}
