//! The recipe's search: its stages, its trials, its budget and its choice, over a
//! [`Runner`] that does the work (datasets, training, the validation solves, the
//! report). Every decision is taken from the scores recorded in the [`State`], so a run
//! started again with the same state takes the same decisions and repeats none of the
//! steps it finished.

use super::state::{
    CONDITIONINGS, Choice, Conditioning, Labels, Report, Score, State, TrainSpec, Training, Trial, Unit, key,
};
use std::path::{Path, PathBuf};
use toast_predictor::losses::LossKind;
use toast_shared::exit::Failure;

/// What does the work of a recipe: each call one step, its wall time in what it returns.
pub trait Runner {
    /// Makes the dataset of the cold-start labels in `dir`, or finishes the one there.
    fn dataset(&mut self, dir: &Path) -> Result<Labels, Failure>;
    /// Relabels the dataset `from` into `to` from the warm starts of the model `stem`
    /// under `conditioning`.
    fn relabel(&mut self, from: &Path, to: &Path, stem: &Path, conditioning: Conditioning) -> Result<Labels, Failure>;
    /// Trains `spec` on the dataset `data` into the model `stem` (continuing its
    /// checkpoint where there is one).
    fn train(&mut self, spec: &TrainSpec, data: &Path, stem: &Path) -> Result<Training, Failure>;
    /// Measures the model `stem` under `conditioning` on the validation instances.
    fn score(&mut self, stem: &Path, conditioning: Conditioning) -> Result<Score, Failure>;
    /// Writes the model `out` (the chosen trial's model with the chosen conditioning and
    /// `state` as its recipe record).
    fn finish(&mut self, state: &State, trial: &Path, out: &Path) -> Result<(), Failure>;
    /// The report's seeds: `count` fresh ones (or those the user gave).
    fn report_seeds(&mut self, count: u64) -> Vec<u64>;
    /// Measures the model `stem` on `seeds`, writing `toast-lab heldout`'s files into `dir`.
    fn report(&mut self, stem: &Path, seeds: &[u64], dir: &Path) -> Result<Report, Failure>;
    /// Tells the user one line (a finished step, a skipped trial, the choice).
    fn say(&mut self, line: &str);
    /// Where the run stands: `done` of about `planned` steps, now doing `what`.
    fn progress(&mut self, done: usize, planned: usize, what: &str);
}

/// The time a run may take, counted as the wall time of its recorded steps (those of
/// earlier, interrupted runs of the same directory included).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Budget {
    /// Seconds.
    pub seconds: f64,
}

impl Budget {
    /// Parses `2h`, `90m`, `45s`, `1h30m` or a number of seconds; refuses zero, a
    /// negative or a malformed duration, and more than a week.
    pub fn parse(s: &str) -> Result<Self, String> {
        let bad = || format!("`{s}` is not a duration (2h, 90m, 1h30m, 45s or seconds)");
        let t = s.trim();
        let mut seconds = 0.0;
        if let Ok(x) = t.parse::<f64>() {
            seconds = x;
        } else {
            let mut number = String::new();
            let mut any = false;
            for c in t.chars() {
                if c.is_ascii_digit() || c == '.' {
                    number.push(c);
                    continue;
                }
                let unit = match c {
                    'h' => 3600.0,
                    'm' => 60.0,
                    's' => 1.0,
                    _ => return Err(bad()),
                };
                let x: f64 = number.parse().map_err(|_| bad())?;
                seconds += x * unit;
                number.clear();
                any = true;
            }
            if !any || !number.is_empty() {
                return Err(bad());
            }
        }
        if !(seconds.is_finite() && seconds > 0.0) {
            return Err(format!("the budget `{s}` is not positive"));
        }
        if seconds > 7.0 * 86400.0 {
            return Err(format!("the budget `{s}` is more than a week"));
        }
        Ok(Self { seconds })
    }
}

/// The Lagrangian weight of `toast-predictor train`'s defaults, in spread units
/// (docs/history/results.md: the term helps only as a small regularizer, 1e-7 to 1e-6 on the
/// rover, up to 1e-4 on PDG, and hurts from 1e-5 and 1e-3).
pub use toast_predictor::cli::train::DEFAULT_BETA_L;

/// The network sizes the size stage tries (hidden x layers), beside the default 128 x 3.
pub const SIZES: [(usize, usize); 2] = [(256, 3), (256, 4)];

/// The share of labels under which a relabel pass counts as settled: no further pass
/// follows it.
pub const SETTLED: f64 = 0.01;

/// How many times the default epochs the epochs stage tries.
pub const EPOCHS_FACTOR: usize = 3;

/// The first trial's settings: `toast-predictor train`'s defaults.
pub fn base_spec(epochs: usize) -> TrainSpec {
    TrainSpec {
        loss: LossKind::LagrangianMse,
        unit: Unit::Spread,
        beta_l: DEFAULT_BETA_L,
        hidden: 128,
        layers: 3,
        epochs,
        labels: 0,
    }
}

/// A best trial: its settings, conditioning, model stem and id.
type Best = (TrainSpec, Conditioning, String, usize);

struct Search<'a, R: Runner> {
    dir: &'a Path,
    state: &'a mut State,
    runner: &'a mut R,
    budget: Budget,
    /// The trials this run's stages have asked for so far, by id: each stage starts
    /// from the best of them, so that a continued run decides as the first did (and not
    /// from trials that earlier runs asked for later).
    reached: Vec<usize>,
}

impl<R: Runner> Search<'_, R> {
    fn save(&mut self) -> Result<(), Failure> {
        self.state.save(self.dir).map_err(Failure::internal)
    }

    fn path(&self, rel: &str) -> PathBuf {
        self.dir.join(rel)
    }

    /// About how many steps the whole run takes (for the progress bar).
    fn planned(&self) -> usize {
        let r = &self.state.request;
        let trials = (1 + 3 + SIZES.len() + r.relabel + 1).max(self.state.trials.len());
        1 + r.relabel + trials * (1 + CONDITIONINGS.len()) + 2
    }

    fn done(&self) -> usize {
        let s = &self.state;
        s.labels.len()
            + s.trials.iter().map(|t| usize::from(t.training.is_some()) + t.scores.len()).sum::<usize>()
            + usize::from(s.choice.is_some())
            + usize::from(s.report.is_some())
    }

    fn progress(&mut self, what: &str) {
        let (done, planned) = (self.done(), self.planned());
        self.runner.progress(done, planned.max(done), what);
    }

    /// Seconds still in the budget.
    fn left(&self) -> f64 {
        self.budget.seconds - self.state.seconds()
    }

    /// Seconds the report will take, from the validation measurements (before any: 0).
    fn report_reserve(&self) -> f64 {
        let r = &self.state.request;
        let per_instance = self.mean_score_seconds().unwrap_or(0.0) / r.val_count.max(1) as f64;
        per_instance * (r.report_seeds * r.report_count) as f64
    }

    fn mean_score_seconds(&self) -> Option<f64> {
        let s: Vec<f64> = self.state.trials.iter().flat_map(|t| t.scores.iter().map(|s| s.seconds)).collect();
        (!s.is_empty()).then(|| s.iter().sum::<f64>() / s.len() as f64)
    }

    /// Seconds training and scoring `spec` will take, from the trials done (`None`
    /// before the first: it always runs). A trial of another size is estimated from
    /// the per-epoch time of the trials done, in proportion to hidden size x layers.
    fn estimate(&self, spec: &TrainSpec) -> Option<f64> {
        let done: Vec<(&TrainSpec, &Training)> =
            self.state.trials.iter().filter_map(|t| Some((&t.spec, t.training.as_ref()?))).collect();
        let per_epoch = |s: &TrainSpec, t: &Training| t.seconds / s.epochs.max(1) as f64;
        let same = done.iter().filter(|(s, _)| s.hidden == spec.hidden && s.layers == spec.layers);
        let train = match same.map(|(s, t)| per_epoch(s, t)).reduce(f64::max) {
            Some(e) => e * spec.epochs as f64,
            None => {
                let size = (spec.hidden * spec.layers) as f64;
                let e =
                    done.iter().map(|(s, t)| per_epoch(s, t) * size / (s.hidden * s.layers) as f64).reduce(f64::max)?;
                e * spec.epochs as f64
            }
        };
        Some(train + self.mean_score_seconds().unwrap_or(0.0) * CONDITIONINGS.len() as f64)
    }

    /// Runs the trial of `spec` (or finishes it, or finds it done) unless it does not
    /// fit the budget; whether it is done.
    fn trial(&mut self, stage: &str, why: &str, spec: TrainSpec) -> Result<bool, Failure> {
        let k = match self.state.trials.iter().position(|t| t.spec == spec) {
            Some(k) => k,
            None => {
                let id = self.state.trials.iter().map(|t| t.id).max().unwrap_or(0) + 1;
                self.state.trials.push(Trial {
                    id,
                    stage: stage.into(),
                    why: why.into(),
                    spec: spec.clone(),
                    model: format!("trials/t{id:02}"),
                    training: None,
                    scores: Vec::new(),
                    skipped: None,
                });
                self.state.trials.len() - 1
            }
        };
        let id = self.state.trials[k].id;
        if !self.reached.contains(&id) {
            self.reached.push(id);
        }
        if self.state.trials[k].done() {
            return Ok(true);
        }
        if self.state.trials[k].training.is_none()
            && let Some(need) = self.estimate(&spec)
        {
            let (left, reserve) = (self.left(), self.report_reserve());
            if need + reserve > left {
                let why = format!(
                    "needs about {need:.0} s with {reserve:.0} s kept for the report, {:.0} s of the budget left",
                    left.max(0.0)
                );
                self.runner.say(&format!("recipe: trial {id} ({}) skipped: {why}", spec.describe()));
                self.state.trials[k].skipped = Some(why);
                self.save()?;
                return Ok(false);
            }
        }
        self.state.trials[k].skipped = None;
        let stem = self.path(&self.state.trials[k].model);
        if self.state.trials[k].training.is_none() {
            let data = self
                .state
                .labels
                .iter()
                .find(|l| l.pass == spec.labels)
                .map(|l| self.path(&l.dir))
                .ok_or_else(|| Failure::internal(format!("trial {id}: no labels of pass {}", spec.labels)))?;
            self.progress(&format!("train trial {id}: {}", spec.describe()));
            let training = self.runner.train(&spec, &data, &stem)?;
            self.state.trials[k].training = Some(training);
            self.save()?;
        }
        for c in CONDITIONINGS {
            if self.state.trials[k].scores.iter().any(|s| s.conditioning == c) {
                continue;
            }
            self.progress(&format!("score trial {id}, repair {} floor {}", c.repair, c.floor_duals));
            let score = self.runner.score(&stem, c)?;
            self.state.trials[k].scores.push(score);
            self.save()?;
        }
        let t = &self.state.trials[k];
        if let (Some(b), Some(tr)) = (t.best(), t.training.as_ref()) {
            let line = format!(
                "recipe: trial {id} ({stage}: {}): {:.1}% less IPOPT time at repair {} floor {} ({:.1}% fewer iterations); trained in {:.0} s",
                spec.describe(),
                b.time_reduction_percent,
                b.conditioning.repair,
                b.conditioning.floor_duals,
                b.iteration_reduction_percent,
                tr.seconds
            );
            self.runner.say(&line);
        }
        Ok(true)
    }

    /// The best-scored of the trials this run has reached: its settings, conditioning,
    /// model and id.
    fn best_spec(&self) -> Result<Best, Failure> {
        self.best_where(|_| true).ok_or_else(|| Failure::internal("no trial was scored"))
    }

    /// The same among the trials on the labels of relabel pass `pass`.
    fn best_on_labels(&self, pass: usize) -> Option<Best> {
        self.best_where(|t| t.spec.labels == pass)
    }

    fn best_where(&self, keep: impl Fn(&Trial) -> bool) -> Option<Best> {
        let mut best: Option<(&Trial, &Score)> = None;
        for t in self.state.trials.iter().filter(|t| self.reached.contains(&t.id) && keep(t)) {
            if let Some(s) = t.best()
                && best.is_none_or(|(_, b)| key(s.time_reduction_percent) > key(b.time_reduction_percent))
            {
                best = Some((t, s));
            }
        }
        best.map(|(t, s)| (t.spec.clone(), s.conditioning, t.model.clone(), t.id))
    }

    fn stages(&mut self) -> Result<(), Failure> {
        let r = self.state.request.clone();
        if self.state.labels.is_empty() {
            self.progress("dataset");
            let mut labels = self.runner.dataset(&self.path("data"))?;
            labels.pass = 0;
            labels.dir = "data".into();
            labels.from = None;
            self.state.labels.push(labels);
            self.save()?;
        }
        let base = base_spec(r.epochs);
        self.trial("base", "the defaults of toast-predictor train", base)?;

        // Losses, each in place of the best's.
        let (from, ..) = self.best_spec()?;
        let losses = [
            (LossKind::Mse, 0.0, "no Lagrangian term"),
            (LossKind::LagrangianMse, 1e-4, "a Lagrangian weight 100x the default's"),
            (LossKind::PrimalMse, 0.0, "no multipliers in the loss"),
        ];
        for (loss, beta_l, why) in losses {
            let spec = TrainSpec { loss, unit: Unit::Spread, beta_l, ..from.clone() };
            if spec != from {
                self.trial("loss", why, spec)?;
            }
        }

        // Network sizes, each in place of the best's.
        let (from, ..) = self.best_spec()?;
        for (hidden, layers) in SIZES {
            let spec = TrainSpec { hidden, layers, ..from.clone() };
            if spec != from {
                self.trial("size", &format!("a network of {hidden}x{layers}"), spec)?;
            }
        }

        // Labels: each pass relabels the last pass's labels from the best model trained
        // on them, and trains the best settings on the new labels; passes go on until
        // a pass replaces fewer than SETTLED of the labels (a pass's score alone is too
        // noisy a reason to stop: on the rover pass 2 scored below pass 1 and pass 3,
        // the shipped models' labels, was not tried).
        for pass in 1..=r.relabel {
            let Some((from, conditioning, model, trial)) = self.best_on_labels(pass - 1) else {
                break;
            };
            let settled = self
                .state
                .labels
                .iter()
                .find(|l| l.pass == pass - 1)
                .is_some_and(|l| l.pass > 0 && (l.improved as f64) < SETTLED * l.solved as f64);
            if settled {
                break;
            }
            if !self.state.labels.iter().any(|l| l.pass == pass) {
                let prev = self.state.labels.iter().find(|l| l.pass == pass - 1).map(|l| l.dir.clone());
                let prev = prev.ok_or_else(|| Failure::internal(format!("no labels of pass {}", pass - 1)))?;
                let need = self.relabel_estimate(pass - 1);
                let spec = TrainSpec { labels: pass, ..from.clone() };
                let need = need + self.estimate(&spec).unwrap_or(0.0);
                let (left, reserve) = (self.left(), self.report_reserve());
                if need + reserve > left {
                    self.runner.say(&format!(
                        "recipe: relabel pass {pass} skipped: it and its trial need about {need:.0} s with {reserve:.0} s kept for the report, {:.0} s of the budget left",
                        left.max(0.0)
                    ));
                    break;
                }
                self.progress(&format!("relabel pass {pass} from trial {trial}"));
                let to = format!("data-relabel-{pass}");
                let mut labels =
                    self.runner.relabel(&self.path(&prev), &self.path(&to), &self.path(&model), conditioning)?;
                labels.pass = pass;
                labels.dir = to;
                labels.from = Some((trial, conditioning));
                self.runner.say(&format!(
                    "recipe: relabel pass {pass} (trial {trial}'s warm starts): {} of {} labels replaced by lower-cost optima, mean cost {:.6}",
                    labels.improved, labels.solved, labels.mean_cost
                ));
                self.state.labels.push(labels);
                self.save()?;
            }
            let spec = TrainSpec { labels: pass, ..from.clone() };
            if !self.trial("relabel", &format!("the labels of relabel pass {pass}"), spec)? {
                break;
            }
        }

        // More epochs.
        let (from, ..) = self.best_spec()?;
        let spec = TrainSpec { epochs: from.epochs * EPOCHS_FACTOR, ..from.clone() };
        self.trial("epochs", &format!("{EPOCHS_FACTOR}x the epochs"), spec)?;
        // Trials an earlier run planned that this one did not reach, and never trained,
        // are not part of this run: they go.
        let before = self.state.trials.len();
        let reached = &self.reached;
        self.state.trials.retain(|t| t.training.is_some() || reached.contains(&t.id));
        if self.state.trials.len() != before {
            self.save()?;
        }
        Ok(())
    }

    /// Seconds a relabel pass of the labels of `pass` takes: a warm solve per solved
    /// record, at the best trial's mean warm time, twice for the predictions and the
    /// chunks.
    fn relabel_estimate(&self, pass: usize) -> f64 {
        let solved = self.state.labels.iter().find(|l| l.pass == pass).map_or(0, |l| l.solved);
        let warm_ms = self.state.best().map_or(0.0, |(_, s)| s.ms.1);
        2.0 * solved as f64 * warm_ms / 1e3
    }

    fn choose(&mut self) -> Result<(), Failure> {
        let scored = self.state.trials.iter().map(|t| t.scores.len()).sum::<usize>();
        let skipped = self.state.trials.iter().filter(|t| t.skipped.is_some()).count();
        let (t, s) = self.state.best().ok_or_else(|| Failure::internal("no trial was scored"))?;
        let why = format!(
            "the highest validation score (% less mean IPOPT time than the cold start on samples 0..{} of seed {}) of {scored} measurements of {} trials ({skipped} skipped for the budget)",
            self.state.request.val_count,
            self.state.request.val_seed,
            self.state.trials.len() - skipped
        );
        let choice = Choice {
            trial: t.id,
            spec: t.spec.clone(),
            conditioning: s.conditioning,
            time_reduction_percent: s.time_reduction_percent,
            why,
            model: "model".into(),
        };
        if self.state.choice.as_ref() != Some(&choice) {
            // A report is of the model chosen before (a run continued with more budget):
            // the new one gets its own, on seeds drawn afresh.
            self.state.report = None;
            self.state.report_seeds.clear();
            self.state.choice = Some(choice);
            self.save()?;
        }
        Ok(())
    }

    fn finish_and_report(&mut self) -> Result<(), Failure> {
        let choice = self.state.choice.clone().ok_or_else(|| Failure::internal("no choice"))?;
        let trial = self.state.trials.iter().find(|t| t.id == choice.trial).map(|t| t.model.clone());
        let trial = trial.ok_or_else(|| Failure::internal("the chosen trial is gone"))?;
        let (trial, out) = (self.path(&trial), self.path(&choice.model));
        self.progress("write the model");
        self.runner.finish(self.state, &trial, &out)?;
        let c = choice.conditioning;
        self.runner.say(&format!(
            "recipe: chose trial {} ({}) at repair {} floor {}: {:.1}% less IPOPT time on the validation instances; wrote {}",
            choice.trial,
            choice.spec.describe(),
            c.repair,
            c.floor_duals,
            choice.time_reduction_percent,
            out.display()
        ));
        if self.state.report.is_none() {
            if self.state.report_seeds.is_empty() {
                self.state.report_seeds = self.runner.report_seeds(self.state.request.report_seeds);
                self.save()?;
            }
            let seeds = self.state.report_seeds.clone();
            self.progress(&format!("report on fresh seeds {seeds:?}"));
            let dir = format!("{}.heldout", choice.model);
            let report = self.runner.report(&out, &seeds, &self.path(&dir))?;
            self.state.report = Some(report);
            self.save()?;
            self.runner.finish(self.state, &trial, &out)?;
        }
        Ok(())
    }
}

/// Runs (or continues) the recipe recorded in `state`, in `dir`, with `runner`, within
/// `budget`: the stages, the choice, the model, the report. The state is saved in
/// `dir` after every step.
pub fn search<R: Runner>(dir: &Path, state: &mut State, runner: &mut R, budget: Budget) -> Result<(), Failure> {
    let mut s = Search { dir, state, runner, budget, reached: Vec::new() };
    s.stages()?;
    s.choose()?;
    s.finish_and_report()?;
    let (done, planned) = (s.done(), s.done());
    s.runner.progress(done, planned, "done");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recipe::state::{Request, SeedResult};
    use toast_planner::ProblemSettings;
    use toast_predictor::net::Arch;

    /// A runner whose scores are a function of the settings, each training taking
    /// `train_seconds` x epochs / 10 x hidden / 128; it fails at the training numbered
    /// `fail_at` (a killed run).
    struct Fake {
        trainings: Vec<TrainSpec>,
        models: std::collections::HashMap<PathBuf, TrainSpec>,
        scorings: usize,
        relabels: usize,
        /// Labels each relabel pass replaces (of 100), by pass.
        improved: Vec<u64>,
        fail_at: Option<usize>,
        train_seconds: f64,
        finished: Option<State>,
    }

    impl Fake {
        fn new() -> Self {
            Self {
                trainings: Vec::new(),
                models: Default::default(),
                scorings: 0,
                relabels: 0,
                improved: vec![50; 10],
                fail_at: None,
                train_seconds: 1.0,
                finished: None,
            }
        }
    }

    /// The fake's score: mse best, larger networks and relabeled labels better, repair
    /// 1 with the floor best.
    fn fake_score(spec: &TrainSpec, c: Conditioning) -> f64 {
        let loss = match spec.loss {
            LossKind::Mse => 40.0,
            LossKind::LagrangianMse if spec.beta_l > 1e-5 => 10.0,
            LossKind::LagrangianMse => 35.0,
            _ => 20.0,
        };
        let cond = match (c.repair, c.floor_duals) {
            (1, true) => 5.0,
            (0, false) => 0.0,
            _ => 2.0,
        };
        loss + cond + spec.hidden as f64 / 64.0 + 3.0 * spec.labels as f64 - 3.0 * f64::from(u8::from(spec.labels >= 2))
    }

    impl Runner for Fake {
        fn dataset(&mut self, _: &Path) -> Result<Labels, Failure> {
            Ok(Labels {
                pass: 9,
                dir: String::new(),
                from: None,
                solved: 100,
                improved: 0,
                mean_cost: 1.0,
                seconds: 1.0,
            })
        }
        fn relabel(&mut self, _: &Path, _: &Path, _: &Path, _: Conditioning) -> Result<Labels, Failure> {
            let improved = self.improved[self.relabels];
            self.relabels += 1;
            Ok(Labels { pass: 9, dir: String::new(), from: None, solved: 100, improved, mean_cost: 0.5, seconds: 1.0 })
        }
        fn train(&mut self, spec: &TrainSpec, _: &Path, stem: &Path) -> Result<Training, Failure> {
            if self.fail_at == Some(self.trainings.len() + 1) {
                return Err(Failure::internal("killed"));
            }
            self.trainings.push(spec.clone());
            self.models.insert(stem.to_path_buf(), spec.clone());
            let seconds = self.train_seconds * spec.epochs as f64 / 10.0 * spec.hidden as f64 / 128.0;
            Ok(Training { seconds, best_epoch: spec.epochs, val_loss: 1e-3, train_samples: 80 })
        }
        fn score(&mut self, stem: &Path, c: Conditioning) -> Result<Score, Failure> {
            self.scorings += 1;
            let t = fake_score(&self.models[stem], c);
            Ok(Score {
                conditioning: c,
                time_reduction_percent: t,
                iteration_reduction_percent: t,
                ms: (10.0, 10.0 * (1.0 - t / 100.0)),
                iterations: (40.0, 40.0 * (1.0 - t / 100.0)),
                converged: (10, 10),
                status_changed: 0,
                seconds: 0.1,
            })
        }
        fn finish(&mut self, state: &State, _: &Path, _: &Path) -> Result<(), Failure> {
            self.finished = Some(state.clone());
            Ok(())
        }
        fn report_seeds(&mut self, count: u64) -> Vec<u64> {
            (0..count).map(|k| 1000 + k).collect()
        }
        fn report(&mut self, _: &Path, seeds: &[u64], _: &Path) -> Result<Report, Failure> {
            let seeds: Vec<SeedResult> = seeds
                .iter()
                .map(|&seed| SeedResult {
                    seed,
                    instances: 10,
                    time_reduction_percent: 50.0,
                    iteration_reduction_percent: 50.0,
                    status_changed: 0,
                })
                .collect();
            Ok(Report { seeds, mean_time_reduction_percent: 50.0, dir: "model.heldout".into(), seconds: 0.5 })
        }
        fn say(&mut self, _: &str) {}
        fn progress(&mut self, _: usize, _: usize, _: &str) {}
    }

    fn request() -> Request {
        Request {
            problem: "rover".into(),
            settings: ProblemSettings::new(),
            samples: 100,
            seed: 0,
            val_seed: 1,
            val_count: 10,
            arch: Arch::Ff,
            epochs: 10,
            relabel: 3,
            max_iter: 3000,
            linear_solver: "faer".into(),
            report_seeds: 3,
            report_count: 10,
        }
    }

    fn dir() -> tempfile::TempDir {
        tempfile::tempdir().unwrap()
    }

    #[test]
    fn the_choice_is_the_best_scored_trial_and_conditioning() {
        let d = dir();
        let mut state = State::new(request());
        let mut fake = Fake::new();
        search(d.path(), &mut state, &mut fake, Budget { seconds: 1e6 }).unwrap();
        // Every measurement's maximum is the choice.
        let (mut best, mut at) = (f64::NEG_INFINITY, (0, Conditioning { repair: 9, floor_duals: false }));
        for t in &state.trials {
            for s in &t.scores {
                if s.time_reduction_percent > best {
                    best = s.time_reduction_percent;
                    at = (t.id, s.conditioning);
                }
            }
        }
        let choice = state.choice.as_ref().unwrap();
        assert_eq!((choice.trial, choice.conditioning), at);
        assert_eq!(choice.conditioning, Conditioning { repair: 1, floor_duals: true });
        // The search followed the scores: mse beat the default loss, 256x3 the sizes (the
        // first of equals), then three relabel passes (pass 2 scored no better than pass
        // 1, pass 3 better), then the epochs (no better).
        assert_eq!(choice.spec.loss, LossKind::Mse);
        assert_eq!((choice.spec.hidden, choice.spec.layers, choice.spec.labels), (256, 3, 3));
        assert_eq!(fake.relabels, 3);
        let relabeled: Vec<usize> =
            state.trials.iter().filter(|t| t.stage == "relabel").map(|t| t.spec.labels).collect();
        assert_eq!(relabeled, vec![1, 2, 3]);
        // Each pass relabeled from the best model on the labels before it (the first
        // planned of equals).
        let on = |labels: usize| {
            let mut best: Option<&Trial> = None;
            for t in state.trials.iter().filter(|t| t.spec.labels == labels) {
                let v = t.best().unwrap().time_reduction_percent;
                if best.is_none_or(|b| v > b.best().unwrap().time_reduction_percent) {
                    best = Some(t);
                }
            }
            best.unwrap().id
        };
        let from: Vec<usize> = state.labels.iter().filter_map(|l| l.from.map(|f| f.0)).collect();
        assert_eq!(from, vec![on(0), on(1), on(2)]);
        assert_eq!(state.trials.last().unwrap().stage, "epochs");
        assert_eq!(state.trials.last().unwrap().spec.epochs, 30);
        assert_eq!(state.report_seeds, vec![1000, 1001, 1002]);
        assert!(state.report.is_some());
        // The model's record is the final state, the report included.
        assert_eq!(fake.finished.as_ref(), Some(&state));
        // Saved: a reopened state is this one.
        assert_eq!(State::open(d.path(), &request()).unwrap().as_ref(), Some(&state));
    }

    #[test]
    fn a_tiny_budget_runs_the_first_trial_only_and_picks_its_best_conditioning() {
        let d = dir();
        let mut state = State::new(request());
        let mut fake = Fake::new();
        search(d.path(), &mut state, &mut fake, Budget { seconds: 0.5 }).unwrap();
        assert_eq!(fake.trainings.len(), 1);
        assert_eq!(fake.relabels, 0);
        let trained: Vec<&Trial> = state.trials.iter().filter(|t| t.training.is_some()).collect();
        assert_eq!(trained.len(), 1);
        assert!(state.trials.iter().skip(1).all(|t| t.skipped.is_some()), "{:?}", state.trials);
        let choice = state.choice.as_ref().unwrap();
        let best = trained[0].scores.iter().map(|s| s.time_reduction_percent).fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(choice.time_reduction_percent, best);
        assert_eq!((choice.trial, choice.conditioning), (1, Conditioning { repair: 1, floor_duals: true }));
        // A larger budget later continues the same run: the skipped trials run, the
        // first is not trained again.
        let mut more = Fake::new();
        search(d.path(), &mut state, &mut more, Budget { seconds: 1e6 }).unwrap();
        assert!(!more.trainings.contains(&base_spec(10)));
        assert!(state.trials.iter().all(|t| t.skipped.is_none() && t.done()));
        // The choice changed, so the report is the new model's, on seeds drawn again.
        assert_ne!(state.choice.as_ref().unwrap().trial, 1);
        assert_eq!(more.finished.as_ref(), Some(&state));
    }

    #[test]
    fn a_killed_run_continues_without_repeating_a_finished_trial() {
        let d = dir();
        let mut state = State::new(request());
        let mut fake = Fake::new();
        fake.fail_at = Some(3);
        assert!(search(d.path(), &mut state, &mut fake, Budget { seconds: 1e6 }).is_err());
        assert_eq!(fake.trainings.len(), 2);
        // The state on disk holds the two trials done, each scored under every conditioning.
        let mut reopened = State::open(d.path(), &request()).unwrap().unwrap();
        assert_eq!(reopened.trials.iter().filter(|t| t.done()).count(), 2);
        let mut again = Fake::new();
        search(d.path(), &mut reopened, &mut again, Budget { seconds: 1e6 }).unwrap();
        let first_two: Vec<TrainSpec> = fake.trainings.clone();
        for spec in &first_two {
            assert!(!again.trainings.contains(spec), "{spec:?} trained again");
        }
        // Every other trial ran once: the whole search equals an uninterrupted one.
        let mut whole = State::new(request());
        let d2 = dir();
        let mut uninterrupted = Fake::new();
        search(d2.path(), &mut whole, &mut uninterrupted, Budget { seconds: 1e6 }).unwrap();
        assert_eq!(first_two.len() + again.trainings.len(), uninterrupted.trainings.len());
        let specs = |s: &State| s.trials.iter().map(|t| t.spec.clone()).collect::<Vec<_>>();
        assert_eq!(specs(&reopened), specs(&whole));
        assert_eq!(reopened.choice, whole.choice);
        // A finished run started again does nothing.
        let mut idle = Fake::new();
        search(d2.path(), &mut whole, &mut idle, Budget { seconds: 1e6 }).unwrap();
        assert_eq!((idle.trainings.len(), idle.scorings, idle.relabels), (0, 0, 0));
    }

    #[test]
    fn relabel_passes_stop_once_a_pass_replaces_almost_no_label() {
        let d = dir();
        let mut state = State::new(request());
        let mut fake = Fake::new();
        fake.improved = vec![50, 0, 50];
        search(d.path(), &mut state, &mut fake, Budget { seconds: 1e6 }).unwrap();
        // Pass 2 replaced none: its labels are trained on, and no third pass follows.
        assert_eq!(fake.relabels, 2);
        assert_eq!(state.labels.iter().map(|l| l.pass).collect::<Vec<_>>(), vec![0, 1, 2]);
        assert!(state.trials.iter().any(|t| t.spec.labels == 2));
        assert!(state.trials.iter().all(|t| t.spec.labels <= 2));
    }

    #[test]
    fn another_request_in_the_same_directory_is_refused() {
        let d = dir();
        let mut state = State::new(request());
        search(d.path(), &mut state, &mut Fake::new(), Budget { seconds: 0.5 }).unwrap();
        let other = Request { samples: 200, ..request() };
        let e = State::open(d.path(), &other).unwrap_err();
        assert!(e.contains("samples 100 there, 200 asked"), "{e}");
    }

    #[test]
    fn budgets_parse_as_durations() {
        assert_eq!(Budget::parse("2h").unwrap().seconds, 7200.0);
        assert_eq!(Budget::parse("1h30m").unwrap().seconds, 5400.0);
        assert_eq!(Budget::parse("90m").unwrap().seconds, 5400.0);
        assert_eq!(Budget::parse("45s").unwrap().seconds, 45.0);
        assert_eq!(Budget::parse("600").unwrap().seconds, 600.0);
        for bad in ["", "2x", "h", "0", "-1h", "1h30", "9999h", "nan"] {
            assert!(Budget::parse(bad).is_err(), "{bad}");
        }
    }
}
