//! The coordinator: hands chunks to worker processes and follows their progress.

use super::Prepared;
use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use toast_planner::dataset::{ChunkPlan, DatasetError};

/// Progress of a run, passed to the caller after every solve.
#[derive(Debug, Clone, Copy, Default)]
pub struct Progress {
    /// Samples solved in this run.
    pub done: u64,
    /// Samples this run has to solve.
    pub total: u64,
    /// Of `done`, how many converged.
    pub solved: u64,
    /// Seconds since the start of the run.
    pub elapsed_s: f64,
}

/// How a run ended.
#[derive(Debug, Clone, Default)]
pub struct GenerateReport {
    /// Progress at the end.
    pub progress: Progress,
    /// Chunks written by this run.
    pub chunks_written: usize,
    /// Chunks that were already complete.
    pub chunks_reused: usize,
    /// Worker processes used.
    pub workers: usize,
    /// What went wrong, one line per lost chunk (rerun to redo them).
    pub failures: Vec<String>,
    /// Wall time of the run.
    pub elapsed: Duration,
}

enum Event {
    Sample { converged: bool },
    Chunk,
    Exited,
    Garbage(String),
}

struct Worker {
    child: Child,
    stdin: Option<ChildStdin>,
    current: Option<ChunkPlan>,
}

fn assign(worker: &mut Worker, queue: &mut VecDeque<ChunkPlan>) -> Result<(), String> {
    match queue.pop_front() {
        Some(plan) => {
            let stdin = worker.stdin.as_mut().ok_or("worker stdin closed")?;
            writeln!(stdin, "{} {}", plan.shard.index, plan.number)
                .and_then(|_| stdin.flush())
                .map_err(|e| e.to_string())?;
            worker.current = Some(plan);
        }
        None => {
            worker.current = None;
            worker.stdin = None; // closing stdin ends the worker
        }
    }
    Ok(())
}

/// Generates the chunks `prepared` still lacks with `jobs` worker processes
/// (`worker_exe dataset-worker --dir <dir>`), calling `on_progress` after every solve.
pub fn generate(
    dir: &Path,
    prepared: &Prepared,
    jobs: usize,
    worker_exe: &Path,
    mut on_progress: impl FnMut(&Progress),
) -> Result<GenerateReport, DatasetError> {
    let started = Instant::now();
    let mut report = GenerateReport { chunks_reused: prepared.done.len(), ..Default::default() };
    let mut queue: VecDeque<ChunkPlan> = prepared.todo.iter().cloned().collect();
    report.progress.total = queue.iter().map(|c| c.indices.len() as u64).sum();
    let n_workers = jobs.max(1).min(queue.len());
    report.workers = n_workers;
    let (tx, rx) = mpsc::channel::<(usize, Event)>();
    let mut workers = Vec::new();
    for id in 0..n_workers {
        let mut child = Command::new(worker_exe)
            .arg("dataset-worker")
            .arg("--dir")
            .arg(dir)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(|source| DatasetError::Io { path: worker_exe.into(), source })?;
        let stdout = child.stdout.take().expect("piped stdout");
        let stdin = child.stdin.take();
        let tx = tx.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                let event = match line.split_whitespace().collect::<Vec<_>>().as_slice() {
                    ["sample", _, status, ..] => {
                        Event::Sample { converged: matches!(status.parse::<i32>(), Ok(0) | Ok(1)) }
                    }
                    ["chunk", ..] => Event::Chunk,
                    _ => Event::Garbage(line.clone()),
                };
                if tx.send((id, event)).is_err() {
                    return;
                }
            }
            let _ = tx.send((id, Event::Exited));
        });
        workers.push(Worker { child, stdin, current: None });
    }
    drop(tx);
    for worker in &mut workers {
        if let Err(e) = assign(worker, &mut queue) {
            report.failures.push(format!("could not hand out a chunk: {e}"));
        }
    }
    let mut alive = workers.len();
    while alive > 0 {
        let Ok((id, event)) = rx.recv() else { break };
        let worker = &mut workers[id];
        match event {
            Event::Sample { converged } => {
                report.progress.done += 1;
                report.progress.solved += u64::from(converged);
                report.progress.elapsed_s = started.elapsed().as_secs_f64();
                on_progress(&report.progress);
            }
            Event::Chunk => {
                report.chunks_written += 1;
                if let Err(e) = assign(worker, &mut queue) {
                    report.failures.push(format!("could not hand out a chunk: {e}"));
                }
            }
            Event::Garbage(line) => report.failures.push(format!("worker {id} said `{line}`")),
            Event::Exited => {
                alive -= 1;
                worker.stdin = None;
                let status = worker.child.wait().map(|s| s.to_string()).unwrap_or_else(|e| e.to_string());
                if let Some(plan) = worker.current.take() {
                    report.failures.push(format!(
                        "worker {id} stopped ({status}) during chunk {} of shard {}; rerun to redo it",
                        plan.number, plan.shard
                    ));
                }
            }
        }
    }
    for chunk in queue {
        report
            .failures
            .push(format!("chunk {} of shard {} was not started (no worker left)", chunk.number, chunk.shard));
    }
    report.elapsed = started.elapsed();
    Ok(report)
}
