//! `toast-solver dataset`: generate, merge and inspect datasets of solved instances.

use super::{Failure, IpoptArgs, Outcome};
use crate::dataset::{DatasetRequest, Progress, generate, prepare, run_worker};
use crate::stats::Summary;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;
use toast_planner::dataset::{Dataset, DatasetError, DatasetMeta, InstanceList, Shard, chunk_file_name, plan_chunks};
use toast_planner::{LAGRANGIAN_GAP_TOLERANCE, Nlp, Problem, ProblemSettings, ProblemTask, Registry, SolveStatus};
use toast_shared::cli::SetArgs;
use toast_shared::{out, outln};

/// Appends a formatted line to a `String` (which cannot fail).
macro_rules! say {
    ($out:expr, $($arg:tt)*) => {{
        $out.push_str(&format!($($arg)*));
        $out.push('\n');
    }};
}

/// Generate a dataset: sample theta per SPEC (or read it from --instances, such as the
/// states a closed loop visited), solve each sample cold, keep every record.
///
/// Records (solved or not: theta, status, cost, iterations, IPOPT time, and for solved
/// ones the optimum w, lambda, nu) are written in safetensors chunks with a dataset.json
/// beside them. Parallel over worker processes (--jobs). Each chunk file is complete or
/// absent: kill the run at any moment and the same command resumes where it stopped,
/// giving the same records as an uninterrupted run. --shard i/n generates the indices
/// with index % n == i, for n machines; `dataset merge` joins the shards.
#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    #[command(subcommand)]
    action: Option<Action>,
    #[command(flatten)]
    generate: GenerateArgs,
}

#[derive(Debug, clap::Subcommand)]
enum Action {
    Merge(MergeArgs),
    Info(InfoArgs),
}

#[derive(Debug, clap::Args)]
struct GenerateArgs {
    /// Problem (`toast-solver problems` lists them).
    #[arg(long, required_unless_present = "instances")]
    problem: Option<String>,
    /// Samples of the whole dataset (indices 0..samples, over all shards).
    #[arg(long, required_unless_present = "instances", conflicts_with = "instances",
          value_parser = clap::value_parser!(u64).range(1..=toast_planner::dataset::MAX_SAMPLES))]
    samples: Option<u64>,
    /// Solve the instances of this list instead of sampling: JSON lines, one SPEC
    /// instance object each (`{"problem": ..., "theta": [...]}`, optionally `"group"`),
    /// as `toast-simulator run` writes to `instances.jsonl` for the states a closed loop
    /// visits. Sample i is line i; the test split takes whole groups; --seed seeds it.
    #[arg(long, value_name = "FILE")]
    instances: Option<PathBuf>,
    /// Sampling seed (sample i is a pure function of seed and i).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output directory (created; an existing one is resumed if its settings match).
    #[arg(long, required = true)]
    out: Option<PathBuf>,
    /// Worker processes (one IPOPT each); default: every core this process may use.
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
    jobs: Option<u16>,
    /// Generate only shard i of n: the sample indices with index % n == i.
    #[arg(long, default_value = "0/1", value_parser = parse_shard)]
    shard: Shard,
    /// Records per chunk file (at most one chunk per worker is lost when killed).
    #[arg(long, default_value_t = 32, value_parser = clap::value_parser!(u64).range(1..=toast_planner::dataset::MAX_CHUNK))]
    chunk_size: u64,
    #[command(flatten)]
    set: SetArgs,
    #[command(flatten)]
    ipopt: IpoptArgs,
}

/// Join the shards of one dataset, generated in several directories, into one.
///
/// Refuses directories made with other settings, shards present twice, and unfinished
/// shards. Shards relabeled by one pass (`toast-lab relabel --shard i/n` with the same
/// model) are joined with the pass's counts summed; other relabelings are refused.
#[derive(Debug, clap::Args)]
struct MergeArgs {
    /// Output directory (must not hold a dataset yet).
    #[arg(long)]
    out: PathBuf,
    /// The shard directories.
    #[arg(required = true, num_args = 1..)]
    dirs: Vec<PathBuf>,
}

/// Counts, solve rate, status histogram, iteration and time statistics, split sizes.
#[derive(Debug, clap::Args)]
struct InfoArgs {
    /// The dataset directory.
    dir: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// Also check every stored optimum: stationarity of the SPEC Lagrangian (1e-6, scaled
    /// by the largest term), primal feasibility (1e-6) and L = f (up to IPOPT's bound
    /// relaxation); exit 1 if any fails.
    #[arg(long)]
    check: bool,
}

/// The hidden worker process (`dataset-worker --dir DIR`), started by the coordinator.
#[derive(Debug, clap::Args)]
pub struct WorkerArgs {
    #[arg(long)]
    dir: PathBuf,
}

fn parse_shard(s: &str) -> Result<Shard, String> {
    s.parse().map_err(|e: DatasetError| e.to_string())
}

fn dataset_failure(e: DatasetError) -> Failure {
    match &e {
        // What the user's files or paths are (missing, unreadable, not text, a name or an
        // output the system refuses: `exit::refused`) is a bad input; anything else of
        // the system is not.
        DatasetError::Io { source, .. }
            if toast_shared::exit::refused(source) || source.kind() == std::io::ErrorKind::InvalidData =>
        {
            Failure::input(e)
        }
        DatasetError::Io { .. } => Failure::internal(e),
        _ => Failure::input(e),
    }
}

/// Runs the command.
pub fn run<R: Registry>(args: Args) -> Outcome {
    match args.action {
        Some(Action::Merge(m)) => merge(m),
        Some(Action::Info(i)) => info::<R>(i),
        None => generate_command::<R>(args.generate),
    }
}

/// Runs a worker process.
pub fn run_worker_command<R: Registry>(args: WorkerArgs) -> Outcome {
    let stdin = std::io::stdin();
    let protocol = toast_shared::process::take_stdout().map_err(Failure::internal)?;
    match run_worker::<R>(&args.dir, &mut stdin.lock(), &mut std::io::LineWriter::new(protocol)) {
        Ok(()) => Ok(()),
        // The coordinator is gone (killed, interrupted): stop quietly.
        Err(crate::dataset::WorkerError::Coordinator(_)) => Err(Failure { code: 3, message: String::new() }),
        Err(e) => Err(Failure::internal(e)),
    }
}

fn generate_command<R: Registry>(a: GenerateArgs) -> Outcome {
    let instances = match &a.instances {
        None => None,
        Some(file) => Some((InstanceList::read(file).map_err(Failure::input)?, file.clone())),
    };
    // What the list says where the command line does not; a disagreement is refused by
    // the dataset's description (`describe`).
    let listed = instances.as_ref().map(|(list, file)| (list, file.as_path()));
    if let (Some(p), Some((list, file))) = (&a.problem, listed)
        && *p != list.problem
    {
        return Err(Failure::input(format!(
            "{} lists {} instances, the request is for {p}",
            file.display(),
            list.problem
        )));
    }
    let problem = a.problem.clone().or(listed.map(|(list, _)| list.problem.clone()));
    let given = super::given(&a.set)?;
    let settings = match listed {
        Some((list, file)) => list
            .settings
            .merged(&file.display().to_string(), &given, "--set")
            .map_err(|e| Failure::input(format!("--set: {e}")))?,
        None => given,
    };
    let samples = a.samples.or(listed.map(|(l, _)| l.len() as u64));
    let (Some(problem), Some(samples), Some(out)) = (problem, samples, a.out.clone()) else {
        return Err(Failure::input("dataset needs --problem and --samples (or --instances) and --out"));
    };
    if samples == 0 || a.chunk_size == 0 {
        return Err(Failure::input("--samples and --chunk-size must be at least 1"));
    }
    let options = a.ipopt.options();
    options.validate().map_err(Failure::input)?;
    R::run(&problem, &settings, super::CheckOptions(&options))
        .map_err(super::problem_failure)?
        .map_err(super::solver_failure)?;
    let request = DatasetRequest {
        problem: problem.clone(),
        settings,
        samples,
        seed: a.seed,
        chunk_size: a.chunk_size,
        options,
        shard: a.shard,
        instances,
    };
    // One generator per directory: another one's chunks and temporary files are left alone.
    let _lock = toast_shared::process::DirLock::acquire(&out).map_err(Failure::input)?;
    let prepared = prepare::<R>(&out, &request).map_err(dataset_failure)?;
    for why in &prepared.removed {
        eprintln!("dataset: {why}; regenerating it");
    }
    let planned: u64 = prepared.done.iter().chain(&prepared.todo).map(|c| c.indices.len() as u64).sum();
    if prepared.todo.is_empty() {
        eprintln!(
            "dataset: {} is complete: {planned} samples of shard {} in {} chunks",
            out.display(),
            a.shard,
            prepared.done.len()
        );
        return Ok(());
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = a.jobs.map_or(cores, usize::from).max(1);
    let exe = std::env::current_exe().map_err(|e| Failure::internal(format!("cannot find my own executable: {e}")))?;
    let resumed: u64 = prepared.done.iter().map(|c| c.indices.len() as u64).sum();
    if resumed > 0 {
        eprintln!("dataset: resuming {}: {resumed} of {planned} samples already done", out.display());
    }
    let mut reporter = Reporter::new(prepared.todo.iter().map(|c| c.indices.len() as u64).sum(), &problem);
    let report = generate(&out, &prepared, jobs, &exe, |p| reporter.update(p)).map_err(dataset_failure)?;
    reporter.finish();
    let p = report.progress;
    let rate = p.done as f64 / report.elapsed.as_secs_f64().max(1e-9);
    eprintln!(
        "dataset: {} samples solved in {:.1} s ({:.1}% converged), {rate:.2} solves/s with {} worker processes on {cores} cores; {} chunks written, {} reused",
        p.done,
        report.elapsed.as_secs_f64(),
        100.0 * p.solved as f64 / p.done.max(1) as f64,
        report.workers,
        report.chunks_written,
        report.chunks_reused
    );
    if report.failures.is_empty() {
        Ok(())
    } else {
        for f in &report.failures {
            eprintln!("dataset: {f}");
        }
        Err(Failure::internal(format!(
            "{} chunk(s) not written; rerun the same command to finish",
            report.failures.len()
        )))
    }
}

/// A progress bar on a terminal, a line every ten seconds otherwise.
struct Reporter {
    bar: Option<ProgressBar>,
    total: u64,
    last_line: Instant,
    last: Progress,
}

impl Reporter {
    fn new(total: u64, problem: &str) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::new(total);
            if let Ok(style) = ProgressStyle::with_template(
                "{prefix} [{bar:30}] {pos}/{len} {msg} {per_sec} elapsed {elapsed} eta {eta}",
            ) {
                bar.set_style(style.progress_chars("=> "));
            }
            bar.set_prefix(format!("dataset {problem}"));
            bar
        });
        Self { bar, total, last_line: Instant::now(), last: Progress::default() }
    }

    fn update(&mut self, p: &Progress) {
        self.last = *p;
        let solved = 100.0 * p.solved as f64 / p.done.max(1) as f64;
        match &self.bar {
            Some(bar) => {
                bar.set_position(p.done);
                bar.set_message(format!("({solved:.1}% solved)"));
            }
            None if self.last_line.elapsed().as_secs() >= 10 => {
                self.last_line = Instant::now();
                let rate = p.done as f64 / p.elapsed_s.max(1e-9);
                let left = (self.total - p.done) as f64 / rate.max(1e-9);
                eprintln!(
                    "dataset: {}/{} samples, {solved:.1}% solved, {rate:.2} solves/s, about {:.0} s left",
                    p.done, self.total, left
                );
            }
            None => {}
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

fn merge(m: MergeArgs) -> Outcome {
    if m.out.join("dataset.json").exists() {
        return Err(Failure::input(format!("{} already holds a dataset; merge into a new directory", m.out.display())));
    }
    let mut metas: Vec<(PathBuf, DatasetMeta)> = Vec::new();
    for dir in &m.dirs {
        metas.push((dir.clone(), DatasetMeta::read(dir).map_err(dataset_failure)?));
    }
    let (first_dir, first) = &metas[0];
    let mut owner: BTreeMap<u64, &Path> = BTreeMap::new();
    for (dir, meta) in &metas {
        if let Some(diff) = first.settings_difference(meta) {
            return Err(Failure::input(format!(
                "{} and {} were made with other settings ({diff})",
                first_dir.display(),
                dir.display()
            )));
        }
        for &shard in &meta.shards {
            if let Some(other) = owner.insert(shard, dir) {
                return Err(Failure::input(format!(
                    "shard {shard}/{} is in both {} and {}",
                    meta.shard_count,
                    other.display(),
                    dir.display()
                )));
            }
        }
        let opened = Dataset::open(dir).map_err(dataset_failure)?;
        if opened.missing_chunks > 0 {
            return Err(Failure::input(format!(
                "{} is unfinished ({} chunks missing); rerun its dataset command first",
                dir.display(),
                opened.missing_chunks
            )));
        }
    }
    let all: Vec<&DatasetMeta> = metas.iter().map(|(_, meta)| meta).collect();
    let relabeled = DatasetMeta::merged_relabelings(&all, first.shard_count).map_err(|diff| {
        Failure::input(format!("{} and the other inputs cannot be merged ({diff})", first_dir.display()))
    })?;
    std::fs::create_dir_all(&m.out).map_err(|e| Failure::output(format!("{}: {e}", m.out.display())))?;
    let mut merged = first.clone();
    merged.relabeled = relabeled;
    merged.shards = owner.keys().copied().collect();
    let mut versions: Vec<&str> = metas.iter().map(|(_, meta)| meta.code_version.as_str()).collect();
    versions.dedup();
    merged.code_version = versions.join("; ");
    for (dir, meta) in &metas {
        for shard in meta.shard_list() {
            for plan in plan_chunks(shard, meta.settings.samples, meta.settings.chunk_size) {
                let name = chunk_file_name(shard, plan.number);
                let (from, to) = (dir.join(&name), m.out.join(&name));
                if std::fs::hard_link(&from, &to).is_err() {
                    std::fs::copy(&from, &to).map_err(|e| {
                        let message = format!("{} -> {}: {e}", from.display(), to.display());
                        if toast_shared::exit::refused(&e) {
                            Failure::output(message)
                        } else {
                            Failure::internal(message)
                        }
                    })?;
                }
            }
        }
    }
    toast_planner::dataset::copy_instance_list(first_dir, &m.out).map_err(dataset_failure)?;
    merged.write(&m.out).map_err(dataset_failure)?;
    let complete = merged.shards.len() as u64 == merged.shard_count;
    eprintln!(
        "dataset merge: {} holds shards {:?} of {}{}",
        m.out.display(),
        merged.shards,
        merged.shard_count,
        if complete { " (complete)" } else { "" }
    );
    Ok(())
}

#[derive(Debug, Serialize)]
struct InfoReport {
    problem: String,
    samples_planned: u64,
    records: usize,
    missing_chunks: usize,
    shards: Vec<u64>,
    shard_count: u64,
    solved: usize,
    solve_rate: f64,
    statuses: BTreeMap<String, usize>,
    iterations_all: Option<Summary>,
    time_s_all: Option<Summary>,
    iterations_solved: Option<Summary>,
    time_s_solved: Option<Summary>,
    split: SplitSizes,
    /// The instance list the samples are (none: sampled).
    instances: Option<toast_planner::dataset::InstanceSource>,
    check: Option<CheckReport>,
    code_version: String,
    relabeled: Vec<toast_planner::dataset::Relabeling>,
}

#[derive(Debug, Serialize)]
struct SplitSizes {
    train_samples: usize,
    test_samples: usize,
    train_solved: usize,
    test_solved: usize,
}

#[derive(Debug, Serialize)]
struct CheckReport {
    checked: usize,
    failed: Vec<u64>,
    max_stationarity: f64,
    max_primal: f64,
    max_lagrangian_gap: f64,
}

struct Check<'a>(&'a Dataset);

impl ProblemTask for Check<'_> {
    type Output = Result<CheckReport, String>;

    fn run<P: Problem>(self, problem: P, _: &ProblemSettings) -> Self::Output {
        let d = self.0;
        let r = &d.records;
        let mut nlp = Nlp::new(problem).map_err(|e| e.to_string())?;
        let mut scratch = nlp.scratch();
        let mut report = CheckReport {
            checked: 0,
            failed: Vec::new(),
            max_stationarity: 0.0,
            max_primal: 0.0,
            max_lagrangian_gap: 0.0,
        };
        for k in 0..r.len() {
            if !SolveStatus::code_is_success(r.status[k]) {
                continue;
            }
            nlp.set_theta(r.theta_of(k)).map_err(|e| e.to_string())?;
            let kkt = nlp.kkt(r.w_of(k), r.lambda_of(k), r.nu_of(k), &mut scratch);
            report.checked += 1;
            report.max_stationarity = report.max_stationarity.max(kkt.stationarity);
            report.max_primal = report.max_primal.max(kkt.primal);
            report.max_lagrangian_gap = report.max_lagrangian_gap.max(kkt.lagrangian_gap);
            if !(kkt.stationarity <= 1e-6 && kkt.primal <= 1e-6 && kkt.lagrangian_gap <= LAGRANGIAN_GAP_TOLERANCE) {
                report.failed.push(r.index[k]);
            }
        }
        Ok(report)
    }
}

fn info<R: Registry>(a: InfoArgs) -> Outcome {
    let d = Dataset::open(&a.dir).map_err(dataset_failure)?;
    let r = &d.records;
    let meta = &d.meta;
    let name = |code: i32| meta.status_codes.get(&code).cloned().unwrap_or_else(|| format!("code {code}"));
    let mut statuses = BTreeMap::new();
    for &s in &r.status {
        *statuses.entry(name(s)).or_insert(0) += 1;
    }
    let solved: Vec<usize> = (0..r.len()).filter(|&k| SolveStatus::code_is_success(r.status[k])).collect();
    let col = |ks: &[usize], f: &dyn Fn(usize) -> f64| Summary::of(&ks.iter().map(|&k| f(k)).collect::<Vec<_>>());
    let all: Vec<usize> = (0..r.len()).collect();
    let test_all = all.iter().filter(|&&k| d.is_test(r.index[k])).count();
    let test_solved = solved.iter().filter(|&&k| d.is_test(r.index[k])).count();
    let planned: u64 = meta.shard_list().iter().map(|s| s.indices(meta.settings.samples).count() as u64).sum();
    let check = if a.check {
        let (problem, settings) = (&meta.settings.problem, &meta.settings.problem_settings);
        Some(R::run(problem, settings, Check(&d)).map_err(Failure::input)?.map_err(Failure::internal)?)
    } else {
        None
    };
    let report = InfoReport {
        problem: meta.settings.problem.clone(),
        samples_planned: planned,
        records: r.len(),
        missing_chunks: d.missing_chunks,
        shards: meta.shards.clone(),
        shard_count: meta.shard_count,
        solved: solved.len(),
        solve_rate: solved.len() as f64 / r.len().max(1) as f64,
        statuses,
        iterations_all: col(&all, &|k| r.iterations[k] as f64),
        time_s_all: col(&all, &|k| r.solve_time_s[k]),
        iterations_solved: col(&solved, &|k| r.iterations[k] as f64),
        time_s_solved: col(&solved, &|k| r.solve_time_s[k]),
        split: SplitSizes {
            train_samples: r.len() - test_all,
            test_samples: test_all,
            train_solved: solved.len() - test_solved,
            test_solved,
        },
        instances: meta.settings.instances.clone(),
        check,
        code_version: meta.code_version.clone(),
        relabeled: meta.relabeled.clone(),
    };
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&report).map_err(Failure::internal)?)?;
    } else {
        out!("{}", info_text(&a.dir, &report, meta))?;
    }
    match &report.check {
        // The dataset's optima are what is wrong: a bad input, as any damaged file.
        Some(c) if !c.failed.is_empty() => {
            Err(Failure::input(format!("{} stored optima fail the KKT check: indices {:?}", c.failed.len(), c.failed)))
        }
        _ => Ok(()),
    }
}

/// The text of `dataset info` (without --json).
fn info_text(dir: &Path, r: &InfoReport, meta: &DatasetMeta) -> String {
    let mut out = String::new();
    let s = &meta.settings;
    say!(
        out,
        "dataset {}: {} (seed {}, {} samples, chunks of {})",
        dir.display(),
        r.problem,
        s.seed,
        s.samples,
        s.chunk_size
    );
    say!(
        out,
        "records: {} of {} planned for shards {:?} of {}{}",
        r.records,
        r.samples_planned,
        r.shards,
        r.shard_count,
        if r.missing_chunks > 0 {
            format!(" ({} chunks missing: unfinished)", r.missing_chunks)
        } else {
            String::new()
        }
    );
    say!(out, "solved: {} ({:.1}%)", r.solved, 100.0 * r.solve_rate);
    for (status, n) in &r.statuses {
        say!(out, "  {status:<34} {n}");
    }
    let line = |out: &mut String, what: &str, x: &Option<Summary>, scale: f64, unit: &str| {
        if let Some(x) = x {
            say!(
                out,
                "{what:<22} median {:.2}{unit}  mean {:.2}{unit}  p90 {:.2}{unit}  p99 {:.2}{unit}  max {:.2}{unit}",
                x.median * scale,
                x.mean * scale,
                x.p90 * scale,
                x.p99 * scale,
                x.max * scale
            );
        }
    };
    line(&mut out, "iterations (solved)", &r.iterations_solved, 1.0, "");
    line(&mut out, "IPOPT time (solved)", &r.time_s_solved, 1e3, " ms");
    line(&mut out, "iterations (all)", &r.iterations_all, 1.0, "");
    line(&mut out, "IPOPT time (all)", &r.time_s_all, 1e3, " ms");
    say!(out, "percentiles: {}", toast_shared::stats::PERCENTILE_METHOD);
    let sp = &r.split;
    let by = if r.instances.as_ref().is_some_and(|i| i.groups > 0) { "by group" } else { "by sample index" };
    say!(
        out,
        "split (80:20 {by}): train {} ({} solved), test {} ({} solved)",
        sp.train_samples,
        sp.train_solved,
        sp.test_samples,
        sp.test_solved
    );
    if let Some(i) = &r.instances {
        say!(out, "instances: the {} of the list {} ({} groups)", i.count, i.file, i.groups);
    }
    if let Some(c) = &r.check {
        say!(
            out,
            "KKT check of {} optima: {} failed; max stationarity {:.1e}, max primal violation {:.1e}, max L - f gap {:.1e}",
            c.checked,
            c.failed.len(),
            c.max_stationarity,
            c.max_primal,
            c.max_lagrangian_gap
        );
    }
    say!(out, "made by {}", r.code_version);
    for pass in &meta.relabeled {
        say!(
            out,
            "relabeled from the warm starts of {} ({}): {} of {} labels replaced by lower-cost optima",
            pass.model,
            pass.code_version,
            pass.improved,
            pass.tried
        );
    }
    out
}
