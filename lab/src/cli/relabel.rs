//! `toast-lab relabel`.

use super::eval::progress_bar;
use super::{Failure, Outcome};
use crate::relabel::{RULE, Relabeler, Tally};
use std::path::{Path, PathBuf};
use toast_planner::dataset::{
    Dataset, DatasetError, DatasetMeta, Records, Relabeling, Shard, chunk_file_name, plan_chunks,
};
use toast_planner::{Problem, ProblemSettings, ProblemTask, Registry, SolveStatus};
use toast_predictor::infer::Conditioning;
use toast_solver::SolverOptions;

/// Re-solve a dataset from a model's warm starts and keep the better optima as labels.
///
/// The SPEC cold start often ends in a poor local optimum: on the rover, warm starts
/// from a trained network reach a lower cost than the cold solve on most test
/// instances, and labels that jump between local optima are noise to the next network.
/// Every record the dataset solved is solved again from MODEL's prediction with the
/// dataset's own IPOPT options; its label (w, lambda, nu, cost, status, iterations,
/// time) becomes that solve's where it succeeds with a lower cost. Writes a new dataset
/// OUT with the same samples and split (DATA is left as it is); OUT/dataset.json records
/// the model and how many labels changed. Train the next model on OUT.
///
/// One process, one solve at a time (MUMPS is not thread-safe): about 26 ms per rover
/// record, 3 minutes for the paper-size set. For more machines, --shard i/n relabels the
/// records of one shard (a Slurm array task: scripts/slurm/relabel-shard.sbatch), and
/// `toast-solver dataset merge` joins the relabeled shards into the dataset one pass
/// would give, the counts summed. Chunks are written as they are done and OUT/dataset.json
/// last: a killed run continues where it stopped when run again with the same command.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model stem whose predictions warm-start the solves (MODEL.json, MODEL.safetensors).
    #[arg(long)]
    model: PathBuf,
    /// Dataset directory to relabel (from `toast-solver dataset`, `dataset merge` or an
    /// earlier relabel).
    #[arg(long)]
    data: PathBuf,
    /// Directory of the relabeled dataset; must not hold a dataset yet (an unfinished
    /// run of the same command into it is continued).
    #[arg(long)]
    out: PathBuf,
    /// Relabel only shard i of n: the samples with index % n == i, written as that shard
    /// of an n-shard dataset (DATA must hold all of them: the merged dataset, or the
    /// directory of that shard). `dataset merge` joins the n relabeled shards.
    #[arg(long, value_parser = |s: &str| s.parse::<Shard>().map_err(|e| e.to_string()))]
    shard: Option<Shard>,
}

/// `OUT/relabel.json` while a run is unfinished: what it is relabeling, so that running
/// the same command again continues it, and another command does not.
const PROGRESS_FILE: &str = "relabel.json";

/// The dataset this run writes: its description (before the pass is recorded) and the
/// source records of its shards.
fn plan_output(dataset: &Dataset, shard: Option<Shard>) -> Result<(DatasetMeta, Records), String> {
    let mut meta = dataset.meta.clone();
    let Some(s) = shard else {
        return Ok((meta, dataset.records.clone()));
    };
    // An earlier pass that covered only some shards fits only the same one shard.
    let fits = |p: &Relabeling| p.shards.is_empty() || (meta.shard_count == s.count && p.shards == [s.index]);
    if let Some(p) = meta.relabeled.iter().find(|p| !fits(p)) {
        return Err(format!(
            "its labels come from a relabel pass over shards {:?} of {} only; merge that pass's shards first",
            p.shards, meta.shard_count
        ));
    }
    let r = &dataset.records;
    let mut records = Records::new(r.n_theta, r.n_w, r.n_g);
    for k in (0..r.len()).filter(|&k| r.index[k] % s.count == s.index) {
        records.push_from(r, k);
    }
    let planned = s.indices(meta.settings.samples).count();
    if records.len() != planned {
        return Err(format!(
            "it holds {} of the {planned} samples of shard {s} (it holds shards {:?} of {}): give the merged dataset or that shard's",
            records.len(),
            meta.shards,
            meta.shard_count
        ));
    }
    meta.shard_count = s.count;
    meta.shards = vec![s.index];
    Ok((meta, records))
}

/// What identifies a run into OUT: the model (its path and description), the rule, the
/// source dataset and the shard.
fn progress_marker(
    model: &Path,
    shard: Option<Shard>,
    conditioning: Conditioning,
    source: &DatasetMeta,
) -> Result<serde_json::Value, Failure> {
    let model_json = toast_predictor::model_file::model_paths(model).0;
    let text = std::fs::read(&model_json).map_err(|e| Failure::input(format!("{}: {e}", model_json.display())))?;
    let mut marker = serde_json::json!({
        "model": model.display().to_string(),
        "model_description_bytes": text.len(),
        "model_description_fnv": fnv(&text),
        "rule": RULE,
        "data": toast_predictor::model_file::fingerprint(source),
        "data_relabeled": source.relabeled,
        "shard": shard.map(|s| s.to_string()),
    });
    // Overrides of the model's conditioning (the recipe's); none: the marker as before.
    if conditioning != Conditioning::default() {
        marker["conditioning"] =
            serde_json::json!({ "repair": conditioning.repair, "floor_duals": conditioning.floor_duals });
    }
    Ok(marker)
}

fn fnv(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

/// Makes OUT for this run, or takes up the unfinished run of the same command there.
fn open_out(out: &Path, marker: &serde_json::Value) -> Result<(), Failure> {
    let path = out.join(PROGRESS_FILE);
    let busy = std::fs::read_dir(out).map(|mut d| d.next().is_some()).unwrap_or(false);
    if busy {
        let earlier = std::fs::read_to_string(&path)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .ok_or_else(|| {
                Failure::input(format!(
                    "{} holds files but no unfinished relabel run ({PROGRESS_FILE}); choose another --out",
                    out.display()
                ))
            })?;
        if &earlier != marker {
            return Err(Failure::input(format!(
                "{} holds an unfinished relabel run of another model, dataset or shard ({PROGRESS_FILE}); choose another --out",
                out.display()
            )));
        }
        return Ok(());
    }
    std::fs::create_dir_all(out).map_err(|e| Failure::output(format!("{}: {e}", out.display())))?;
    toast_planner::files::write_json(&path, marker).map_err(Failure::output)
}

/// An earlier run's chunk at `path`, if it is complete and holds `planned`'s samples.
fn kept_chunk(path: &Path, planned: &Records) -> Option<Records> {
    let (chunk, _) = Records::read(path, planned.n_theta, planned.n_w, planned.n_g).ok()?;
    let same = chunk.index == planned.index && chunk.theta == planned.theta;
    same.then_some(chunk)
}

/// What one relabel pass did: the tally over its records and how many chunks an
/// earlier, interrupted run of it had already written.
#[derive(Debug, Clone, Copy, Default)]
pub struct PassReport {
    /// What the pass found (the kept chunks' records included).
    pub tally: Tally,
    /// Chunks taken over from an earlier run of the same pass.
    pub kept: usize,
}

/// One relabel pass of `dataset` (read from `data`) from `model`'s warm starts (its own
/// conditioning with `conditioning`'s overrides) into `out`, as `toast-lab relabel`
/// runs it: the chunks an unfinished run of the same pass left are kept,
/// `out/dataset.json` is written last. `progress(done, total)` after every record.
#[allow(clippy::too_many_arguments)] // the pass's inputs, each of its own kind
pub fn pass<P: Problem>(
    problem: P,
    model: &Path,
    data: &Path,
    dataset: &Dataset,
    out: &Path,
    shard: Option<Shard>,
    conditioning: Conditioning,
    mut progress: impl FnMut(u64, u64),
) -> Result<PassReport, Failure> {
    let solver: SolverOptions = serde_json::from_value(dataset.meta.settings.solver.clone())
        .map_err(|e| Failure::input(format!("{}: IPOPT options: {e}", data.display())))?;
    let (mut meta, records) =
        plan_output(dataset, shard).map_err(|e| Failure::input(format!("{}: {e}", data.display())))?;
    let mut relabeler = Relabeler::new(problem, model, &dataset.meta, solver)
        .map_err(|e| Failure::input(format!("{}: {e}", data.display())))?;
    relabeler.condition(conditioning);
    open_out(out, &progress_marker(model, shard, conditioning, &dataset.meta)?)?;

    let solved = SolveStatus::SolveSucceeded.code();
    let total = records.status.iter().filter(|&&s| s == solved).count() as u64;
    let (mut report, mut done) = (PassReport::default(), 0u64);
    // What is written into --out: refused by the system (`exit::refused`), or not.
    let internal = |e: DatasetError| match &e {
        DatasetError::Io { source, .. } if toast_shared::exit::refused(source) => Failure::output(e),
        _ => Failure::internal(e),
    };
    for shard in meta.shard_list() {
        for plan in plan_chunks(shard, meta.settings.samples, meta.settings.chunk_size) {
            let mut source = Records::new(records.n_theta, records.n_w, records.n_g);
            for index in &plan.indices {
                let k = records.index.binary_search(index).map_err(|_| {
                    Failure::input(format!("{}: sample {index} is planned but not among its records", data.display()))
                })?;
                source.push_from(&records, k);
            }
            let path = out.join(chunk_file_name(shard, plan.number));
            if let Some(chunk) = kept_chunk(&path, &source) {
                let t = Tally::of_relabeled(&source, &chunk);
                done += t.tried;
                progress(done, total);
                report.tally.add(&t);
                report.kept += 1;
                continue;
            }
            let (relabeled, t) = relabeler
                .relabel(&source, || {
                    done += 1;
                    progress(done, total);
                })
                .map_err(|e| Failure::input(format!("{}: {e}", data.display())))?;
            relabeled.write(&path, meta.chunk_metadata(shard, plan.number)).map_err(internal)?;
            report.tally.add(&t);
        }
    }
    meta.relabeled.push(Relabeling {
        model: model.display().to_string(),
        rule: RULE.into(),
        tried: report.tally.tried,
        improved: report.tally.improved,
        code_version: format!("toast-predictor {}", env!("CARGO_PKG_VERSION")),
        // A pass over some shards of a dataset (a shard's own directory) says which.
        shards: if meta.shards.len() as u64 == meta.shard_count { Vec::new() } else { meta.shards.clone() },
    });
    toast_planner::dataset::copy_instance_list(data, out).map_err(internal)?;
    meta.write(out).map_err(internal)?;
    let _ = std::fs::remove_file(out.join(PROGRESS_FILE));
    Ok(report)
}

struct Run<'a> {
    args: &'a Args,
    dataset: Dataset,
}

impl ProblemTask for Run<'_> {
    type Output = Outcome;

    fn run<P: Problem>(self, problem: P, _: &ProblemSettings) -> Outcome {
        let a = self.args;
        let bar = progress_bar("relabel");
        let overrides = Conditioning::default();
        let PassReport { tally, kept } =
            pass(problem, &a.model, &a.data, &self.dataset, &a.out, a.shard, overrides, |done, total| {
                bar.set_length(total);
                bar.set_position(done);
            })?;
        bar.finish_and_clear();
        let (before, after) = tally.mean_cost();
        let kept_note = if kept > 0 {
            format!(", {kept} chunks kept from the earlier run; the failures count this run's solves only")
        } else {
            String::new()
        };
        toast_shared::outln!(
            "relabel: {} of {} solved records{} got a lower-cost optimum ({} warm solves failed and kept their label{kept_note}); \
             mean cost {before:.6} -> {after:.6}; wrote {}",
            tally.improved,
            tally.tried,
            a.shard.map(|s| format!(" of shard {s}")).unwrap_or_default(),
            tally.warm_failed,
            a.out.display()
        )
    }
}

/// Runs the command.
pub fn run<R: Registry>(args: Args) -> Outcome {
    if args.out.join("dataset.json").exists() {
        return Err(Failure::input(format!("{} already holds a dataset; choose another --out", args.out.display())));
    }
    let dataset = Dataset::open(&args.data).map_err(Failure::input)?;
    if dataset.missing_chunks > 0 {
        return Err(Failure::input(format!(
            "{}: unfinished dataset ({} chunks missing); finish it with `toast-solver dataset` first",
            args.data.display(),
            dataset.missing_chunks
        )));
    }
    let (problem, settings) = (dataset.meta.settings.problem.clone(), dataset.meta.settings.problem_settings.clone());
    R::run(&problem, &settings, Run { args: &args, dataset })
        .map_err(|e| Failure::input(format!("{}: {e}", args.data.display())))?
}
