//! The worker process: solves the samples of the chunks it is handed and writes each
//! chunk file.
//!
//! Protocol, one line each way per step: the coordinator writes `<shard> <chunk>` on the
//! worker's stdin; the worker answers `sample <index> <status> <iterations> <seconds>`
//! after every solve and `chunk <shard> <chunk>` once the chunk file is on disk. A
//! closed stdin ends the worker; a closed stdout (the coordinator died) makes it stop
//! at the next sample, leaving no partial chunk behind.

use crate::{SolveError, Solver, SolverOptions};
use std::collections::HashMap;
use std::io::{BufRead, Write};
use std::path::Path;
use toast_planner::dataset::{
    ChunkPlan, DatasetError, DatasetMeta, InstanceList, LIST_FILE, LayoutInfo, Record, Records, Shard, chunk_file_name,
    plan_chunks,
};
use toast_planner::{Problem, ProblemSettings, ProblemTask, Registry, Sampler};

/// Why a worker stopped early.
#[derive(Debug, thiserror::Error)]
pub enum WorkerError {
    /// The dataset directory is unusable.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// The coordinator went away (its end of a pipe closed).
    #[error("lost the coordinator: {0}")]
    Coordinator(std::io::Error),
    /// A line the protocol does not have.
    #[error("protocol error: {0}")]
    Protocol(String),
    /// The solver could not be built or refused a sample.
    #[error("solver: {0}")]
    Solver(String),
}

struct Work<'a> {
    dir: &'a Path,
    meta: DatasetMeta,
    list: Option<InstanceList>,
    options: SolverOptions,
    input: &'a mut dyn BufRead,
    output: &'a mut dyn Write,
}

impl ProblemTask for Work<'_> {
    type Output = Result<(), WorkerError>;

    fn run<P: Problem>(self, problem: P, _: &ProblemSettings) -> Self::Output {
        let Work { dir, meta, list, options, input, output } = self;
        let mut solver = Solver::new(problem.clone(), options).map_err(|e| WorkerError::Solver(e.to_string()))?;
        let s = &meta.settings;
        let l = &meta.layout;
        // The records are sized by the file's layout and filled by this build's solver.
        if *l != LayoutInfo::of(solver.nlp()) {
            return Err(WorkerError::Dataset(DatasetError::Mismatch(format!(
                "{}: its layout is not this build's {} problem's",
                dir.join("dataset.json").display(),
                problem.name()
            ))));
        }
        let mut plans: HashMap<u64, Vec<ChunkPlan>> = HashMap::new();
        let mut line = String::new();
        loop {
            line.clear();
            if input.read_line(&mut line).map_err(WorkerError::Coordinator)? == 0 {
                return Ok(());
            }
            let mut fields = line.split_whitespace().map(str::parse::<u64>);
            let (Some(Ok(shard)), Some(Ok(number)), None) = (fields.next(), fields.next(), fields.next()) else {
                return Err(WorkerError::Protocol(format!("expected `<shard> <chunk>`, got `{}`", line.trim())));
            };
            if shard >= meta.shard_count {
                return Err(WorkerError::Protocol(format!("shard {shard} of {}", meta.shard_count)));
            }
            let shard = Shard { index: shard, count: meta.shard_count };
            let plan = plans
                .entry(shard.index)
                .or_insert_with(|| plan_chunks(shard, s.samples, s.chunk_size))
                .get(number as usize)
                .cloned()
                .ok_or_else(|| WorkerError::Protocol(format!("shard {shard} has no chunk {number}")))?;
            let mut records = Records::new(l.n_theta, l.n_w, l.n_g);
            for &index in &plan.indices {
                let theta = match &list {
                    None => problem.sample_theta(&mut Sampler::for_sample(s.seed, index)),
                    Some(list) => list
                        .theta(index)
                        .ok_or_else(|| WorkerError::Protocol(format!("the instance list has no line {index}")))?
                        .to_vec(),
                };
                let sol = solver.solve_cold(&theta).map_err(|e: SolveError| WorkerError::Solver(e.to_string()))?;
                records.push(Record {
                    index,
                    theta: &theta,
                    optimum: sol.status.is_success().then_some((&sol.w[..], &sol.lambda[..], &sol.nu[..])),
                    cost: sol.cost,
                    iterations: sol.iterations as u64,
                    solve_time_s: sol.solve_time.as_secs_f64(),
                    status: sol.status.code(),
                });
                writeln!(
                    output,
                    "sample {index} {} {} {:.9}",
                    sol.status.code(),
                    sol.iterations,
                    sol.solve_time.as_secs_f64()
                )
                .and_then(|_| output.flush())
                .map_err(WorkerError::Coordinator)?;
            }
            records.write(&dir.join(chunk_file_name(shard, number)), meta.chunk_metadata(shard, number))?;
            writeln!(output, "chunk {} {number}", shard.index)
                .and_then(|_| output.flush())
                .map_err(WorkerError::Coordinator)?;
        }
    }
}

/// Runs a worker on the dataset in `dir` (of one of registry `R`'s problems) until
/// `input` closes.
pub fn run_worker<R: Registry>(dir: &Path, input: &mut dyn BufRead, output: &mut dyn Write) -> Result<(), WorkerError> {
    let meta = DatasetMeta::read(dir)?;
    let options: SolverOptions =
        serde_json::from_value(meta.settings.solver.clone()).map_err(|e| WorkerError::Solver(e.to_string()))?;
    let (problem, settings) = (meta.settings.problem.clone(), meta.settings.problem_settings.clone());
    let list = match &meta.settings.instances {
        None => None,
        Some(source) => {
            let list = InstanceList::read(&dir.join(LIST_FILE))?;
            if list.source(Path::new(&source.file)) != *source {
                return Err(WorkerError::Dataset(DatasetError::Mismatch(format!(
                    "{}: not the instance list dataset.json records",
                    dir.join(LIST_FILE).display()
                ))));
            }
            Some(list)
        }
    };
    R::run(&problem, &settings, Work { dir, meta, list, options, input, output })
        .map_err(|e| WorkerError::Protocol(e.to_string()))?
}
