//! `toast-predictor serve`: the predictor process of the online pipeline, the IPC adapter
//! of [`WarmStarter`].

use super::{Failure, Outcome};
use crate::infer::Predictor;
use crate::model_file::{ModelFile, model_paths};
use crate::serving::{Source, WarmStarter};
use std::path::PathBuf;
use std::time::{Duration, Instant};
use toast_planner::{Problem, ProblemSettings, ProblemTask, Registry};
use toast_shared::cli::SetArgs;
use toast_shared::clock::{now_ns, since};
use toast_shared::ipc::{self, Receiver, Sender};
use toast_shared::latency::Stages;
use toast_shared::msg::{ProblemRef, WarmStartMut};
use toast_shared::{ProblemHeader, Services, TrajectoryHeader, WarmStartHeader};

/// Answer each problem with a warm start: a trained model's prediction (network +
/// rollout) or a baseline.
///
/// Baselines: `cold` sends the problem's cold start of SPEC.md (what the solver would
/// use anyway, through the whole pipeline); `shift` sends the previous cycle's
/// trajectory shifted by one node (classic MPC warm starting; the first cycle of a
/// scenario is cold). With --select the model's prediction competes with the shifted
/// last trajectory and its shifted controls rolled out from the new state (the lander:
/// also what is left of its last plan re-timed over the new horizon): each is
/// scored by its merit (IPOPT's optimality error at the new theta, its dual part after a
/// least-squares correction of the equality multipliers); of the plans the one of least
/// primal part is taken, ties to the shift, and the prediction is sent instead where its
/// merit is below a fifth of that plan's. With --race (the portfolio) the model's
/// prediction is sent as it is and the solver races it against its own shift, on the
/// other core; the first to converge answers. With --race --select the race's warm
/// start is the selection's best among all but the shift (which the solver's own lane
/// solves already): the rollout, the re-timed plan or the prediction. Any number of predictors may be swapped in and
/// out while the simulator and solver run: the solver falls back to its own cold start
/// meanwhile.
/// Stops on SIGINT/SIGTERM, then prints its latency table and writes the histograms.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model stem (MODEL.json + MODEL.safetensors, or an ONNX model's MODEL.json + the
    /// .onnx file it names; docs/onnx.md).
    #[arg(long, conflicts_with = "baseline", required_unless_present = "baseline")]
    model: Option<PathBuf>,
    /// A baseline instead of a model: cold or shift.
    #[arg(long, value_parser = ["cold", "shift"])]
    baseline: Option<String>,
    /// Select by merit among the model's prediction, the shift and the shifted controls'
    /// rollout (needs --model; default name: select:<model>).
    #[arg(long, requires = "model", conflicts_with = "baseline")]
    select: bool,
    /// Race: ask the solver to start from its own start (the shift of its last answer,
    /// or the cold start) at once and to race this predictor's warm starts against it,
    /// answering with the first to converge (the portfolio; needs --model; default
    /// name: race:<model>). With --select, the warm start raced is the selection's best
    /// but the shift (default name: race-select:<model>).
    #[arg(long, requires = "model", conflicts_with = "baseline")]
    race: bool,
    /// Problem (with --model, taken from the model file; `toast-solver problems` lists
    /// them).
    #[arg(long)]
    problem: Option<String>,
    /// Service name prefix shared by the processes of one pipeline.
    #[arg(long, default_value = toast_shared::names::DEFAULT_PREFIX)]
    prefix: String,
    /// Name sent with each warm start (default: the model's file name or the baseline).
    #[arg(long)]
    name: Option<String>,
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
    /// Directory for the latency histograms (predictor-*.hgrm, predictor-summary.json).
    #[arg(long)]
    out: Option<PathBuf>,
    /// File created once the model is loaded and the ports are open.
    #[arg(long)]
    ready_file: Option<PathBuf>,
    /// The problem's settings (with --model, the model's unless given here).
    #[command(flatten)]
    set: SetArgs,
    /// Overrides of the model's warm-start conditioning.
    #[command(flatten)]
    conditioning: super::ConditioningArgs,
}

const STAGES: [&str; 3] = ["simulator->predictor transport", "predictor compute", "predictor overhead"];

/// Runs the command.
pub fn run<R: Registry>(args: Args) -> Outcome {
    if args.exit_with_parent {
        toast_shared::process::exit_with_parent().map_err(Failure::internal)?;
    }
    let mut problem = args.problem.clone();
    let mut settings = super::given(&args.set)?;
    if let Some(model) = &args.model {
        let json = model_paths(model).0;
        let file = ModelFile::read(&json).map_err(Failure::input)?;
        if problem.as_ref().is_some_and(|p| *p != file.problem) {
            return Err(Failure::input(format!(
                "{} is a {} model, not {}",
                json.display(),
                file.problem,
                problem.unwrap_or_default()
            )));
        }
        problem = Some(file.problem.clone());
        settings = file.problem_settings.overridden_by(&settings);
    }
    let problem = problem.ok_or_else(|| Failure::input("--problem is needed with --baseline"))?;
    R::run(&problem, &settings, Serve(&args)).map_err(super::problem_failure)?
}

struct Serve<'a>(&'a Args);

impl ProblemTask for Serve<'_> {
    type Output = Outcome;

    fn run<P: Problem>(self, problem: P, settings: &ProblemSettings) -> Outcome {
        let args = self.0;
        let services = Services::new(&args.prefix).map_err(Failure::input)?;
        let (source, default_name) = match (&args.model, args.baseline.as_deref()) {
            (Some(m), _) => {
                let mut p = Predictor::load(m, problem.clone()).map_err(Failure::input)?;
                p.condition(args.conditioning.get());
                let name = m.file_name().map_or_else(|| m.display().to_string(), |n| n.to_string_lossy().into_owned());
                if args.select && args.race {
                    (Source::Select(Box::new(p)), format!("race-select:{name}"))
                } else if args.select {
                    (Source::Select(Box::new(p)), format!("select:{name}"))
                } else if args.race {
                    (Source::Network(Box::new(p)), format!("race:{name}"))
                } else {
                    (Source::Network(Box::new(p)), name)
                }
            }
            (None, Some("shift")) => (Source::Shift, "shift".to_string()),
            _ => (Source::Cold, "cold".to_string()),
        };
        let name = args.name.clone().unwrap_or(default_name);
        let mut starter =
            WarmStarter::new(problem, settings, source, &name).map_err(Failure::internal)?.racing(args.race);
        let dims = *starter.dims();
        let node = ipc::node("toast-predictor").map_err(Failure::internal)?;
        let problems =
            Receiver::<ProblemHeader>::open(&node, &services.problem, args.wait.wait()).map_err(Failure::internal)?;
        let trajectories = if starter.wants_trajectories() {
            Some(
                Receiver::<TrajectoryHeader>::open(&node, &services.trajectory, ipc::Wait::Block)
                    .map_err(Failure::internal)?,
            )
        } else {
            None
        };
        let out =
            Sender::<WarmStartHeader>::open(&node, &services.warm_start, dims.warm_len()).map_err(Failure::internal)?;
        // The solver learns how to serve this predictor before its first problem.
        out.send(|h, numbers| {
            starter.hello(WarmStartMut::new(h, numbers, &dims));
            // The run it serves: a solver of another run ignores the announcement.
            h.run = args.run.unwrap_or(0);
        })
        .map_err(Failure::internal)?;
        let mut stages = Stages::new("predictor", &STAGES);
        // An --out the system refuses is refused now, in one line, not after the run.
        if let Some(dir) = args.out.as_deref() {
            stages.finish_quietly(dir).map_err(Failure::output)?;
        }
        ipc::announce_ready(args.ready_file.as_deref()).map_err(Failure::output)?;
        eprintln!("toast-predictor: serving {name} for {} ({settings})", starter.problem().name());
        let (mut answered, mut refused, mut foreign, mut foreign_plans) = (0u64, 0u64, 0u64, 0u64);
        let mut saved = Instant::now();
        while !ipc::stop_requested(&node) {
            // Every few seconds the histograms reach the disk: a kill loses at most those.
            if let Some(dir) = args.out.as_deref()
                && saved.elapsed() >= Duration::from_secs(10)
            {
                stages.finish_quietly(dir).map_err(Failure::output)?;
                saved = Instant::now();
            }
            // This run's newest problem: another run's never hides it.
            let ours = |run: u64| args.run.is_none_or(|r| r == run);
            let Some(p) = problems
                .receive_newest_within_where(Duration::from_millis(100), |h| ours(h.run), &mut foreign)
                .map_err(Failure::internal)?
            else {
                continue;
            };
            let received = now_ns();
            stages.record(STAGES[0], since(p.user_header().sent_ns, received));
            if let Some(rx) = &trajectories {
                while let Some(t) = rx.try_receive().map_err(Failure::internal)? {
                    if ours(t.user_header().run) {
                        starter.observe(t.user_header(), t.payload());
                    } else {
                        foreign_plans += 1;
                    }
                }
            }
            let problem = match ProblemRef::new(p.user_header(), p.payload(), &dims) {
                Ok(problem) => problem,
                Err(e) => {
                    refused += 1;
                    eprintln!("toast-predictor: refused problem {}: {e}", p.user_header().seq);
                    continue;
                }
            };
            let started = Instant::now();
            let mut compute = 0;
            let result = out.send(|h, numbers| {
                let source = starter.answer(&problem, WarmStartMut::new(h, numbers, &dims));
                compute = started.elapsed().as_nanos() as u64;
                h.received_ns = received;
                h.compute_ns = compute;
                h.sent_ns = now_ns();
                source
            });
            match result.map_err(Failure::internal)? {
                Ok(_) => answered += 1,
                Err(e) => {
                    refused += 1;
                    eprintln!("toast-predictor: problem {}: {e}", problem.header.seq);
                }
            }
            stages.record(STAGES[1], compute);
            stages.record(STAGES[2], since(received, now_ns()).saturating_sub(compute));
        }
        eprintln!(
            "toast-predictor: answered {answered} problems, refused {refused}, dropped {foreign} problems and \
             {foreign_plans} trajectories of other runs"
        );
        stages.finish(args.out.as_deref()).map_err(Failure::output)
    }
}
