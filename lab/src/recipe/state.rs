//! What a recipe run has done, kept in `DIR/recipe.json` after every step: what it was
//! asked, its datasets, its trials with their validation scores, its choice and its
//! fresh-seed report. The same record goes into the chosen model's JSON.

use serde::{Deserialize, Serialize};
use std::path::Path;
use toast_planner::ProblemSettings;
use toast_predictor::losses::LossKind;
use toast_predictor::net::Arch;

/// A score to compare: NaN below everything, so a broken measurement is never the best.
pub(crate) fn key(x: f64) -> f64 {
    if x.is_nan() { f64::NEG_INFINITY } else { x }
}

/// Format tag of the state file.
pub const STATE_FORMAT: &str = "toast-rt recipe 1";

/// The state file in a recipe's directory.
pub const STATE_FILE: &str = "recipe.json";

/// What a run was asked: two runs into one directory must agree on all of it (the
/// budget, the worker processes and threads may change between them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Request {
    /// The problem.
    pub problem: String,
    /// Its settings, resolved (defaults filled in).
    pub settings: ProblemSettings,
    /// Samples of the dataset.
    pub samples: u64,
    /// The dataset's sampling seed.
    pub seed: u64,
    /// The validation instances' sampling seed.
    pub val_seed: u64,
    /// Validation instances (samples `0..val_count` of `val_seed`).
    pub val_count: u64,
    /// The network.
    pub arch: Arch,
    /// Epochs of the trials before the epochs stage (which tries three times as many).
    pub epochs: usize,
    /// Most relabel passes tried.
    pub relabel: usize,
    /// IPOPT's `max_iter` of every solve (dataset, validation, report).
    pub max_iter: u32,
    /// IPOPT's linear solver of every solve.
    pub linear_solver: String,
    /// Fresh seeds of the report.
    pub report_seeds: u64,
    /// Instances per fresh seed.
    pub report_count: u64,
}

/// The unit of the Lagrangian term (`toast-predictor train --lagrangian-unit`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Unit {
    /// The paper's raw cost units.
    Raw,
    /// The spread of `L*` over the training split.
    Spread,
}

/// The training settings of one trial; everything else is fixed (Adam from 1e-3,
/// cosine decay to 1e-4, the Lagrangian ramp over the first half, batch 64, seed 0,
/// the canonical frame, dual-feasible multipliers).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainSpec {
    /// The loss.
    pub loss: LossKind,
    /// The unit of its Lagrangian term.
    pub unit: Unit,
    /// The weight of its Lagrangian term (lagrangian-mse).
    pub beta_l: f64,
    /// Hidden size.
    pub hidden: usize,
    /// Layers.
    pub layers: usize,
    /// Epochs.
    pub epochs: usize,
    /// The labels: relabel pass (0: the dataset's cold-start optima).
    pub labels: usize,
}

impl TrainSpec {
    /// One line: `lagrangian-mse spread 1e-6, 128x3, 150 epochs, labels 0`.
    pub fn describe(&self) -> String {
        let weight = match self.loss {
            LossKind::LagrangianMse | LossKind::LagrangianGrad => {
                let unit = if self.unit == Unit::Spread { "spread" } else { "raw" };
                format!(" {unit} {:e}", self.beta_l)
            }
            _ => String::new(),
        };
        format!(
            "{}{weight}, {}x{}, {} epochs, labels {}",
            self.loss, self.hidden, self.layers, self.epochs, self.labels
        )
    }
}

/// A warm-start conditioning a model is scored under.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Conditioning {
    /// Gauss-Newton repair steps of the rollout.
    pub repair: usize,
    /// The dual floor.
    pub floor_duals: bool,
}

/// Every conditioning each trial is scored under (the model is trained once).
pub const CONDITIONINGS: [Conditioning; 6] = [
    Conditioning { repair: 0, floor_duals: false },
    Conditioning { repair: 1, floor_duals: false },
    Conditioning { repair: 3, floor_duals: false },
    Conditioning { repair: 0, floor_duals: true },
    Conditioning { repair: 1, floor_duals: true },
    Conditioning { repair: 3, floor_duals: true },
];

/// A model's measurement on the validation instances under one conditioning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// The conditioning.
    pub conditioning: Conditioning,
    /// `1 - mean warm IPOPT time / mean cold IPOPT time`, %: the score.
    pub time_reduction_percent: f64,
    /// The same for the iterations, %.
    pub iteration_reduction_percent: f64,
    /// Mean IPOPT time of the cold and the warm solves, ms.
    pub ms: (f64, f64),
    /// Mean iterations of the cold and the warm solves.
    pub iterations: (f64, f64),
    /// Converged solves, cold and warm.
    pub converged: (usize, usize),
    /// Instances whose warm solve ended otherwise than the cold one.
    pub status_changed: usize,
    /// Wall time of the measurement, s.
    pub seconds: f64,
}

/// What a trial's training gave.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Training {
    /// Wall time, s (of the runs that trained it).
    pub seconds: f64,
    /// The epoch kept.
    pub best_epoch: usize,
    /// Its validation loss (of the training's own hold-out).
    pub val_loss: f64,
    /// Training samples.
    pub train_samples: usize,
}

/// One trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    /// Its number, from 1, in the order first planned.
    pub id: usize,
    /// The stage that asked for it.
    pub stage: String,
    /// Why: what it changes from the best trial before it.
    pub why: String,
    /// Its training settings.
    pub spec: TrainSpec,
    /// Its model's stem, relative to the recipe's directory.
    pub model: String,
    /// Its training, once done.
    pub training: Option<Training>,
    /// Its scores, one per conditioning measured.
    pub scores: Vec<Score>,
    /// Why it was not run when last planned (the budget); cleared when it runs.
    pub skipped: Option<String>,
}

impl Trial {
    /// Whether it is trained and scored under every conditioning.
    pub fn done(&self) -> bool {
        self.training.is_some() && CONDITIONINGS.iter().all(|c| self.scores.iter().any(|s| s.conditioning == *c))
    }

    /// Its best score (the first measured of equals).
    pub fn best(&self) -> Option<&Score> {
        self.scores.iter().fold(None, |best: Option<&Score>, s| match best {
            Some(b) if key(b.time_reduction_percent) >= key(s.time_reduction_percent) => Some(b),
            _ => Some(s),
        })
    }
}

/// A dataset of the run: the cold-start labels (pass 0) or a relabel pass.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Labels {
    /// The pass (0: the dataset itself).
    pub pass: usize,
    /// Its directory, relative to the recipe's.
    pub dir: String,
    /// The trial whose model relabeled the previous pass's labels, and its conditioning.
    pub from: Option<(usize, Conditioning)>,
    /// Solved records.
    pub solved: u64,
    /// Labels the pass replaced by lower-cost optima.
    pub improved: u64,
    /// Mean label cost over the solved records.
    pub mean_cost: f64,
    /// Wall time, s.
    pub seconds: f64,
}

/// The choice.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Choice {
    /// The trial.
    pub trial: usize,
    /// Its settings.
    pub spec: TrainSpec,
    /// Its best conditioning.
    pub conditioning: Conditioning,
    /// Its validation score there, % less IPOPT time.
    pub time_reduction_percent: f64,
    /// Why.
    pub why: String,
    /// The model's stem, relative to the recipe's directory.
    pub model: String,
}

/// One fresh seed of the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedResult {
    /// The seed.
    pub seed: u64,
    /// Instances.
    pub instances: usize,
    /// % less mean IPOPT time than the cold start.
    pub time_reduction_percent: f64,
    /// % fewer mean iterations.
    pub iteration_reduction_percent: f64,
    /// Instances whose warm solve ended otherwise than the cold one.
    pub status_changed: usize,
}

/// The fresh-seed report of the chosen model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Per seed.
    pub seeds: Vec<SeedResult>,
    /// Mean % less IPOPT time over the seeds.
    pub mean_time_reduction_percent: f64,
    /// Where `toast-lab heldout`'s files of it are, relative to the recipe's directory.
    pub dir: String,
    /// Wall time, s.
    pub seconds: f64,
}

/// Everything a run has done.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// [`STATE_FORMAT`].
    pub format: String,
    /// What it was asked.
    pub request: Request,
    /// The datasets, by pass.
    pub labels: Vec<Labels>,
    /// The trials, in the order first planned.
    pub trials: Vec<Trial>,
    /// The choice, once made.
    pub choice: Option<Choice>,
    /// The report's fresh seeds, once drawn (after the choice).
    pub report_seeds: Vec<u64>,
    /// The report, once done.
    pub report: Option<Report>,
}

impl State {
    /// A run not yet started.
    pub fn new(request: Request) -> Self {
        Self {
            format: STATE_FORMAT.into(),
            request,
            labels: Vec::new(),
            trials: Vec::new(),
            choice: None,
            report_seeds: Vec::new(),
            report: None,
        }
    }

    /// The state of the run in `dir` (`None` where none started), refused where it is
    /// damaged or was asked something else than `request` (the difference named).
    pub fn open(dir: &Path, request: &Request) -> Result<Option<Self>, String> {
        let path = dir.join(STATE_FILE);
        if !path.exists() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let state: State = serde_json::from_str(&text)
            .map_err(|e| format!("{}: not a recipe's state file ({e}); choose another --out", path.display()))?;
        if state.format != STATE_FORMAT {
            return Err(format!("{}: format `{}`, expected `{STATE_FORMAT}`", path.display(), state.format));
        }
        if state.request != *request {
            let (a, b) = (serde_json::to_value(&state.request), serde_json::to_value(request));
            let differ = match (a, b) {
                (Ok(serde_json::Value::Object(a)), Ok(serde_json::Value::Object(b))) => a
                    .iter()
                    .filter(|(k, v)| b.get(*k) != Some(v))
                    .map(|(k, v)| format!("{k} {v} there, {} asked", b.get(k).unwrap_or(&serde_json::Value::Null)))
                    .collect::<Vec<_>>()
                    .join(", "),
                _ => "another request".into(),
            };
            return Err(format!(
                "{} holds a recipe run of other settings ({differ}); choose another --out or the same settings",
                dir.display()
            ));
        }
        Ok(Some(state))
    }

    /// Writes the state into `dir` (atomically).
    pub fn save(&self, dir: &Path) -> Result<(), String> {
        toast_planner::files::write_json(&dir.join(STATE_FILE), self).map_err(|e| e.to_string())
    }

    /// The seconds its recorded steps took.
    pub fn seconds(&self) -> f64 {
        let labels: f64 = self.labels.iter().map(|l| l.seconds).sum();
        let trials: f64 = self
            .trials
            .iter()
            .map(|t| t.training.as_ref().map_or(0.0, |x| x.seconds) + t.scores.iter().map(|s| s.seconds).sum::<f64>())
            .sum();
        labels + trials + self.report.as_ref().map_or(0.0, |r| r.seconds)
    }

    /// The best-scored (trial, score) so far: the highest validation time reduction
    /// (the first trial planned of equals).
    pub fn best(&self) -> Option<(&Trial, &Score)> {
        let mut best: Option<(&Trial, &Score)> = None;
        for t in &self.trials {
            if let Some(s) = t.best()
                && best.is_none_or(|(_, b)| key(s.time_reduction_percent) > key(b.time_reduction_percent))
            {
                best = Some((t, s));
            }
        }
        best
    }
}
