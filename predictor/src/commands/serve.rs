//! `toast-predictor serve`: the predictor process of the online pipeline.

use super::{Failure, Outcome};
use std::path::PathBuf;
use std::time::{Duration, Instant};
use toast_planner::{Nlp, Ocp, ProblemKind, ProblemTask};
use toast_predictor::infer::Predictor;
use toast_predictor::model_file::{ModelFile, model_paths};
use toast_shared::clock::{now_ns, since};
use toast_shared::ipc::{self, Received, Receiver, Sender};
use toast_shared::latency::Stages;
use toast_shared::msg::Dims;
use toast_shared::{ProblemMsg, Services, TrajectoryMsg, WarmSource, WarmStartMsg, write_name};

/// Answer each ProblemMsg with a WarmStartMsg: a trained model's prediction (network +
/// rollout) or a baseline.
///
/// Baselines: `cold` sends the problem's cold start of SPEC.md (what the solver would
/// use anyway, through the whole pipeline); `shift` sends the previous cycle's
/// trajectory shifted by one node (classic MPC warm starting; the first cycle of a
/// scenario is cold). Any number of predictors may be swapped in and out while the
/// simulator and solver run: the solver falls back to its own cold start meanwhile.
/// Stops on SIGINT/SIGTERM, then prints its latency table and writes the histograms.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model stem (MODEL.json + MODEL.safetensors).
    #[arg(long, conflicts_with = "baseline", required_unless_present = "baseline")]
    model: Option<PathBuf>,
    /// A baseline instead of a model: cold or shift.
    #[arg(long, value_parser = ["cold", "shift"])]
    baseline: Option<String>,
    /// Problem: rover or pdg (with --model, taken from the model file).
    #[arg(long)]
    problem: Option<String>,
    /// Service name prefix shared by the processes of one pipeline.
    #[arg(long, default_value = toast_shared::names::DEFAULT_PREFIX)]
    prefix: String,
    /// Name sent with each warm start (default: the model's file name or the baseline).
    #[arg(long)]
    name: Option<String>,
    /// Poll shared memory instead of blocking on events: lowest latency, costs a core.
    #[arg(long)]
    spin: bool,
    /// Directory for the latency histograms (predictor-*.hgrm, predictor-summary.json).
    #[arg(long)]
    out: Option<PathBuf>,
    /// File created once the model is loaded and the ports are open.
    #[arg(long)]
    ready_file: Option<PathBuf>,
    /// Rover obstacle clearance radius r_dist, m (SPEC default 0.075).
    #[arg(long)]
    r_dist: Option<f64>,
    /// Overrides of the model's warm-start conditioning.
    #[command(flatten)]
    conditioning: super::ConditioningArgs,
}

const STAGES: [&str; 3] = ["simulator->predictor transport", "predictor compute", "predictor overhead"];

/// What produces the warm starts.
enum Source<P: Ocp> {
    Network(Box<Predictor<P>>),
    Cold,
    Shift,
}

pub fn run(args: Args) -> Outcome {
    let mut kind = args.problem.as_deref().map(str::parse::<ProblemKind>).transpose().map_err(Failure::input)?;
    if let Some(model) = &args.model {
        let json = model_paths(model).0;
        let file = ModelFile::read(&json).map_err(Failure::input)?;
        let from_model: ProblemKind = file.problem.parse().map_err(Failure::input)?;
        if kind.is_some_and(|k| k != from_model) {
            return Err(Failure::input(format!(
                "{} is a {from_model} model, not {}",
                json.display(),
                kind.unwrap_or(from_model)
            )));
        }
        kind = Some(from_model);
    }
    let kind = kind.ok_or_else(|| Failure::input("--problem is needed with --baseline"))?;
    if args.r_dist.is_some() && kind != ProblemKind::Rover {
        return Err(Failure::input("--r-dist applies to the rover only"));
    }
    kind.run(args.r_dist, Serve(&args))
}

struct Serve<'a>(&'a Args);

impl ProblemTask for Serve<'_> {
    type Output = Outcome;

    fn run<P: Ocp + Clone + 'static>(self, problem: P) -> Outcome {
        let args = self.0;
        let services = Services::new(&args.prefix).map_err(Failure::input)?;
        let mut nlp = Nlp::new(problem.clone()).map_err(Failure::internal)?;
        let (mut source, default_name) = match (&args.model, args.baseline.as_deref()) {
            (Some(m), _) => {
                let mut p = Predictor::load(m, problem).map_err(Failure::input)?;
                p.condition(args.conditioning.get());
                let name = m.file_name().map_or_else(|| m.display().to_string(), |n| n.to_string_lossy().into_owned());
                (Source::Network(Box::new(p)), name)
            }
            (None, Some("shift")) => (Source::Shift, "shift".to_string()),
            _ => (Source::Cold, "cold".to_string()),
        };
        let name = args.name.clone().unwrap_or(default_name);
        let dims = Dims::new(nlp.problem().name(), nlp.n_theta(), nlp.n_w(), nlp.n_g())
            .ok_or_else(|| Failure::internal("no wire code"))?;
        let node = ipc::node("toast-predictor").map_err(Failure::internal)?;
        let problems = Receiver::<ProblemMsg>::open(&node, &services.problem, args.spin).map_err(Failure::internal)?;
        let trajectories = match source {
            Source::Shift => {
                Some(Receiver::<TrajectoryMsg>::open(&node, &services.trajectory, false).map_err(Failure::internal)?)
            }
            _ => None,
        };
        let out = Sender::<WarmStartMsg>::open(&node, &services.warm_start).map_err(Failure::internal)?;
        ipc::announce_ready(args.ready_file.as_deref()).map_err(Failure::internal)?;
        eprintln!("toast-predictor: serving {name} for {}", nlp.problem().name());
        let mut stages = Stages::new("predictor", &STAGES);
        // The shift baseline's memory: the newest valid trajectory, kept in shared memory.
        let mut last: Option<Received<TrajectoryMsg>> = None;
        let (mut answered, mut refused) = (0u64, 0u64);
        while !ipc::stop_requested(&node) {
            let Some(p) = problems.receive_newest_within(Duration::from_millis(100)).map_err(Failure::internal)? else {
                continue;
            };
            let received = now_ns();
            stages.record(STAGES[0], since(p.sent_ns, received));
            if let Err(e) = p.check(&dims) {
                refused += 1;
                eprintln!("toast-predictor: refused problem {}: {e}", p.seq);
                continue;
            }
            if let Some(rx) = &trajectories {
                while let Some(t) = rx.try_receive().map_err(Failure::internal)? {
                    if t.check(&dims).is_ok() {
                        last = Some(t);
                    }
                }
            }
            let started = Instant::now();
            let mut compute = 0;
            let result = out.send(|m| {
                m.seq = p.seq;
                m.problem_sent_ns = p.sent_ns;
                m.received_ns = received;
                m.problem = dims.problem;
                m.n_theta = p.n_theta;
                (m.n_w, m.n_g) = (dims.n_w as u32, dims.n_g as u32);
                m.theta = p.theta;
                write_name(&mut m.predictor, &name);
                let theta = p.theta();
                let (w, lambda, nu) = (&mut m.w[..dims.n_w], &mut m.lambda[..dims.n_g], &mut m.nu[..dims.n_w]);
                let kind = match &mut source {
                    Source::Network(pred) => pred.predict(theta).map(|()| {
                        w.copy_from_slice(&pred.w);
                        lambda.copy_from_slice(&pred.lambda);
                        nu.copy_from_slice(&pred.nu);
                        WarmSource::Network
                    }),
                    Source::Shift if p.mpc_step > 0 && last.as_ref().is_some_and(|t| t.seq + 1 == p.seq) => {
                        let t = last.as_ref().expect("checked");
                        nlp.shift(&t.w[..dims.n_w], &t.lambda[..dims.n_g], &t.nu[..dims.n_w], w, lambda, nu);
                        Ok(WarmSource::Shift)
                    }
                    Source::Shift | Source::Cold => nlp.set_theta(theta).map(|()| {
                        nlp.cold_start(w);
                        WarmSource::Cold
                    }),
                };
                compute = started.elapsed().as_nanos() as u64;
                m.compute_ns = compute;
                m.source = kind.as_ref().map_or(0, |k| *k as u32);
                m.sent_ns = now_ns();
                kind
            });
            match result.map_err(Failure::internal)? {
                Ok(_) => answered += 1,
                Err(e) => {
                    refused += 1;
                    eprintln!("toast-predictor: problem {}: {e}", p.seq);
                }
            }
            stages.record(STAGES[1], compute);
            stages.record(STAGES[2], since(received, now_ns()).saturating_sub(compute));
        }
        eprintln!("toast-predictor: answered {answered} problems, refused {refused}");
        stages.finish(args.out.as_deref()).map_err(Failure::internal)
    }
}
