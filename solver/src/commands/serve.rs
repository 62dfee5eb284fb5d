//! `toast-solver serve`: the solver process of the online pipeline.

use super::{Failure, IpoptArgs, Outcome, parse_problem};
use std::path::PathBuf;
use std::time::Duration;
use toast_planner::{Ocp, ProblemKind, ProblemTask};
use toast_shared::clock::{now_ns, since};
use toast_shared::ipc::{self, Receiver, Sender};
use toast_shared::latency::Stages;
use toast_shared::msg::Dims;
use toast_shared::{ProblemMsg, Services, TrajectoryMsg, WarmStartMsg, WarmUsed, write_name};
use toast_solver::{SolveStatus, Solver, WarmStart};

/// Answer each ProblemMsg with a TrajectoryMsg, solved from the predictor's warm start.
///
/// For every problem the solver waits for the WarmStartMsg of the same sequence number
/// for at most --warm-deadline-ms (counted from the problem's arrival). If none comes,
/// or it is malformed (other sequence, lengths, theta echo, NaN), it solves from its own
/// cold start and says so in the trajectory (`fallback-late` / `fallback-invalid`): the
/// loop never stalls on the predictor. Stops on SIGINT/SIGTERM (or after --cycles
/// problems), then prints its per-stage latency table and writes the histograms.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Problem: rover or pdg.
    #[arg(long, value_parser = parse_problem)]
    problem: ProblemKind,
    /// Service name prefix shared by the processes of one pipeline.
    #[arg(long, default_value = toast_shared::names::DEFAULT_PREFIX)]
    prefix: String,
    /// How long to wait for the warm start after the problem arrives, ms.
    #[arg(long, default_value_t = 50.0)]
    warm_deadline_ms: f64,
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
    /// Rover obstacle clearance radius r_dist, m (SPEC default 0.075).
    #[arg(long)]
    r_dist: Option<f64>,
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

pub fn run(args: Args) -> Outcome {
    if args.r_dist.is_some() && args.problem != ProblemKind::Rover {
        return Err(Failure::input("--r-dist applies to the rover only"));
    }
    if !(args.warm_deadline_ms.is_finite() && args.warm_deadline_ms >= 0.0) {
        return Err(Failure::input(format!("--warm-deadline-ms {} is not a duration", args.warm_deadline_ms)));
    }
    args.problem.run(args.r_dist, Serve(&args))
}

struct Serve<'a>(&'a Args);

impl ProblemTask for Serve<'_> {
    type Output = Outcome;

    fn run<P: Ocp + Clone + 'static>(self, problem: P) -> Outcome {
        let args = self.0;
        let services = Services::new(&args.prefix).map_err(Failure::input)?;
        let mut solver = Solver::new(problem, args.ipopt.options()).map_err(Failure::input)?;
        let nlp = solver.nlp();
        let dims = Dims::new(nlp.problem().name(), nlp.n_theta(), nlp.n_w(), nlp.n_g())
            .ok_or_else(|| Failure::internal("no wire code"))?;
        let node = ipc::node("toast-solver").map_err(Failure::internal)?;
        let problems = Receiver::<ProblemMsg>::open(&node, &services.problem, args.spin).map_err(Failure::internal)?;
        let warms =
            Receiver::<WarmStartMsg>::open(&node, &services.warm_start, args.spin).map_err(Failure::internal)?;
        let out = Sender::<TrajectoryMsg>::open(&node, &services.trajectory).map_err(Failure::internal)?;
        ipc::announce_ready(args.ready_file.as_deref()).map_err(Failure::internal)?;
        let mut stages = Stages::new("solver", &STAGES);
        let deadline = Duration::from_secs_f64(args.warm_deadline_ms / 1e3);
        let (mut answered, mut refused, mut fallbacks) = (0u64, 0u64, 0u64);
        let mut theta = vec![0.0; dims.n_theta];
        while !ipc::stop_requested(&node) && args.cycles.is_none_or(|c| answered < c) {
            let Some(p) = problems.receive_newest_within(Duration::from_millis(100)).map_err(Failure::internal)? else {
                continue;
            };
            let received = now_ns();
            stages.record(STAGES[0], since(p.sent_ns, received));
            if let Err(e) = p.check(&dims) {
                refused += 1;
                eprintln!("toast-solver: refused problem {}: {e}", p.seq);
                continue;
            }
            theta.copy_from_slice(p.theta());
            let problem_msg = *p;
            drop(p);

            // The warm start of this very problem, until the deadline.
            let mut used = WarmUsed::FallbackLate;
            let mut warm = None;
            loop {
                let left = deadline.saturating_sub(Duration::from_nanos(since(received, now_ns())));
                let Some(w) = warms.receive_within(left).map_err(Failure::internal)? else { break };
                if w.seq < problem_msg.seq {
                    continue; // an earlier cycle's, arrived late
                }
                match w.check(&problem_msg, &dims) {
                    Ok(()) => {
                        stages.record(STAGES[1], since(w.sent_ns, now_ns()));
                        used = WarmUsed::Predictor;
                        warm = Some(w);
                    }
                    Err(e) => {
                        eprintln!("toast-solver: problem {}: refused warm start: {e}", problem_msg.seq);
                        used = WarmUsed::FallbackInvalid;
                    }
                }
                break;
            }
            let warm_received = if warm.is_some() { now_ns() } else { 0 };
            let wait = since(received, now_ns());
            stages.record(STAGES[2], wait);
            if used != WarmUsed::Predictor {
                fallbacks += 1;
            }

            let result = match &warm {
                Some(w) => solver.solve_warm(
                    &theta,
                    WarmStart { w: &w.w[..dims.n_w], lambda: &w.lambda[..dims.n_g], nu: &w.nu[..dims.n_w] },
                ),
                None => solver.solve_cold(&theta),
            };
            let (status, solution) = match result {
                Ok(s) => (s.status, Some(s)),
                Err(e) => {
                    eprintln!("toast-solver: problem {}: {e}", problem_msg.seq);
                    (SolveStatus::InternalError, None)
                }
            };
            stages.record(STAGES[3], solution.map_or(0, |s| s.solve_time.as_nanos() as u64));
            let sent = out
                .send(|t| {
                    t.seq = problem_msg.seq;
                    t.problem_sent_ns = problem_msg.sent_ns;
                    t.problem_received_ns = received;
                    t.warm_received_ns = warm_received;
                    t.wait_ns = wait;
                    t.problem = dims.problem;
                    (t.n_w, t.n_g) = (dims.n_w as u32, dims.n_g as u32);
                    t.warm = used as u32;
                    t.status = status.code();
                    if let Some(w) = &warm {
                        t.warm_sent_ns = w.sent_ns;
                        t.warm_source = w.source;
                        t.predictor_compute_ns = w.compute_ns;
                        t.predictor = w.predictor;
                    } else {
                        write_name(&mut t.predictor, "");
                    }
                    if let Some(s) = solution {
                        t.cost = s.cost;
                        t.iterations = s.iterations as u32;
                        t.ipopt_ns = s.solve_time.as_nanos() as u64;
                        t.w[..dims.n_w].copy_from_slice(&s.w);
                        t.lambda[..dims.n_g].copy_from_slice(&s.lambda);
                        t.nu[..dims.n_w].copy_from_slice(&s.nu);
                    }
                    t.sent_ns = now_ns();
                    since(received, t.sent_ns).saturating_sub(wait + t.ipopt_ns)
                })
                .map_err(Failure::internal)?;
            stages.record(STAGES[4], sent);
            drop(warm);
            answered += 1;
        }
        eprintln!(
            "toast-solver: answered {answered} problems ({fallbacks} from its own cold start), refused {refused}"
        );
        stages.finish(args.out.as_deref()).map_err(Failure::internal)
    }
}
