//! `toast-predictor train`.

use super::{Failure, Outcome};
use crate::checkpoint::{CheckpointError, checkpoint_dir, epochs_done};
use crate::losses::{LossKind, LossSettings};
use crate::model_file::model_paths;
use crate::net::{Arch, MAX_HIDDEN, MAX_LAYERS, MAX_PLANS};
use crate::train::{TrainOptions, train};
use clap::builder::RangedU64ValueParser;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use toast_planner::dataset::{Dataset, MAX_SAMPLES};
use toast_planner::{Problem, ProblemSettings, ProblemTask, Registry};

/// Train a network on a dataset's solved training samples.
///
/// The network maps normalized theta to the controls and multipliers; the states are the
/// rollout of the clipped controls; the loss is one of SPEC.md section 6. A tenth of the
/// training split is held out for validation and the epoch with the lowest validation
/// loss is kept. Seeded and reproducible. Writes OUT.safetensors (weights) and OUT.json
/// (problem, architecture, loss, hyper-parameters, normalization, dataset fingerprint,
/// losses per epoch), the JSON last: its presence means the training is done. The
/// defaults (lagrangian-mse's Lagrangian term at 1e-6 in spread units and ramped in over
/// half the epochs, a cosine decay to a tenth of --lr, one repair step) gave warm starts
/// faster than the cold start on every problem measured (docs/training.md, "Defaults");
/// `toast-lab recipe` searches the settings that matter by measured IPOPT time. With
/// --resume, a checkpoint after every epoch in OUT.ckpt/ lets a killed or preempted run
/// continue where it stopped.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Dataset directory (from `toast-solver dataset`).
    #[arg(long)]
    data: PathBuf,
    /// Further datasets of the same problem (another --seed of `toast-solver dataset`)
    /// whose training splits join the training set; repeatable. The test split stays
    /// --data's, so `eval --data` measures on samples no dataset trained on.
    #[arg(long, value_name = "DIR")]
    extra_data: Vec<PathBuf>,
    /// Network: lstm, ff or transformer.
    #[arg(long, value_parser = |s: &str| s.parse::<Arch>())]
    arch: Arch,
    /// Loss: mse, primal-mse, lagrangian, lagrangian-grad or lagrangian-mse.
    #[arg(long, value_parser = |s: &str| s.parse::<LossKind>())]
    loss: LossKind,
    /// Epochs (1 to 1,000,000; the default 150, measured against 50 on validation
    /// seeds of the car, the rover and the rendezvous, docs/training.md "Defaults").
    #[arg(long, default_value_t = DEFAULT_EPOCHS, value_parser = RangedU64ValueParser::<usize>::new().range(1..=MAX_EPOCHS))]
    epochs: usize,
    /// Batch size (1 to 10,000,000, a dataset's most samples).
    #[arg(long, default_value_t = 64, value_parser = RangedU64ValueParser::<usize>::new().range(1..=MAX_SAMPLES))]
    batch: usize,
    /// Adam learning rate.
    #[arg(long, default_value = "1e-3")]
    lr: f64,
    /// Seed of the initialization, the validation hold-out and the batch order.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output stem: writes OUT.safetensors and OUT.json (e.g. models/rover-lstm-mse).
    #[arg(long)]
    out: PathBuf,
    /// Use at most this many training samples (with --plans above 1: instances, each
    /// with all its optima), validation included.
    #[arg(long)]
    max_samples: Option<usize>,
    /// Leave out training records with a multiplier (lambda or nu) larger than M in
    /// magnitude: degenerate optima (such as visited states that pass an obstacle at the
    /// clearance radius right after the start, multipliers up to 1e8) whose labels would
    /// widen the output normalization for every record.
    #[arg(long, value_name = "M")]
    max_dual: Option<f64>,
    /// Weight of (L* - L_hat)^2 in lagrangian-grad and lagrangian-mse (default: 1e-6 for
    /// lagrangian-mse, in spread units, where the term helps as a small regularizer on
    /// every problem measured and hurts from 1e-5 on the rover, docs/history/results.md; the
    /// SPEC's 0.1 for lagrangian-grad).
    #[arg(long)]
    beta_l: Option<f64>,
    /// The unit of L* - L_hat in the Lagrangian term: `spread`, the standard deviation of
    /// L* over the training split (scale-free: --beta-l carries no cost unit; the default
    /// of lagrangian-mse), or `raw`, the paper's (the default of lagrangian and
    /// lagrangian-grad; --beta-l then depends on the problem's cost scale: the shipped
    /// lagrangian-mse models use 1e-4 on the rover and 1e-11 on PDG). Recorded in the
    /// model.
    #[arg(long, value_parser = ["raw", "spread"])]
    lagrangian_unit: Option<String>,
    /// Weight of |grad_w L_hat|^2 in lagrangian-grad.
    #[arg(long, default_value = "0.01")]
    beta_grad: f64,
    /// Clip the multipliers to [-C, C] (the paper's ablation; off by default).
    #[arg(long, value_name = "C")]
    dual_clip: Option<f64>,
    /// Hidden size (d_model of the transformer; 1 to 4096).
    #[arg(long, default_value_t = 128, value_parser = RangedU64ValueParser::<usize>::new().range(1..=MAX_HIDDEN as u64))]
    hidden: usize,
    /// Layers (1 to 64).
    #[arg(long, default_value_t = 3, value_parser = RangedU64ValueParser::<usize>::new().range(1..=MAX_LAYERS as u64))]
    layers: usize,
    /// Attention heads (transformer).
    #[arg(long, default_value_t = 4)]
    heads: usize,
    /// Plans: output heads, each a whole warm start, trained winner takes all (each
    /// sample's loss is its best plan's) so that they can take an instance's different
    /// optima instead of averaging between them; the predictor then sends the plan of
    /// least merit. With more than 1, the records of one theta in --data and
    /// --extra-data (a dataset and its relabeling passes) are that instance's optima, an
    /// optimum found twice kept once, and stay in one split. Feedforward and
    /// transformer; 1 to 16.
    #[arg(long, default_value_t = 1, value_parser = RangedU64ValueParser::<usize>::new().range(1..=MAX_PLANS as u64))]
    plans: usize,
    /// With --plans above 1: the share of each sample's loss given to its losing plans
    /// (the relaxed winner-takes-all; 0 trains only the best plan, which can leave a
    /// plan that never wins untrained). At least 0 and below 0.5, so the winner weighs
    /// more than any loser.
    #[arg(long, default_value_t = 0.05)]
    wta_relax: f64,
    /// Threads, each taking a share of every batch through the network, the loss and the
    /// backward pass (default: the cores this process may use). Candle's own operations
    /// inside a share run on one thread unless `RAYON_NUM_THREADS` or `CANDLE_NUM_THREADS`
    /// says otherwise: its threads would only contend with these. 1 to 1024.
    #[arg(long, value_parser = RangedU64ValueParser::<usize>::new().range(1..=1024))]
    threads: Option<usize>,
    /// Show the network each instance in the world frame, as the paper does, instead of
    /// its canonical frame (rover: start pose at the origin, obstacles by distance along
    /// the start heading; PDG: rotated into the x-z plane). The canonical frame is an
    /// exact symmetry of the problem and makes learning easier.
    #[arg(long)]
    world_frame: bool,
    /// Learning rate of the last epoch, reached by a cosine schedule from --lr (default: a
    /// tenth of --lr, the schedule of every shipped model; --lr-final equal to --lr keeps
    /// the rate constant).
    #[arg(long)]
    lr_final: Option<f64>,
    /// Ramp --beta-l and --beta-grad up linearly over this many epochs, from zero in the
    /// first (which then trains on the MSE part alone). The Lagrangian of a random
    /// network is huge; without a ramp its gradient swamps the MSE of lagrangian-mse
    /// (default: half of --epochs for lagrangian-mse, 0 for the other losses).
    #[arg(long)]
    beta_warmup: Option<usize>,
    /// Let the multipliers of one-sided constraints take either sign, as the paper does,
    /// instead of projecting them onto their dual-feasible sign (a ReLU: exact zeros for
    /// inactive constraints, and no wrong-signed way to meet the Lagrangian term).
    #[arg(long)]
    free_duals: bool,
    /// Gauss-Newton repair steps of the rollout that the model's users (predict, serve,
    /// eval) take by default, recorded in its JSON; training itself sees the plain
    /// rollout (0: the paper's plain rollout). Measured on PDG (3 steps, 100 test
    /// instances): warm iterations 19.0 -> 15.7; one step is the default, which the
    /// problems with terminal conditions gain from (docs/training.md, "Defaults").
    #[arg(long, default_value_t = DEFAULT_REPAIR, value_parser = clap::value_parser!(u16).range(0..=toast_planner::MAX_REPAIR_STEPS as i64))]
    repair: u16,
    /// Record the dual floor (see `eval --floor-duals`) as the model's default.
    /// Measured on the rover feedforward network (300 test instances): warm iterations
    /// 20.9 -> 19.8.
    #[arg(long)]
    floor_duals: bool,
    /// Stop early once this many epochs in a row (after the --beta-warmup ramp) have not
    /// lowered the best validation loss; --epochs stays the cap and the length of the
    /// learning-rate schedule. Recorded in the model with the epoch it stopped after.
    #[arg(long)]
    patience: Option<usize>,
    /// Scale a batch's gradient down to at most F times the running mean of the earlier
    /// batches' gradient norms (F at least 1; off by default). For the Lagrangian losses,
    /// whose training can jump back to its initial plateau once their weight is full
    /// (docs/results.md). Recorded in the model with the number of batches clipped.
    #[arg(long, value_name = "F")]
    clip_grad: Option<f64>,
    /// Keep a checkpoint in OUT.ckpt/ after every epoch (weights, optimizer state, batch
    /// order, best epoch, losses), and continue from the one there if there is one;
    /// without one the run starts afresh. The run then ends with the model an
    /// uninterrupted run gives: the same weights with the same --threads (other threads
    /// change only the rounding). A checkpoint of other settings or data is refused.
    /// Delete OUT.ckpt/ when the model is no longer to be continued.
    #[arg(long)]
    resume: bool,
}

/// `--beta-l` of lagrangian-mse unless given, in spread units.
pub const DEFAULT_BETA_L: f64 = 1e-6;

/// `--epochs` unless given.
pub const DEFAULT_EPOCHS: usize = 150;

/// `--repair` unless given.
pub const DEFAULT_REPAIR: u16 = 1;

/// The loss settings the flags give, with each loss's defaults where they are absent:
/// `(settings, spread unit, warm-up epochs)`.
fn loss_settings(a: &Args) -> (LossSettings, bool, usize) {
    let mse = a.loss == LossKind::LagrangianMse;
    let beta_l = a.beta_l.unwrap_or(if mse { DEFAULT_BETA_L } else { 0.1 });
    let spread = a.lagrangian_unit.as_deref().map_or(mse, |u| u == "spread");
    let warmup = a.beta_warmup.unwrap_or(if mse { a.epochs / 2 } else { 0 });
    (LossSettings { kind: a.loss, beta_l, beta_grad: a.beta_grad, l_unit: 1.0 }, spread, warmup)
}

/// The most epochs a run takes: the epoch numbers enter the progress count (epochs x
/// batches) and a stopped run's `epochs + 1`.
const MAX_EPOCHS: u64 = 1_000_000;

struct Run<'a> {
    args: &'a Args,
    dataset: Dataset,
    extra: Vec<(Dataset, PathBuf)>,
}

impl ProblemTask for Run<'_> {
    type Output = Outcome;

    fn run<P: Problem>(self, problem: P, _: &ProblemSettings) -> Outcome {
        let a = self.args;
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let (loss, lagrangian_spread, beta_warmup) = loss_settings(a);
        let options = TrainOptions {
            arch: a.arch,
            loss,
            epochs: a.epochs,
            batch: a.batch,
            lr: a.lr,
            seed: a.seed,
            max_samples: a.max_samples,
            max_dual: a.max_dual,
            dual_clip: a.dual_clip,
            hidden: a.hidden,
            layers: a.layers,
            heads: a.heads,
            plans: a.plans,
            wta_relax: a.wta_relax,
            val_fraction: 0.1,
            threads: a.threads.unwrap_or(cores),
            frame: !a.world_frame,
            lr_final: Some(a.lr_final.unwrap_or(a.lr / 10.0)),
            beta_warmup,
            lagrangian_spread,
            dual_feasible: !a.free_duals,
            repair: usize::from(a.repair),
            floor_duals: a.floor_duals,
            patience: a.patience,
            clip_grad: a.clip_grad,
        };
        let name = a.out.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let checkpoint = a.resume.then(|| checkpoint_dir(&a.out));
        // Said once the checkpoint is taken up (an error is the only line otherwise).
        let mut resume_note = checkpoint.as_ref().map(|dir| match epochs_done(dir) {
            Some(done) => format!("train {name}: continuing from {} after epoch {done} of {}", dir.display(), a.epochs),
            None => format!("train {name}: no checkpoint in {}: starting afresh", dir.display()),
        });
        let tty = std::io::stderr().is_terminal();
        let bar = ProgressBar::hidden();
        let mut started = false;
        let trained = train(
            problem,
            &self.dataset,
            &a.data,
            &self.extra,
            &name,
            &options,
            checkpoint.as_deref(),
            |record, done| {
                if !started {
                    started = true;
                    if let Some(note) = resume_note.take() {
                        eprintln!("{note}");
                    }
                    if tty {
                        bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
                    }
                    if let Ok(style) =
                        ProgressStyle::with_template("train {prefix} [{bar:30}] epoch {msg} {elapsed} (eta {eta})")
                    {
                        bar.set_style(style.progress_chars("=> "));
                    }
                    bar.set_prefix(name.clone());
                }
                bar.set_position(done as u64);
                if record.train_loss.is_finite() {
                    let line = format!(
                        "{}/{}: train loss {:.4e}, validation loss {:.4e}, {:.1} s",
                        record.epoch, a.epochs, record.train_loss, record.val_loss, record.seconds
                    );
                    if tty {
                        bar.println(&line);
                    } else {
                        eprintln!("train {name}: epoch {line}");
                    }
                    bar.set_message(format!("{}/{} (val {:.3e})", record.epoch, a.epochs, record.val_loss));
                }
            },
        )
        .map_err(|e| match e {
            crate::train::TrainError::Data(m) => Failure::input(m),
            crate::train::TrainError::Checkpoint(
                e @ (CheckpointError::Damaged { .. } | CheckpointError::Settings { .. }),
            ) => Failure::input(e),
            // A checkpoint the system refuses to write (the --out it lives under).
            crate::train::TrainError::Checkpoint(e @ CheckpointError::Write { .. }) => Failure::output(e),
            other => Failure::internal(other),
        })?;
        bar.finish_and_clear();
        if let Some(note) = resume_note {
            eprintln!("{note}: no epoch was left to train");
        }
        let (json, weights) = model_paths(&a.out);
        trained.save(&json, &weights).map_err(Failure::output)?;
        let t = &trained.model.training;
        if let (Some(stopped), Some(p)) = (t.stopped, t.patience) {
            eprintln!("train {name}: stopped after epoch {stopped}: {p} epochs without a lower validation loss");
        }
        eprintln!(
            "train {name}: kept epoch {} (validation loss {:.4e}); {} training / {} validation samples, {:.1} samples/s on {} threads; wrote {} and {}",
            t.best_epoch,
            t.history[t.best_epoch - 1].val_loss,
            t.train_samples,
            t.val_samples,
            t.samples_per_second,
            t.threads,
            json.display(),
            weights.display()
        );
        Ok(())
    }
}

/// Runs the command.
pub fn run<R: Registry>(args: Args) -> Outcome {
    let lr_ok = args.lr.is_finite() && args.lr > 0.0 && args.lr_final.is_none_or(|l| l.is_finite() && l > 0.0);
    if !lr_ok || args.patience == Some(0) {
        return Err(Failure::input("--lr, --lr-final and --patience must be positive"));
    }
    if args.beta_l.is_some_and(|b| !(b.is_finite() && b >= 0.0))
        || !(args.beta_grad.is_finite() && args.beta_grad >= 0.0)
    {
        return Err(Failure::input("--beta-l and --beta-grad must be finite and not negative"));
    }
    if args.clip_grad.is_some_and(|f| !(f.is_finite() && f >= 1.0)) {
        return Err(Failure::input("--clip-grad must be a finite factor of at least 1"));
    }
    if !(0.0..0.5).contains(&args.wta_relax) {
        return Err(Failure::input("--wta-relax must be at least 0 and below 0.5"));
    }
    if args.plans > 1 && args.arch == Arch::Lstm {
        return Err(Failure::input("--plans above 1 is built for --arch ff and transformer, not lstm"));
    }
    if args.arch == Arch::Transformer && (args.heads == 0 || !args.hidden.is_multiple_of(args.heads)) {
        return Err(Failure::input(format!("--hidden {} is not a multiple of --heads {}", args.hidden, args.heads)));
    }
    let dataset = Dataset::open(&args.data).map_err(Failure::input)?;
    let mut extra = Vec::new();
    for dir in &args.extra_data {
        let d = Dataset::open(dir).map_err(Failure::input)?;
        if d.meta.settings.problem != dataset.meta.settings.problem {
            return Err(Failure::input(format!(
                "--extra-data {} holds a {} dataset, --data a {} one",
                dir.display(),
                d.meta.settings.problem,
                dataset.meta.settings.problem
            )));
        }
        extra.push((d, dir.clone()));
    }
    let (problem, settings) = (dataset.meta.settings.problem.clone(), dataset.meta.settings.problem_settings.clone());
    R::run(&problem, &settings, Run { args: &args, dataset, extra })
        .map_err(|e| Failure::input(format!("{}: {e}", args.data.display())))?
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    fn parse(extra: &[&str]) -> Args {
        let base = ["train", "--data", "d", "--out", "m", "--arch", "ff"];
        Cli::try_parse_from(base.iter().chain(extra)).unwrap().args
    }

    #[test]
    fn each_loss_gets_its_measured_defaults_and_a_flag_overrides_them() {
        // lagrangian-mse: the term in spread units at 1e-6, ramped in over half the epochs.
        let (l, spread, warmup) = loss_settings(&parse(&["--loss", "lagrangian-mse", "--epochs", "40"]));
        assert_eq!((l.beta_l, spread, warmup), (DEFAULT_BETA_L, true, 20));
        // The paper's losses keep the SPEC's raw weight and no ramp; mse has no term.
        for loss in ["lagrangian-grad", "lagrangian", "mse", "primal-mse"] {
            let (l, spread, warmup) = loss_settings(&parse(&["--loss", loss]));
            assert_eq!((l.beta_l, spread, warmup), (0.1, false, 0), "{loss}");
        }
        // Given flags win, each on its own.
        let a =
            parse(&["--loss", "lagrangian-mse", "--beta-l", "1e-4", "--lagrangian-unit", "raw", "--beta-warmup", "0"]);
        let (l, spread, warmup) = loss_settings(&a);
        assert_eq!((l.beta_l, spread, warmup), (1e-4, false, 0));
        let (l, spread, _) = loss_settings(&parse(&["--loss", "lagrangian-grad", "--lagrangian-unit", "spread"]));
        assert_eq!((l.beta_l, spread), (0.1, true));
        // One repair step and 150 epochs unless told otherwise.
        assert_eq!(parse(&["--loss", "mse"]).repair, DEFAULT_REPAIR);
        assert_eq!(parse(&["--loss", "mse"]).epochs, 150);
        assert_eq!(parse(&["--loss", "mse", "--repair", "0"]).repair, 0);
    }
}
