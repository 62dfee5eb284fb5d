//! Dataset generation: thousands of cold IPOPT solves, in parallel worker processes,
//! written in atomic chunks so that an interrupted run resumes where it stopped.
//!
//! Workers are processes, not threads: MUMPS keeps global state (see the FFI module), so
//! one process runs one IPOPT at a time. The coordinator ([`generate`]) hands out
//! chunks and reports progress; each worker ([`run_worker`]) solves its chunk's samples
//! and writes the chunk file itself. The file format is [`toast_planner::dataset`].

mod generate;
mod worker;

pub use generate::{GenerateReport, Progress, generate};
pub use worker::{WorkerError, run_worker};

use crate::{SolveStatus, SolverOptions};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toast_planner::dataset::{
    ChunkPlan, DatasetError, DatasetMeta, FORMAT, InstanceList, LIST_FILE, LayoutInfo, Records, Settings, Shard, Split,
    chunk_file_name, plan_chunks, test_indices,
};
use toast_planner::{Nlp, Problem, ProblemSettings, ProblemTask, Registry};

/// Share of the samples in the test split.
pub const TEST_FRACTION: f64 = 0.2;

/// What to generate.
#[derive(Debug, Clone)]
pub struct DatasetRequest {
    /// The problem's name.
    pub problem: String,
    /// The problem's settings as given (the rest take their defaults).
    pub settings: ProblemSettings,
    /// Samples of the whole dataset.
    pub samples: u64,
    /// Sampling seed.
    pub seed: u64,
    /// Records per chunk.
    pub chunk_size: u64,
    /// IPOPT settings of the cold solves.
    pub options: SolverOptions,
    /// The part of the indices to generate here.
    pub shard: Shard,
    /// Solve these instances (sample `i` is line `i`) instead of sampling; with the
    /// file it was read from.
    pub instances: Option<(InstanceList, PathBuf)>,
}

/// The version written into datasets: crate version and git commit.
pub fn code_version() -> String {
    format!("toast-solver {} ({})", env!("CARGO_PKG_VERSION"), env!("TOAST_GIT_COMMIT"))
}

/// IPOPT's status names by code, for the `status` tensor.
pub fn status_codes() -> BTreeMap<i32, String> {
    SolveStatus::ALL.iter().map(|s| (s.code(), s.name().to_string())).collect()
}

struct Layout;

impl ProblemTask for Layout {
    type Output = Result<(LayoutInfo, ProblemSettings), String>;

    fn run<P: Problem>(self, problem: P, settings: &ProblemSettings) -> Self::Output {
        Nlp::new(problem).map(|nlp| (LayoutInfo::of(&nlp), settings.clone())).map_err(|e| e.to_string())
    }
}

/// The description (`dataset.json`) of the dataset `request` asks for, one of
/// registry `R`'s problems.
pub fn describe<R: Registry>(request: &DatasetRequest) -> Result<DatasetMeta, DatasetError> {
    let (layout, settings) = R::run(&request.problem, &request.settings, Layout)
        .map_err(|e| DatasetError::Mismatch(e.to_string()))?
        .map_err(DatasetError::Mismatch)?;
    let solver = serde_json::to_value(&request.options).map_err(|e| DatasetError::Mismatch(e.to_string()))?;
    let split = match &request.instances {
        None => Split {
            rule: format!(
                "test = the first {TEST_FRACTION} * samples of a Fisher-Yates shuffle of 0..samples seeded by the dataset seed"
            ),
            test_fraction: TEST_FRACTION,
            test_indices: test_indices(request.samples, request.seed, TEST_FRACTION),
        },
        Some((list, _)) => Split {
            rule: format!(
                "test = every instance of the first {TEST_FRACTION} * groups of a Fisher-Yates shuffle of the list's groups (an instance without a group is a group of one) seeded by the dataset seed"
            ),
            test_fraction: TEST_FRACTION,
            test_indices: list.test_indices(request.seed, TEST_FRACTION),
        },
    };
    if let Some((list, file)) = &request.instances {
        // The settings the list gives (all of them, where the simulator wrote it) agree.
        if list.problem != request.problem || settings.overridden_by(&list.settings) != settings {
            return Err(DatasetError::Mismatch(format!(
                "{} lists {} instances (settings {}), the request is for {} (settings {settings})",
                file.display(),
                list.problem,
                list.settings,
                request.problem
            )));
        }
        if list.len() as u64 != request.samples {
            return Err(DatasetError::Mismatch(format!(
                "{} lists {} instances, the request {} samples",
                file.display(),
                list.len(),
                request.samples
            )));
        }
        if list.instances[0].instance.theta.len() != layout.n_theta {
            return Err(DatasetError::Mismatch(format!(
                "{}: {} theta values per instance, the {} problem has {}",
                file.display(),
                list.instances[0].instance.theta.len(),
                request.problem,
                layout.n_theta
            )));
        }
    }
    Ok(DatasetMeta {
        format: FORMAT.into(),
        settings: Settings {
            problem: request.problem.clone(),
            problem_settings: settings,
            samples: request.samples,
            seed: request.seed,
            chunk_size: request.chunk_size,
            solver,
            instances: request.instances.as_ref().map(|(list, file)| list.source(file)),
        },
        layout,
        shard_count: request.shard.count,
        shards: vec![request.shard.index],
        split,
        status_codes: status_codes(),
        code_version: code_version(),
        relabeled: Vec::new(),
    })
}

/// What a directory already holds for a request.
#[derive(Debug)]
pub struct Prepared {
    /// The dataset's description (written if the directory was new).
    pub meta: DatasetMeta,
    /// Chunks still to generate.
    pub todo: Vec<ChunkPlan>,
    /// Chunks already complete.
    pub done: Vec<ChunkPlan>,
    /// Damaged chunk files found and removed (they are regenerated), with the reason.
    pub removed: Vec<String>,
}

/// Creates `dir` for `request`, or checks that the dataset already there was made with
/// the same settings (refusing, with the difference named, otherwise); then sorts the
/// planned chunks into done and to-do, removing damaged chunks and leftover temporary
/// files.
pub fn prepare<R: Registry>(dir: &Path, request: &DatasetRequest) -> Result<Prepared, DatasetError> {
    let wanted = describe::<R>(request)?;
    let io = |source| DatasetError::Io { path: dir.into(), source };
    std::fs::create_dir_all(dir).map_err(io)?;
    let meta = if dir.join("dataset.json").exists() {
        let existing = DatasetMeta::read(dir)?;
        if let Some(diff) = existing.difference(&wanted) {
            return Err(DatasetError::Mismatch(format!(
                "{} holds a dataset made with other settings ({diff}); choose another --out",
                dir.display()
            )));
        }
        if existing.shards != wanted.shards {
            return Err(DatasetError::Mismatch(format!(
                "{} holds shards {:?} of {}, not shard {}",
                dir.display(),
                existing.shards,
                existing.shard_count,
                request.shard
            )));
        }
        existing
    } else {
        wanted
    };
    // The list before the description: a directory with dataset.json is complete to resume.
    if let Some((list, _)) = &request.instances {
        list.write(&dir.join(LIST_FILE))?;
    }
    if !dir.join("dataset.json").exists() {
        meta.write(dir)?;
    }
    // Temporary chunks of an interrupted run (this directory is locked: no other
    // generator writes them now).
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let path = entry.map_err(io)?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name.starts_with("chunk-") && name.ends_with(".tmp") {
            std::fs::remove_file(&path).map_err(io)?;
        }
    }
    let l = &meta.layout;
    let (mut todo, mut done, mut removed) = (Vec::new(), Vec::new(), Vec::new());
    for plan in plan_chunks(request.shard, request.samples, request.chunk_size) {
        let path = dir.join(chunk_file_name(plan.shard, plan.number));
        if !path.exists() {
            todo.push(plan);
            continue;
        }
        match Records::read(&path, l.n_theta, l.n_w, l.n_g) {
            Ok((r, _)) if r.index == plan.indices => done.push(plan),
            // A chunk that cannot be read (permissions, I/O) is not known to be damaged:
            // it stays, and the run stops with the reason.
            Err(e @ DatasetError::Io { .. }) => return Err(e),
            result => {
                let why = match result {
                    Err(e) => e.to_string(),
                    Ok(_) => format!("{}: holds other sample indices than planned", path.display()),
                };
                std::fs::remove_file(&path).map_err(io)?;
                removed.push(why);
                todo.push(plan);
            }
        }
    }
    Ok(Prepared { meta, todo, done, removed })
}
