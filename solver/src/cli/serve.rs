//! `toast-solver serve`: the solver process of the online pipeline, the IPC adapter of
//! [`SolveServer`].

use super::{Failure, IpoptArgs, Outcome};
use crate::SolveStatus;
use crate::serving::{SolveServer, Verdict};
use std::path::PathBuf;
use std::time::Duration;
use toast_planner::{Problem, ProblemSettings, ProblemTask, Registry};
use toast_shared::cli::SetArgs;
use toast_shared::clock::{now_ns, since};
use toast_shared::ipc::{self, Receiver, Sender};
use toast_shared::latency::Stages;
use toast_shared::msg::{Owned, ProblemRef, TrajectoryMut, WarmStartRef};
use toast_shared::{ProblemHeader, Services, TrajectoryHeader, WarmStartHeader, WarmUsed};

/// Answer each ProblemMsg with a TrajectoryMsg, solved from the predictor's warm start.
///
/// For every problem the solver waits for the WarmStartMsg of the same sequence number
/// for at most --warm-deadline-ms (counted from the problem's arrival). If none comes,
/// or it is malformed (other sequence, lengths, theta echo, NaN), it solves from its own
/// cold start and says so in the trajectory (`fallback-late` / `fallback-invalid`): the
/// loop never stalls on the predictor. Nor on IPOPT: each solve gets what is left of its
/// cycle (see --reply-margin-ms, --max-solve-ms) and one that runs out answers with its
/// last iterate as `Maximum_WallTime_Exceeded`, which the simulator does not follow.
/// A problem that cannot be feasible (the lander short of the fuel the minimum thrust
/// burns over the horizon, an initial state outside its bounds) is answered at once as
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
    #[arg(long, default_value_t = 50.0)]
    warm_deadline_ms: f64,
    /// Of each cycle, what to keep for the reply, ms: a solve's budget is what is left
    /// until the problem's deadline (the simulator's solver deadline) less this margin,
    /// unless --max-solve-ms fixes it. IPOPT checks its clock once per iteration, so a
    /// solve can overrun its budget by up to one iteration.
    #[arg(long, default_value_t = 5.0)]
    reply_margin_ms: f64,
    /// Poll shared memory instead of blocking on events: lowest latency, costs a core.
    #[arg(long)]
    spin: bool,
    /// Stop after this many problems (default: until SIGINT/SIGTERM).
    #[arg(long)]
    cycles: Option<u64>,
    /// Directory for the latency histograms (solver-*.hgrm, solver-summary.json).
    #[arg(long)]
    out: Option<PathBuf>,
    /// File created once the ports are open (for launch scripts).
    #[arg(long)]
    ready_file: Option<PathBuf>,
    #[command(flatten)]
    set: SetArgs,
    /// Solve problems that cannot be feasible too (they run to their budget and fail).
    #[arg(long)]
    no_screen: bool,
    #[command(flatten)]
    ipopt: IpoptArgs,
}

const STAGES: [&str; 5] = [
    "simulator->solver transport",
    "predictor->solver transport",
    "wait for warm start",
    "ipopt solve",
    "solver overhead",
];

/// Runs the command.
pub fn run<R: Registry>(args: Args) -> Outcome {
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

struct Serve<'a>(&'a Args);

impl ProblemTask for Serve<'_> {
    type Output = Outcome;

    fn run<P: Problem>(self, problem: P, settings: &ProblemSettings) -> Outcome {
        let args = self.0;
        let services = Services::new(&args.prefix).map_err(Failure::input)?;
        let margin = Duration::from_secs_f64(args.reply_margin_ms / 1e3);
        let mut server = SolveServer::new(problem, settings, args.ipopt.options(), margin)
            .map_err(Failure::input)?
            .with_screen(!args.no_screen);
        let dims = *server.dims();
        let node = ipc::node("toast-solver").map_err(Failure::internal)?;
        let problems =
            Receiver::<ProblemHeader>::open(&node, &services.problem, args.spin).map_err(Failure::internal)?;
        let warms =
            Receiver::<WarmStartHeader>::open(&node, &services.warm_start, args.spin).map_err(Failure::internal)?;
        let out = Sender::<TrajectoryHeader>::open(&node, &services.trajectory, dims.trajectory_len())
            .map_err(Failure::internal)?;
        ipc::announce_ready(args.ready_file.as_deref()).map_err(Failure::internal)?;
        let mut stages = Stages::new("solver", &STAGES);
        stages.note("warm-start deadline (ms)", args.warm_deadline_ms.to_string());
        stages.note(
            "solve budget",
            match args.ipopt.max_solve_ms {
                Some(ms) => format!("{ms} ms (--max-solve-ms)"),
                None => format!("what is left until the cycle's deadline, less {} ms", args.reply_margin_ms),
            },
        );
        let deadline = Duration::from_secs_f64(args.warm_deadline_ms / 1e3);
        let (mut answered, mut refused, mut fallbacks, mut screened) = (0u64, 0u64, 0u64, 0u64);
        // The problem of this cycle, copied out of shared memory (its buffer reused).
        let mut problem_msg: Owned<ProblemHeader> = Owned::new(ProblemHeader::default(), dims.problem_len());
        while !ipc::stop_requested(&node) && args.cycles.is_none_or(|c| answered < c) {
            let Some(p) = problems.receive_newest_within(Duration::from_millis(100)).map_err(Failure::internal)? else {
                continue;
            };
            let received = now_ns();
            stages.record(STAGES[0], since(p.user_header().sent_ns, received));
            if let Err(e) = ProblemRef::new(p.user_header(), p.payload(), &dims) {
                refused += 1;
                eprintln!("toast-solver: refused problem {}: {e}", p.user_header().seq);
                continue;
            }
            problem_msg.copy_from(p.user_header(), p.payload());
            drop(p);
            let problem = problem_msg.view(&dims).map_err(Failure::internal)?;
            let seq = problem.header.seq;

            // The warm start of this very problem, until the deadline.
            let mut fallback = WarmUsed::FallbackLate;
            let mut warm = None;
            loop {
                let left = deadline.saturating_sub(Duration::from_nanos(since(received, now_ns())));
                let Some(w) = warms.receive_within(left).map_err(Failure::internal)? else { break };
                match server.judge(&problem, w.user_header(), w.payload()) {
                    Verdict::Stale => continue,
                    Verdict::Use => {
                        stages.record(STAGES[1], since(w.user_header().sent_ns, now_ns()));
                        warm = Some(w);
                    }
                    Verdict::Refuse(e) => {
                        eprintln!("toast-solver: problem {seq}: refused warm start: {e}");
                        fallback = WarmUsed::FallbackInvalid;
                    }
                }
                break;
            }
            let warm_received = if warm.is_some() { now_ns() } else { 0 };
            let wait = since(received, now_ns());
            stages.record(STAGES[2], wait);
            let warm_view = match &warm {
                Some(w) => {
                    Some(WarmStartRef::new(w.user_header(), w.payload(), &problem, &dims).map_err(Failure::internal)?)
                }
                None => None,
            };
            let mut solved = None;
            let sent = out
                .send(|h, numbers| {
                    let budget = server.budget(&problem, now_ns());
                    let t = TrajectoryMut::new(h, numbers, &dims);
                    let a = server.answer(&problem, warm_view.as_ref(), fallback, budget, t);
                    h.problem_received_ns = received;
                    h.warm_received_ns = warm_received;
                    h.wait_ns = wait;
                    h.sent_ns = now_ns();
                    solved = Some(a);
                    since(received, h.sent_ns).saturating_sub(wait + a.ipopt_ns)
                })
                .map_err(Failure::internal)?;
            let a = solved.ok_or_else(|| Failure::internal("no answer written"))?;
            if a.status == SolveStatus::ScreenedInfeasible {
                screened += 1;
            } else {
                stages.record(STAGES[3], a.ipopt_ns);
            }
            stages.record(STAGES[4], sent);
            if a.used != WarmUsed::Predictor {
                fallbacks += 1;
            }
            drop(warm);
            answered += 1;
        }
        eprintln!(
            "toast-solver: answered {answered} problems ({fallbacks} from its own cold start, {screened} screened \
             infeasible), refused {refused}"
        );
        stages.finish(args.out.as_deref()).map_err(Failure::internal)
    }
}
