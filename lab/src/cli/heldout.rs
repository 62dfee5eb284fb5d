//! `toast-lab heldout`.

use super::eval::progress_bar;
use super::{Failure, Outcome};
use crate::heldout::{HeldoutOptions, heldout_side_by_side, side_by_side_markdown};
use std::path::{Path, PathBuf};
use toast_planner::{Problem, ProblemSettings, ProblemTask, Registry};
use toast_predictor::model_file::{ModelFile, model_paths};
use toast_solver::SolverOptions;

/// Measure a model on fresh seeds: instances sampled from seeds no dataset used, each
/// solved cold and warm from the model's prediction by one IPOPT in this process (the
/// orders alternating), as toast-solver serve would solve them.
///
/// Without --seed, --seeds fresh seeds are drawn at random (from the clock and the
/// process id) and printed and recorded: a figure is reported with the seed it comes
/// from, never on a seed an earlier decision looked at. Prints one row per seed (the
/// iteration and time reductions, statuses, the largest warm solve against the cold
/// mean, the cost of an iteration) and the mean and range over the seeds; writes
/// OUT/heldout.json (every solve) and OUT/heldout.md.
///
/// With --against M2 (repeatable), every instance is also solved warm from each further
/// model, in the same process and against the same cold solves, the order of the solves
/// rotating: the way to compare two models (separate runs move the same cold solves by a
/// third on a shared machine). Their reports go to OUT/against-K/ (K = 1, 2, ...) and the
/// comparison, per seed and each model's difference from --model, to
/// OUT/side-by-side.md.
///
/// Example: toast-lab heldout --model models/rover-ff-lagrangian-mse --against out/my-rover-ff
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model stem (MODEL.json + MODEL.safetensors).
    #[arg(long)]
    model: PathBuf,
    /// Further models of the same problem, solved warm on the same instances (repeatable).
    #[arg(long)]
    against: Vec<PathBuf>,
    /// Sampling seeds (repeatable); default: --seeds fresh ones, drawn at random.
    #[arg(long = "seed")]
    seed: Vec<u64>,
    /// How many fresh seeds to draw where no --seed is given.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..=100))]
    seeds: u64,
    /// Instances per seed.
    #[arg(long, default_value_t = 150, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    count: u64,
    /// Linear solver of IPOPT's KKT systems (faer or mumps).
    #[arg(long, default_value = toast_solver::DEFAULT_LINEAR_SOLVER,
          value_parser = clap::builder::PossibleValuesParser::new(toast_solver::LINEAR_SOLVERS))]
    linear_solver: String,
    /// Output directory (default: MODEL.heldout next to the model).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Overrides of the model's warm-start conditioning.
    #[command(flatten)]
    conditioning: toast_predictor::cli::ConditioningArgs,
}

struct Run<'a>(&'a Args, Vec<u64>, PathBuf);

impl ProblemTask for Run<'_> {
    type Output = Outcome;

    fn run<P: Problem>(self, problem: P, settings: &ProblemSettings) -> Outcome {
        let (a, seeds, out) = (self.0, self.1, &self.2);
        let solver = SolverOptions { linear_solver: a.linear_solver.clone(), ..SolverOptions::default() };
        solver.validate().map_err(Failure::input)?;
        let options =
            HeldoutOptions { seeds: seeds.clone(), count: a.count, solver, conditioning: a.conditioning.get() };
        // The output folder and every model first: a refusal is the only line printed.
        std::fs::create_dir_all(out).map_err(|e| Failure::output(format!("{}: {e}", out.display())))?;
        let stems: Vec<&Path> = std::iter::once(&a.model).chain(&a.against).map(PathBuf::as_path).collect();
        let bar = progress_bar("solve");
        let loaded = || eprintln!("heldout: seeds {}", seeds.iter().map(u64::to_string).collect::<Vec<_>>().join(", "));
        let reports = heldout_side_by_side(problem, settings, &stems, &options, loaded, |done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        })
        .map_err(Failure::input)?;
        bar.finish_and_clear();
        let write = |dir: &Path, name: &str, text: &str| {
            std::fs::create_dir_all(dir)
                .and_then(|()| std::fs::write(dir.join(name), text))
                .map_err(|e| Failure::output(format!("{}: {e}", dir.join(name).display())))
        };
        for (k, report) in reports.iter().enumerate() {
            let dir = if k == 0 { out.clone() } else { out.join(format!("against-{k}")) };
            let md = report.markdown();
            write(&dir, "heldout.md", &md)?;
            toast_planner::files::write_json(&dir.join("heldout.json"), report).map_err(Failure::output)?;
            toast_shared::out!("{md}")?;
        }
        if reports.len() > 1 {
            let md = side_by_side_markdown(&reports);
            write(out, "side-by-side.md", &md)?;
            toast_shared::out!("{md}")?;
        }
        eprintln!("heldout: wrote {}", out.display());
        Ok(())
    }
}

/// Runs the command.
pub fn run<R: Registry>(args: Args) -> Outcome {
    let file = ModelFile::read(&model_paths(&args.model).0).map_err(Failure::input)?;
    let seeds = if args.seed.is_empty() {
        // Fresh: a run id (clock and process id, mixed) per seed, far from the small
        // seeds datasets and scripts use; drawn again on the rare repeat.
        let mut seeds: Vec<u64> = Vec::new();
        while seeds.len() < args.seeds as usize {
            let s = toast_shared::clock::run_id() >> 16;
            if !seeds.contains(&s) {
                seeds.push(s);
            }
        }
        seeds
    } else {
        args.seed.clone()
    };
    let out = args.out.clone().unwrap_or_else(|| args.model.with_extension("heldout"));
    R::run(&file.problem, &file.problem_settings, Run(&args, seeds, out)).map_err(Failure::input)?
}
