//! `toast-solver serve`: the solver process of the online pipeline, the IPC adapter of
//! [`SolveServer`].

use super::{Failure, IpoptArgs, Outcome};
use crate::serving::{Answer, Inbox, Mailboxes, OWN_LANE, Outbox, SolveServer};
use crate::{SolveStatus, SolverOptions};
use parking_lot::Mutex;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;
use toast_planner::{Problem, ProblemSettings, ProblemTask, Registry};
use toast_shared::cli::SetArgs;
use toast_shared::clock::{now_ns, since};
use toast_shared::ipc::{self, Receiver, Sender};
use toast_shared::latency::Stages;
use toast_shared::msg::{Dims, Owned, ProblemRef, TrajectoryMut};
use toast_shared::{ProblemHeader, Services, TrajectoryHeader, WarmStartHeader, WarmUsed};

/// Answer each problem with a trajectory, solved on two lanes (two IPOPTs, one thread
/// each): the solver's own start, and the predictor's warm start as it arrives.
///
/// A predictor that asks for a race (the portfolio: `toast-predictor serve --race`) has
/// both start at once: the solver's own from the shift of its last converged answer (or
/// the cold start at a scenario's start), the predictor's the moment its warm start
/// arrives; the first to converge answers and the other stops at its next iteration,
/// and the trajectory says which won and what each cost. Otherwise the solver waits for
/// the warm start of the same problem, at most --warm-deadline-ms and half the solve's
/// budget (so that a cold solve still fits), and solves from its own cold start if none
/// came or it is malformed (other run or sequence, lengths, theta echo, NaN), saying so
/// in the trajectory (`fallback-late` / `fallback-invalid`): the loop never stalls on the
/// predictor. Nor on IPOPT: each solve gets what is left of its cycle (see
/// --reply-margin-ms, --max-solve-ms) and one that runs out (or reaches --max-iter)
/// answers under its status (`Maximum_WallTime_Exceeded`) with its best feasible
/// iterate, marked as such, which the simulator follows (of the iterates within the
/// problem's iterate tolerance, 1e-4 unless the problem says, the one of least
/// objective), else with its last iterate, which it does not. A problem that
/// cannot be feasible (the lander short of the fuel the minimum thrust burns over the
/// horizon, an initial state outside its bounds) is answered at once as
/// `Screened_Infeasible`, without IPOPT, unless --no-screen.
/// Stops on SIGINT/SIGTERM (or after --cycles problems), then prints its per-stage
/// latency table and writes the histograms.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Problem (`toast-solver problems` lists them).
    #[arg(long)]
    problem: String,
    /// Service name prefix shared by the processes of one pipeline.
    #[arg(long, default_value = toast_shared::names::DEFAULT_PREFIX)]
    prefix: String,
    /// How long to wait for the warm start after the problem arrives, ms.
    #[arg(long, default_value_t = 50.0, value_parser = toast_shared::cli::parse_ms)]
    warm_deadline_ms: f64,
    /// Of each cycle, what to keep for the reply, ms: a solve's budget is what is left
    /// until the problem's deadline (the simulator's solver deadline) less this margin,
    /// unless --max-solve-ms fixes it. IPOPT checks its clock once per iteration, so a
    /// solve can overrun its budget by up to one iteration.
    #[arg(long, default_value_t = 5.0, value_parser = toast_shared::cli::parse_ms)]
    reply_margin_ms: f64,
    #[command(flatten)]
    wait: toast_shared::cli::WaitArgs,
    /// Stop (as on SIGTERM) when the process that started this one exits, however it
    /// exits: what the launch scripts pass, so that a killed script leaves nothing running.
    #[arg(long)]
    exit_with_parent: bool,
    /// Serve only the problems of this run (the simulator's --run): any other's, from
    /// another pipeline on the prefix or a rogue, are dropped and counted.
    #[arg(long)]
    run: Option<u64>,
    /// Stop after this many problems (default: until SIGINT/SIGTERM).
    #[arg(long)]
    cycles: Option<u64>,
    /// Directory for the latency histograms (solver-*.hgrm, solver-summary.json).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write a line to this file whenever the process's resident memory changed during
    /// a cycle (read after the answer is sent and the next shift prepared, off the
    /// critical path): seconds, the problem's seq, VmRSS and its change in kB, and how
    /// the cycle was answered. What `scripts/soak.sh` keeps, to name the solve that
    /// raised the memory. A path that cannot be created is refused at start; a write
    /// that fails later stops the trace, not the solver.
    #[arg(long)]
    memory_trace: Option<PathBuf>,
    /// File created once the ports are open (for launch scripts).
    #[arg(long)]
    ready_file: Option<PathBuf>,
    #[command(flatten)]
    set: SetArgs,
    /// Solve problems that cannot be feasible too (they run to their budget and fail).
    #[arg(long)]
    no_screen: bool,
    /// Solve the hard problem even where the problem lets a real-time solve soften some
    /// of its constraint blocks (its mission's soft blocks: by default those rows get
    /// slacks with an exact L1 penalty, so an instance without a feasible plan is
    /// answered with the plan of least violation instead of a proof of infeasibility).
    #[arg(long)]
    hard: bool,
    #[command(flatten)]
    ipopt: IpoptArgs,
}

const STAGES: [&str; 6] = [
    "simulator->solver transport",
    "predictor->solver transport",
    "wait for warm start",
    "ipopt solve",
    "solver overhead",
    // Of "ipopt solve", the answer's: IPOPT before its first iterate (`SolveWork::setup`).
    "ipopt set-up",
];

/// Runs the command.
pub fn run<R: Registry>(args: Args) -> Outcome {
    if args.exit_with_parent {
        toast_shared::process::exit_with_parent().map_err(Failure::internal)?;
    }
    if !(args.warm_deadline_ms.is_finite() && args.warm_deadline_ms >= 0.0) {
        return Err(Failure::input(format!("--warm-deadline-ms {} is not a duration", args.warm_deadline_ms)));
    }
    if !(args.reply_margin_ms.is_finite() && args.reply_margin_ms >= 0.0) {
        return Err(Failure::input(format!("--reply-margin-ms {} is not a duration", args.reply_margin_ms)));
    }
    args.ipopt.options().validate().map_err(Failure::input)?;
    let given = super::given(&args.set)?;
    R::run(&args.problem, &given, Serve(&args)).map_err(super::problem_failure)?
}

/// The predictor's lane's end of the warm-start service: with a run to serve, another
/// run's warm starts and announcements are dropped here, counted, before the server sees
/// them (they could take the place of this run's warm start kept for its problem, or
/// switch the solver to a race).
struct WarmInbox {
    receiver: Receiver<WarmStartHeader>,
    run: Option<u64>,
    foreign: Arc<AtomicU64>,
}

impl Inbox for WarmInbox {
    fn next(&mut self, timeout: Duration, take: &mut dyn FnMut(&WarmStartHeader, &[f64])) -> Result<bool, String> {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            match self.receiver.receive_within(left).map_err(|e| e.to_string())? {
                Some(m) if self.run.is_some_and(|r| r != m.user_header().run) => {
                    self.foreign.fetch_add(1, Ordering::Relaxed);
                    if left.is_zero() {
                        return Ok(false);
                    }
                }
                Some(m) => {
                    take(m.user_header(), m.payload());
                    return Ok(true);
                }
                None => return Ok(false),
            }
        }
    }
}

/// The trajectory publisher, shared by both lanes, and the clock readings of the
/// problem being answered.
struct TrajectoryOutbox {
    sender: Sender<TrajectoryHeader>,
    dims: Dims,
    received_ns: AtomicU64,
    sent_ns: AtomicU64,
    stages: Arc<Mutex<Stages>>,
}

impl Outbox for TrajectoryOutbox {
    fn send(&self, a: &Answer<'_>) -> Result<(), String> {
        let received = self.received_ns.load(Ordering::Acquire);
        {
            let mut stages = self.stages.lock();
            if let Some(w) = a.warm {
                stages.record(STAGES[1], since(w.sent_ns, a.warm_received_ns));
            }
            if let Some(s) = a.solution {
                stages.record(STAGES[5], s.work.setup.as_nanos() as u64);
            }
        }
        self.sender
            .send(|h, numbers| {
                a.write(TrajectoryMut::new(h, numbers, &self.dims));
                h.problem_received_ns = received;
                h.sent_ns = now_ns();
                h.wait_ns = if a.warm.is_some() { since(received, a.warm_received_ns) } else { 0 };
                self.sent_ns.store(h.sent_ns, Ordering::Release);
            })
            .map_err(|e| e.to_string())
    }
}

struct Serve<'a>(&'a Args);

impl ProblemTask for Serve<'_> {
    type Output = Outcome;

    fn run<P: Problem>(self, problem: P, settings: &ProblemSettings) -> Outcome {
        let args = self.0;
        let services = Services::new(&args.prefix).map_err(Failure::input)?;
        let margin = Duration::from_secs_f64(args.reply_margin_ms / 1e3);
        let warm_deadline = Duration::from_secs_f64(args.warm_deadline_ms / 1e3);
        let node = ipc::node("toast-solver").map_err(Failure::internal)?;
        let dims = {
            let nlp = toast_planner::Nlp::new(problem.clone()).map_err(Failure::input)?;
            Dims::new(nlp.problem().name(), settings.iter(), nlp.n_theta(), nlp.n_w(), nlp.n_g())
        };
        let problems =
            Receiver::<ProblemHeader>::open(&node, &services.problem, args.wait.wait()).map_err(Failure::internal)?;
        let warms = Receiver::<WarmStartHeader>::open(&node, &services.warm_start, args.wait.wait())
            .map_err(Failure::internal)?;
        let sender = Sender::<TrajectoryHeader>::open(&node, &services.trajectory, dims.trajectory_len())
            .map_err(Failure::internal)?;
        // Wakes the predictor's lane, which waits on the warm-start event.
        let notifier = ipc::Waker::open(&node, &services.warm_start).map_err(Failure::internal)?;
        let waker: crate::serving::Waker = Box::new(move || notifier.wake());
        let stages = Arc::new(Mutex::new(Stages::new("solver", &STAGES)));
        let outbox = Arc::new(TrajectoryOutbox {
            sender,
            dims,
            received_ns: AtomicU64::new(0),
            sent_ns: AtomicU64::new(0),
            stages: stages.clone(),
        });
        let foreign_warm = Arc::new(AtomicU64::new(0));
        let mut server = SolveServer::new(
            problem,
            settings,
            SolverOptions { elastic: !args.hard, ..args.ipopt.options() },
            margin,
            warm_deadline,
            Mailboxes {
                inbox: Box::new(WarmInbox { receiver: warms, run: args.run, foreign: foreign_warm.clone() }),
                outbox: Box::new(SharedOutbox(outbox.clone())),
                waker,
            },
        )
        .map_err(Failure::input)?
        .with_screen(!args.no_screen);
        // An --out the system refuses is refused now, in one line, not after the run.
        if let Some(dir) = args.out.as_deref() {
            stages.lock().finish_quietly(dir).map_err(Failure::output)?;
        }
        ipc::announce_ready(args.ready_file.as_deref()).map_err(Failure::output)?;
        {
            let mut s = stages.lock();
            s.note("warm-start deadline (ms)", args.warm_deadline_ms.to_string());
            s.note(
                "solve budget",
                match args.ipopt.max_solve_ms {
                    Some(ms) => format!("{ms} ms (--max-solve-ms)"),
                    None => format!("what is left until the cycle's deadline, less {} ms", args.reply_margin_ms),
                },
            );
        }
        let (mut answered, mut refused, mut fallbacks, mut screened, mut raced, mut own_won, mut iterates) =
            (0u64, 0u64, 0u64, 0u64, 0u64, 0u64, 0u64);
        let mut foreign = 0u64;
        // The problem of this cycle, copied out of shared memory (its buffer reused).
        let mut problem_msg: Owned<ProblemHeader> = Owned::new(ProblemHeader::default(), dims.problem_len());
        let mut saved = std::time::Instant::now();
        let mut trace = args.memory_trace.as_deref().map(MemoryTrace::create).transpose()?;
        while !ipc::stop_requested(&node) && args.cycles.is_none_or(|c| answered < c) {
            // Every few seconds the histograms reach the disk: a kill loses at most those.
            if let Some(dir) = args.out.as_deref()
                && saved.elapsed() >= Duration::from_secs(10)
            {
                stages.lock().finish_quietly(dir).map_err(Failure::output)?;
                saved = std::time::Instant::now();
            }
            // This run's newest problem: another run's never hides it.
            let ours = |h: &ProblemHeader| args.run.is_none_or(|r| r == h.run);
            let Some(p) = problems
                .receive_newest_within_where(Duration::from_millis(100), ours, &mut foreign)
                .map_err(Failure::internal)?
            else {
                continue;
            };
            let received = now_ns();
            stages.lock().record(STAGES[0], since(p.user_header().sent_ns, received));
            if let Err(e) = ProblemRef::new(p.user_header(), p.payload(), &dims) {
                refused += 1;
                eprintln!("toast-solver: refused problem {}: {e}", p.user_header().seq);
                continue;
            }
            problem_msg.copy_from(p.user_header(), p.payload());
            drop(p);
            let problem = problem_msg.view(&dims).map_err(Failure::internal)?;
            let seq = problem.header.seq;
            outbox.received_ns.store(received, Ordering::Release);
            let a = server.serve(&problem, received).map_err(Failure::internal)?;
            let sent = outbox.sent_ns.load(Ordering::Acquire);
            {
                let mut s = stages.lock();
                s.record(STAGES[2], a.waited_ns);
                if a.status == SolveStatus::ScreenedInfeasible {
                    screened += 1;
                } else {
                    s.record(STAGES[3], a.ipopt_ns);
                }
                s.record(STAGES[4], since(received, sent).saturating_sub(a.waited_ns + a.ipopt_ns));
            }
            if matches!(a.used, WarmUsed::FallbackLate | WarmUsed::FallbackInvalid) {
                fallbacks += 1;
            }
            raced += u64::from(a.raced);
            iterates += u64::from(a.iterate);
            own_won += u64::from(a.raced && a.lane == OWN_LANE);
            answered += 1;
            // Off the critical path: the next cycle's shift.
            server.prepare();
            // A trace that cannot be written any more is dropped, never the loop.
            if let Some(Err(e)) = trace.as_mut().map(|t| t.after(seq, &a)) {
                eprintln!("toast-solver: {e}; the memory trace stops here");
                trace = None;
            }
        }
        let (bad_warm, stale_warm) = server.warm_tallies();
        drop(server);
        eprintln!(
            "toast-solver: answered {answered} problems ({fallbacks} from its own cold start, {screened} screened \
             infeasible, {iterates} with a feasible iterate at their budget; {raced} raced, its own start first in \
             {own_won}), refused {refused} problems and \
             {bad_warm} warm starts, dropped {stale_warm} late ones, {foreign} problems and {} warm starts of other runs",
            foreign_warm.load(Ordering::Relaxed)
        );
        stages.lock().finish(args.out.as_deref()).map_err(Failure::output)
    }
}

/// `--memory-trace`: a line whenever the resident memory changed over a cycle.
struct MemoryTrace {
    file: std::io::BufWriter<std::fs::File>,
    path: PathBuf,
    start: std::time::Instant,
    last_kb: u64,
}

impl MemoryTrace {
    fn create(path: &std::path::Path) -> Result<Self, Failure> {
        let failed = |e: std::io::Error| Failure::output(format!("{}: {e}", path.display()));
        let mut file = std::io::BufWriter::new(std::fs::File::create(path).map_err(failed)?);
        let last_kb = toast_shared::process::resident_kb().unwrap_or(0);
        use std::io::Write;
        writeln!(file, "seconds\tseq\trss_kB\tchange_kB\tlane\tstatus\tstart\tipopt_ms\traced\titerate")
            .and_then(|()| writeln!(file, "0.000\t-\t{last_kb}\t0\t-\t-\t-\t-\t-\t-"))
            .and_then(|()| file.flush())
            .map_err(failed)?;
        Ok(Self { file, path: path.to_path_buf(), start: std::time::Instant::now(), last_kb })
    }

    fn after(&mut self, seq: u64, a: &crate::serving::Answered) -> Result<(), String> {
        let Some(kb) = toast_shared::process::resident_kb() else { return Ok(()) };
        if kb == self.last_kb {
            return Ok(());
        }
        use std::io::Write;
        let change = kb as i64 - self.last_kb as i64;
        self.last_kb = kb;
        writeln!(
            self.file,
            "{:.3}\t{seq}\t{kb}\t{change:+}\t{}\t{}\t{:?}\t{:.3}\t{}\t{}",
            self.start.elapsed().as_secs_f64(),
            a.lane,
            a.status.name(),
            a.used,
            a.ipopt_ns as f64 / 1e6,
            a.raced,
            a.iterate
        )
        .and_then(|()| self.file.flush())
        .map_err(|e| format!("{}: {e}", self.path.display()))
    }
}

/// The outbox handed to the server, sharing the adapter's.
struct SharedOutbox(Arc<TrajectoryOutbox>);

impl Outbox for SharedOutbox {
    fn send(&self, a: &Answer<'_>) -> Result<(), String> {
        self.0.send(a)
    }
}
