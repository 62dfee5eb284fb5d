//! The recipe's work on a problem of registry `R`, in this process as the other lab
//! commands do it: the dataset through `toast-solver dataset`'s coordinator (its worker
//! processes are this binary's hidden `dataset-worker`), relabel passes as `toast-lab
//! relabel` makes them, training through `toast_predictor::train`, and every measurement
//! through [`crate::heldout`] (cold and warm solves of the same instances by one IPOPT,
//! the orders alternating).

use super::search::Runner;
use super::state::{Conditioning, Labels, Report, Request, Score, SeedResult, State, TrainSpec, Training, Unit};
use crate::heldout::{HeldoutOptions, HeldoutReport, heldout};
use indicatif::ProgressBar;
use std::io::IsTerminal;
use std::marker::PhantomData;
use std::path::{Path, PathBuf};
use std::time::Instant;
use toast_planner::dataset::{Dataset, Shard};
use toast_planner::{Problem, ProblemSettings, Registry, SolveStatus};
use toast_predictor::checkpoint::{CheckpointError, checkpoint_dir};
use toast_predictor::losses::LossSettings;
use toast_predictor::model_file::{ModelFile, model_paths};
use toast_predictor::train::{TrainError, TrainOptions, train};
use toast_shared::exit::Failure;
use toast_solver::SolverOptions;
use toast_solver::dataset::{DatasetRequest, generate, prepare};

/// The fixed training settings of every trial: `toast-predictor train`'s defaults.
pub mod fixed {
    /// Adam's learning rate of the first epoch.
    pub const LR: f64 = 1e-3;
    /// The learning rate of the last epoch (cosine decay): a tenth of [`LR`].
    pub const LR_FINAL: f64 = LR / 10.0;
    /// Batch size.
    pub const BATCH: usize = 64;
    /// Attention heads (transformer).
    pub const HEADS: usize = 4;
    /// `lagrangian-grad`'s gradient weight (the SPEC's).
    pub const BETA_GRAD: f64 = 0.01;
}

/// What the runner needs besides the problem.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The request.
    pub request: Request,
    /// IPOPT's settings of every solve.
    pub solver: SolverOptions,
    /// Dataset worker processes.
    pub jobs: usize,
    /// Training threads.
    pub threads: usize,
    /// The executable with the hidden `dataset-worker` command (this one).
    pub worker: PathBuf,
    /// The report's seeds, where the user gave them.
    pub report_seeds: Vec<u64>,
}

/// The runner of problem `P` of registry `R`.
pub struct LabRunner<R: Registry, P: Problem> {
    problem: P,
    settings: ProblemSettings,
    setup: Setup,
    bar: ProgressBar,
    tty: bool,
    what: String,
    _registry: PhantomData<R>,
}

impl<R: Registry, P: Problem> LabRunner<R, P> {
    /// A runner of `problem` (built with `settings`), showing its progress on `bar`.
    pub fn new(problem: P, settings: ProblemSettings, setup: Setup, bar: ProgressBar) -> Self {
        let tty = std::io::stderr().is_terminal();
        Self { problem, settings, setup, bar, tty, what: String::new(), _registry: PhantomData }
    }

    fn detail(&self, detail: &str) {
        self.bar.set_message(format!("{}: {detail}", self.what));
    }

    fn measure(
        &self,
        stem: &Path,
        seeds: Vec<u64>,
        count: u64,
        c: Option<Conditioning>,
    ) -> Result<HeldoutReport, Failure> {
        let conditioning = c.map(Conditioning::overrides).unwrap_or_default();
        let options = HeldoutOptions { seeds, count, solver: self.setup.solver.clone(), conditioning };
        heldout(self.problem.clone(), &self.settings, stem, &options, |done, total| {
            self.detail(&format!("solve {done}/{total}"));
        })
        .map_err(|e| Failure::internal(format!("{}: {e}", stem.display())))
    }
}

/// The summary of a dataset's labels: solved records and their mean cost.
fn labels_of(dir: &Path, seconds: f64) -> Result<Labels, Failure> {
    let d = Dataset::open(dir).map_err(Failure::internal)?;
    let r = &d.records;
    let solved: Vec<usize> = (0..r.len()).filter(|&k| SolveStatus::code_is_success(r.status[k])).collect();
    let mean_cost = solved.iter().map(|&k| r.cost[k]).sum::<f64>() / solved.len().max(1) as f64;
    let improved = d.meta.relabeled.last().map_or(0, |p| p.improved);
    Ok(Labels { pass: 0, dir: String::new(), from: None, solved: solved.len() as u64, improved, mean_cost, seconds })
}

impl<R: Registry, P: Problem> Runner for LabRunner<R, P> {
    fn dataset(&mut self, dir: &Path) -> Result<Labels, Failure> {
        let started = Instant::now();
        let r = &self.setup.request;
        let request = DatasetRequest {
            problem: r.problem.clone(),
            settings: self.settings.clone(),
            samples: r.samples,
            seed: r.seed,
            chunk_size: 32,
            options: self.setup.solver.clone(),
            shard: Shard::ALL,
            instances: None,
        };
        {
            let _lock = toast_shared::process::DirLock::acquire(dir).map_err(Failure::input)?;
            let prepared = prepare::<R>(dir, &request).map_err(Failure::input)?;
            if !prepared.todo.is_empty() {
                let report = generate(dir, &prepared, self.setup.jobs, &self.setup.worker, |p| {
                    self.detail(&format!("{} of {} samples solved", p.done, p.total));
                })
                .map_err(Failure::internal)?;
                if !report.failures.is_empty() {
                    return Err(Failure::internal(format!(
                        "{}: {} chunk(s) not written ({}); run the recipe again to finish",
                        dir.display(),
                        report.failures.len(),
                        report.failures[0]
                    )));
                }
            }
        }
        let labels = labels_of(dir, started.elapsed().as_secs_f64())?;
        if labels.solved < 20 {
            return Err(Failure::input(format!(
                "{}: only {} of {} samples solved: too few to train on (more --samples, or a larger --max-iter)",
                dir.display(),
                labels.solved,
                r.samples
            )));
        }
        Ok(labels)
    }

    fn relabel(&mut self, from: &Path, to: &Path, stem: &Path, c: Conditioning) -> Result<Labels, Failure> {
        let started = Instant::now();
        if !to.join("dataset.json").exists() {
            let dataset = Dataset::open(from).map_err(Failure::internal)?;
            let problem = self.problem.clone();
            crate::cli::relabel::pass(problem, stem, from, &dataset, to, None, c.overrides(), |done, total| {
                self.detail(&format!("{done}/{total} records"));
            })?;
        }
        labels_of(to, started.elapsed().as_secs_f64())
    }

    fn train(&mut self, spec: &TrainSpec, data: &Path, stem: &Path) -> Result<Training, Failure> {
        let started = Instant::now();
        let (json, weights) = model_paths(stem);
        let name = stem.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        if !json.exists() {
            let dataset = Dataset::open(data).map_err(Failure::internal)?;
            let options = TrainOptions {
                arch: self.setup.request.arch,
                loss: LossSettings { kind: spec.loss, beta_l: spec.beta_l, beta_grad: fixed::BETA_GRAD, l_unit: 1.0 },
                lagrangian_spread: spec.unit == Unit::Spread,
                epochs: spec.epochs,
                batch: fixed::BATCH,
                lr: fixed::LR,
                seed: 0,
                max_samples: None,
                max_dual: None,
                dual_clip: None,
                hidden: spec.hidden,
                layers: spec.layers,
                heads: fixed::HEADS,
                plans: 1,
                wta_relax: 0.0,
                val_fraction: 0.1,
                threads: self.setup.threads,
                frame: true,
                lr_final: Some(fixed::LR_FINAL),
                beta_warmup: spec.epochs / 2,
                dual_feasible: true,
                repair: 0,
                floor_duals: false,
                patience: None,
                clip_grad: None,
            };
            let checkpoint = checkpoint_dir(stem);
            let epochs = spec.epochs;
            let run = || {
                train(self.problem.clone(), &dataset, data, &[], &name, &options, Some(&checkpoint), |record, _| {
                    if record.val_loss.is_finite() {
                        self.detail(&format!(
                            "epoch {}/{epochs}, validation loss {:.3e}",
                            record.epoch, record.val_loss
                        ));
                    }
                })
            };
            let trained = match run() {
                // A checkpoint this trial cannot continue (of a trial of the same number
                // that an earlier run planned and dropped, or damaged): start afresh.
                Err(TrainError::Checkpoint(
                    e @ (CheckpointError::Settings { .. } | CheckpointError::Damaged { .. }),
                )) => {
                    let line = format!("recipe: {e}; training {} afresh", stem.display());
                    if self.tty {
                        self.bar.println(&line);
                    } else {
                        eprintln!("{line}");
                    }
                    std::fs::remove_dir_all(&checkpoint)
                        .map_err(|e| Failure::internal(format!("{}: {e}", checkpoint.display())))?;
                    run()
                }
                other => other,
            }
            .map_err(|e| match e {
                TrainError::Data(m) => Failure::input(format!("{}: {m}", data.display())),
                other => Failure::internal(format!("{}: {other}", stem.display())),
            })?;
            trained.save(&json, &weights).map_err(Failure::internal)?;
            let _ = std::fs::remove_dir_all(&checkpoint);
        }
        let m = ModelFile::read(&json).map_err(Failure::internal)?;
        let t = &m.training;
        Ok(Training {
            seconds: started.elapsed().as_secs_f64(),
            best_epoch: t.best_epoch,
            val_loss: t.history.get(t.best_epoch.wrapping_sub(1)).map_or(f64::NAN, |h| h.val_loss),
            train_samples: t.train_samples,
        })
    }

    fn score(&mut self, stem: &Path, c: Conditioning) -> Result<Score, Failure> {
        let started = Instant::now();
        let r = &self.setup.request;
        let report = self.measure(stem, vec![r.val_seed], r.val_count, Some(c))?;
        let s = &report.seeds[0];
        Ok(Score {
            conditioning: c,
            time_reduction_percent: s.time_reduction_percent,
            iteration_reduction_percent: s.iteration_reduction_percent,
            ms: (s.cold_ms.mean, s.warm_ms.mean),
            iterations: (s.cold_iterations.mean, s.warm_iterations.mean),
            converged: (s.cold_converged, s.warm_converged),
            status_changed: s.status_changed,
            seconds: started.elapsed().as_secs_f64(),
        })
    }

    fn finish(&mut self, state: &State, trial: &Path, out: &Path) -> Result<(), Failure> {
        let choice = state.choice.as_ref().ok_or_else(|| Failure::internal("no choice to write"))?;
        let (from_json, from_weights) = model_paths(trial);
        let (json, weights) = model_paths(out);
        let mut m = ModelFile::read(&from_json).map_err(Failure::internal)?;
        m.name = format!("{}-{}-recipe", state.request.problem, state.request.arch);
        m.repair = choice.conditioning.repair;
        m.floor_duals = choice.conditioning.floor_duals;
        m.recipe = Some(serde_json::to_value(state).map_err(Failure::internal)?);
        let tmp = weights.with_extension("safetensors.tmp");
        std::fs::copy(&from_weights, &tmp).map_err(|e| Failure::internal(format!("{}: {e}", tmp.display())))?;
        std::fs::rename(&tmp, &weights).map_err(|e| Failure::internal(format!("{}: {e}", weights.display())))?;
        toast_planner::files::write_json(&json, &m).map_err(Failure::internal)
    }

    fn report_seeds(&mut self, count: u64) -> Vec<u64> {
        if !self.setup.report_seeds.is_empty() {
            return self.setup.report_seeds.clone();
        }
        // As `toast-lab heldout` draws them: a run id (clock and process id, mixed) per
        // seed, far from the small seeds datasets and scripts use.
        let r = &self.setup.request;
        let mut seeds: Vec<u64> = Vec::new();
        while seeds.len() < count as usize {
            let s = toast_shared::clock::run_id() >> 16;
            if !seeds.contains(&s) && s != r.seed && s != r.val_seed {
                seeds.push(s);
            }
        }
        seeds
    }

    fn report(&mut self, stem: &Path, seeds: &[u64], dir: &Path) -> Result<Report, Failure> {
        let started = Instant::now();
        let report = self.measure(stem, seeds.to_vec(), self.setup.request.report_count, None)?;
        std::fs::create_dir_all(dir).map_err(|e| Failure::internal(format!("{}: {e}", dir.display())))?;
        toast_planner::files::write_json(&dir.join("heldout.json"), &report).map_err(Failure::internal)?;
        std::fs::write(dir.join("heldout.md"), report.markdown())
            .map_err(|e| Failure::internal(format!("{}: {e}", dir.display())))?;
        let seeds: Vec<SeedResult> = report
            .seeds
            .iter()
            .map(|s| SeedResult {
                seed: s.seed,
                instances: s.instances,
                time_reduction_percent: s.time_reduction_percent,
                iteration_reduction_percent: s.iteration_reduction_percent,
                status_changed: s.status_changed,
            })
            .collect();
        let mean = seeds.iter().map(|s| s.time_reduction_percent).sum::<f64>() / seeds.len().max(1) as f64;
        let dir = dir.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        Ok(Report { seeds, mean_time_reduction_percent: mean, dir, seconds: started.elapsed().as_secs_f64() })
    }

    fn say(&mut self, line: &str) {
        if self.tty {
            self.bar.println(line);
        } else {
            eprintln!("{line}");
        }
    }

    fn progress(&mut self, done: usize, planned: usize, what: &str) {
        self.what = what.to_string();
        self.bar.set_length(planned as u64);
        self.bar.set_position(done as u64);
        self.bar.set_message(what.to_string());
    }
}

impl Conditioning {
    /// As overrides of a model's own conditioning.
    pub fn overrides(self) -> toast_predictor::infer::Conditioning {
        toast_predictor::infer::Conditioning { repair: Some(self.repair), floor_duals: Some(self.floor_duals) }
    }
}
