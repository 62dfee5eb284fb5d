//! Training: the network forward in candle, the TOAST loss and its exact gradient from
//! the planner, Adam, the best epoch by validation loss, and with a checkpoint folder
//! ([`crate::checkpoint`]) the state after every epoch, from which an interrupted run
//! continues.

use crate::adam::{Adam, AdamSettings, AdamState};
use crate::checkpoint::{self, Checkpoint, CheckpointError, CheckpointState};
use crate::grad_clip::GradClip;
use crate::losses::{LossSettings, LossWorkspace, Target};
use crate::model_file::{DatasetRef, EpochRecord, MODEL_FORMAT, ModelFile, TrainingRecord, fingerprint};
use crate::net::{Arch, NetShape, Network, Params};
use crate::normalize::Normalization;
use crate::outputs::OutputMap;
use candle_core::backprop::GradStore;
use candle_core::{Device, Tensor};
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;
use toast_planner::dataset::{Dataset, LayoutInfo};
use toast_planner::frame::PointMut;
use toast_planner::{Nlp, Ocp, Sampler};

mod instances;

/// What to train.
#[derive(Debug, Clone)]
pub struct TrainOptions {
    /// Architecture.
    pub arch: Arch,
    /// Loss and its weights (`l_unit` as given, unless `lagrangian_spread`).
    pub loss: LossSettings,
    /// Measure `L* - L_hat` in the spread (standard deviation) of `L*` over the
    /// training split, so that `beta_L` carries no cost unit of the problem.
    pub lagrangian_spread: bool,
    /// Epochs.
    pub epochs: usize,
    /// Batch size.
    pub batch: usize,
    /// Adam learning rate.
    pub lr: f64,
    /// Seed of the initialization, the validation hold-out and the shuffles.
    pub seed: u64,
    /// Use at most this many training samples.
    pub max_samples: Option<usize>,
    /// Leave out training records with a multiplier (lambda or nu) of larger magnitude:
    /// degenerate optima whose multipliers would widen the output normalization.
    pub max_dual: Option<f64>,
    /// Clip multipliers to `[-c, c]` (the paper's ablation).
    pub dual_clip: Option<f64>,
    /// Hidden size (d_model).
    pub hidden: usize,
    /// Layers.
    pub layers: usize,
    /// Attention heads.
    pub heads: usize,
    /// Plans (output heads, [`NetShape::plans`]): more than 1 trains them winner takes
    /// all over every distinct optimum of each instance, split by instance.
    pub plans: usize,
    /// The relaxed winner-takes-all share of the losing plans.
    pub wta_relax: f64,
    /// Share of the training split held out for validation.
    pub val_fraction: f64,
    /// Threads, each taking a share of every batch (network, loss, backward pass).
    pub threads: usize,
    /// Train in each instance's canonical frame ([`toast_planner::frame`]).
    pub frame: bool,
    /// Learning rate of the last epoch, reached by a cosine schedule (`None`: constant).
    pub lr_final: Option<f64>,
    /// Epochs over which `beta_L` and `beta_grad` ramp up linearly from zero (epoch 1
    /// trains on the MSE part alone): the Lagrangian term of a random network is huge
    /// and its gradient would otherwise swamp the MSE.
    pub beta_warmup: usize,
    /// Give the network's multipliers of one-sided constraints their dual-feasible sign
    /// by construction (a ReLU after the output scaling): inactive constraints then get
    /// exact zeros, and the Lagrangian term cannot be met by wrong-signed multipliers.
    pub dual_feasible: bool,
    /// Repair steps recorded in the model as the predictor's default (not used in
    /// training: the losses see the plain rollout).
    pub repair: usize,
    /// Dual floor recorded in the model as the predictor's default.
    pub floor_duals: bool,
    /// Stop once this many epochs after the Lagrangian ramp have not lowered the best
    /// validation loss (`None`: run all epochs).
    pub patience: Option<usize>,
    /// Scale a batch's gradient down to at most this many times the running mean of the
    /// earlier batches' gradient norms ([`GradClip`]; `None`: no clipping).
    pub clip_grad: Option<f64>,
}

/// Why training cannot run.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The dataset does not fit this problem or has too few solved samples.
    #[error("{0}")]
    Data(String),
    /// The checkpoint cannot be continued (damaged, or of a run with other settings).
    #[error("{0}")]
    Checkpoint(#[from] CheckpointError),
    /// The framework failed.
    #[error("candle: {0}")]
    Candle(#[from] candle_core::Error),
}

/// A trained model: its description and its best weights.
pub struct Trained {
    /// `NAME.json`.
    pub model: ModelFile,
    /// The weights, by parameter name.
    pub weights: HashMap<String, Tensor>,
}

impl Trained {
    /// Writes `NAME.json` and `NAME.safetensors` (weights first, description last, each
    /// atomically).
    pub fn save(&self, json: &Path, weights: &Path) -> Result<(), String> {
        if let Some(dir) = json.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        let tmp = weights.with_extension("safetensors.tmp");
        candle_core::safetensors::save(&self.weights, &tmp).map_err(|e| format!("{}: {e}", tmp.display()))?;
        std::fs::rename(&tmp, weights).map_err(|e| format!("{}: {e}", weights.display()))?;
        toast_planner::files::write_json(json, &self.model).map_err(|e| e.to_string())
    }
}

/// `(theta, w, lambda, nu)` of one dataset record, in the network's frame.
type Point = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

struct Sample {
    theta: Vec<f64>,
    theta_norm: Vec<f32>,
    target: Target,
}

/// Mean loss of `batch` and, unless `grads` is `None`, the gradient of the mean with
/// respect to the predictions, of a network of `plans.0` plans trained with the relaxed
/// winner-takes-all share `plans.1` ([`crate::losses::batch_loss_plans`]). Runs on the
/// caller's thread: the batch's shares are already spread over the workers
/// ([`in_shares`]).
#[allow(clippy::too_many_arguments)] // the loss's inputs
fn batch_loss<P: Ocp + Clone>(
    ws: &mut LossWorkspace<P>,
    settings: &LossSettings,
    norm: &Normalization,
    map: &OutputMap,
    samples: &[&Sample],
    preds: &[f64],
    (plans, relax): (usize, f64),
    grads: Option<&mut [f64]>,
) -> f64 {
    let samples = samples.iter().map(|s| (s.theta.as_slice(), &s.target));
    crate::losses::batch_loss_plans(ws, settings, norm, map, samples, preds, plans, relax, grads)
}

/// The seeded shuffle of `items`, the `--max-samples` cap and the validation hold-out:
/// the training and validation shares. `what` names the items where too few are left.
fn hold_out<T>(mut items: Vec<T>, o: &TrainOptions, dir: &Path, what: &str) -> Result<(Vec<T>, Vec<T>), TrainError> {
    Sampler::for_sample(o.seed, 0x7A11).shuffle(&mut items);
    if let Some(m) = o.max_samples {
        items.truncate(m);
    }
    let n_val = ((items.len() as f64 * o.val_fraction).round() as usize).max(1);
    if items.len() < n_val + 1 {
        return Err(TrainError::Data(format!("{} has only {} solved training {what}", dir.display(), items.len())));
    }
    let val = items.split_off(items.len() - n_val);
    Ok((items, val))
}

/// `f` on each worker's share of `batch`, with that worker's loss workspace, on `pool`;
/// the results in the order of the shares.
fn in_shares<P, T, F>(pool: &rayon::ThreadPool, batch: &[&Sample], workspaces: &mut [LossWorkspace<P>], f: F) -> Vec<T>
where
    P: Ocp + Clone + Send,
    T: Send,
    F: Fn(&[&Sample], &mut LossWorkspace<P>) -> T + Sync,
{
    let per = batch.len().div_ceil(workspaces.len().max(1)).max(1);
    pool.install(|| batch.par_chunks(per).zip(workspaces.par_iter_mut()).map(|(part, ws)| f(part, ws)).collect())
}

fn dataset_ref(d: &Dataset, dir: &Path) -> DatasetRef {
    DatasetRef {
        path: dir.into(),
        fingerprint: fingerprint(&d.meta),
        samples: d.meta.settings.samples,
        seed: d.meta.settings.seed,
    }
}

fn to_f64(t: &Tensor) -> candle_core::Result<Vec<f64>> {
    Ok(t.flatten_all()?.to_vec1::<f32>()?.into_iter().map(f64::from).collect())
}

/// The standard deviation of `values`; `None` where it is zero or not finite.
fn spread(values: impl Iterator<Item = f64>) -> Option<f64> {
    let v: Vec<f64> = values.collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let sd = (v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n).sqrt();
    (sd.is_finite() && sd > 0.0).then_some(sd)
}

/// What decides a run's arithmetic, for its checkpoint: every option but the threads
/// (by the command line's names), and the identity of each dataset (its fingerprint and
/// the relabeling passes its labels went through).
fn run_settings(o: &TrainOptions, sets: &[(&Dataset, &Path)]) -> serde_json::Value {
    let data: Vec<serde_json::Value> = sets
        .iter()
        .map(|(d, _)| serde_json::json!({ "fingerprint": fingerprint(&d.meta), "relabeled": d.meta.relabeled }))
        .collect();
    let mut settings = serde_json::json!({
        "--arch": o.arch,
        "--loss": o.loss.kind,
        "--beta-l": o.loss.beta_l,
        "--beta-grad": o.loss.beta_grad,
        "--lagrangian-unit": if o.lagrangian_spread { "spread" } else { "raw" },
        "--epochs": o.epochs,
        "--batch": o.batch,
        "--lr": o.lr,
        "--lr-final": o.lr_final,
        "--seed": o.seed,
        "--max-samples": o.max_samples,
        "--max-dual": o.max_dual,
        "--dual-clip": o.dual_clip,
        "--hidden": o.hidden,
        "--layers": o.layers,
        "--heads": o.heads,
        "--world-frame": !o.frame,
        "--beta-warmup": o.beta_warmup,
        "--free-duals": !o.dual_feasible,
        "--repair": o.repair,
        "--floor-duals": o.floor_duals,
        "--patience": o.patience,
        "--clip-grad": o.clip_grad,
        "validation share": o.val_fraction,
        "--data and --extra-data": data,
    });
    // Added only for several plans, so that the checkpoints of one-plan runs continue.
    if o.plans > 1 {
        settings["--plans"] = o.plans.into();
        settings["--wta-relax"] = o.wta_relax.into();
    }
    settings
}

/// The best epoch so far: its validation loss, its number and its weights.
type Best = (f64, usize, HashMap<String, Tensor>);

/// Where a run stands between epochs: what a checkpoint keeps besides the tensors.
struct Progress {
    done: usize,
    history: Vec<EpochRecord>,
    best: Option<Best>,
    order: Vec<usize>,
    seen: usize,
    /// Seconds of training in earlier runs (those this one continues).
    seconds: f64,
    stopped: Option<usize>,
    resumed_after: Vec<usize>,
}

/// Takes the run up from the checkpoint in `dir`: the weights, Adam, the clip, the
/// batch order and the history.
fn resume(
    dir: &Path,
    mut c: Checkpoint,
    params: &Params,
    opt: &mut Adam,
    clip: Option<&mut GradClip>,
    n_train: usize,
    epochs: usize,
) -> Result<Progress, TrainError> {
    let damaged = |message: String| CheckpointError::Damaged { dir: dir.into(), message };
    if c.state.epoch > epochs {
        return Err(damaged(format!("it is past epoch {} of {epochs}", c.state.epoch)).into());
    }
    let mut best_weights = HashMap::new();
    let (mut m, mut v) = (Vec::new(), Vec::new());
    for (name, var) in params.named() {
        let like = var.as_tensor();
        var.set(&c.take(dir, "param", name, like)?)?;
        best_weights.insert(name.clone(), c.take(dir, "best", name, like)?);
        m.push(c.take(dir, "adam.m", name, like)?);
        v.push(c.take(dir, "adam.v", name, like)?);
    }
    let s = c.state;
    // The counters the run goes on adding to, read from the file: at most what the epochs
    // done can have made (a step takes at least one sample, a clip is of a step), so that
    // none of them overflows later.
    let most = s.epoch.checked_mul(n_train);
    if most.is_none_or(|most| s.seen > most || s.adam_steps > s.seen || s.clip.is_some_and(|c| c.1 > s.adam_steps)) {
        return Err(damaged(format!(
            "its counts (samples seen {}, steps {}, clipped {:?}) are more than {} epochs of {n_train} samples make",
            s.seen,
            s.adam_steps,
            s.clip.map(|c| c.1),
            s.epoch
        ))
        .into());
    }
    opt.restore(&AdamState { step_t: s.adam_steps, m, v }).map_err(damaged)?;
    match (clip, s.clip) {
        (Some(clip), Some(state)) => clip.restore(state),
        (None, None) => {}
        _ => return Err(damaged("its gradient clip does not match the run's".into()).into()),
    }
    let mut sorted = s.order.clone();
    sorted.sort_unstable();
    if sorted.len() != n_train || sorted.iter().enumerate().any(|(k, &i)| k != i) {
        return Err(damaged(format!("its batch order is not one of the {n_train} training samples")).into());
    }
    let mut resumed_after = s.resumed_after;
    if s.stopped.is_none() && s.epoch < epochs {
        resumed_after.push(s.epoch);
    }
    Ok(Progress {
        done: s.epoch,
        history: s.history,
        best: Some((s.best_val_loss, s.best_epoch, best_weights)),
        order: s.order,
        seen: s.seen,
        seconds: s.seconds,
        stopped: s.stopped,
        resumed_after,
    })
}

/// Writes the checkpoint of the epochs done into `dir`.
#[allow(clippy::too_many_arguments)] // the run's parts, each of its own kind
fn save_checkpoint(
    dir: &Path,
    p: &Progress,
    settings: &serde_json::Value,
    params: &Params,
    opt: &Adam,
    clip: Option<&GradClip>,
    seconds: f64,
    threads: usize,
) -> Result<(), TrainError> {
    let Some((best_val_loss, best_epoch, best_weights)) = p.best.as_ref() else {
        return Ok(());
    };
    let adam = opt.state()?;
    let mut tensors = HashMap::new();
    for (k, (name, var)) in params.named().iter().enumerate() {
        tensors.insert(format!("param.{name}"), var.as_tensor().clone());
        if let Some(b) = best_weights.get(name) {
            tensors.insert(format!("best.{name}"), b.clone());
        }
        tensors.insert(format!("adam.m.{name}"), adam.m[k].clone());
        tensors.insert(format!("adam.v.{name}"), adam.v[k].clone());
    }
    let state = CheckpointState {
        format: checkpoint::CHECKPOINT_FORMAT.into(),
        settings: settings.clone(),
        epoch: p.done,
        tensors: checkpoint::tensor_file(p.done),
        history: p.history.clone(),
        best_epoch: *best_epoch,
        best_val_loss: *best_val_loss,
        order: p.order.clone(),
        adam_steps: adam.step_t,
        clip: clip.map(GradClip::state),
        stopped: p.stopped,
        resumed_after: p.resumed_after.clone(),
        seen: p.seen,
        seconds,
        threads,
    };
    Ok(checkpoint::write(dir, &state, &tensors)?)
}

/// Trains a network on the solved training records of `dataset` for `problem` (and on
/// those of every `extra` dataset: more samples of the same problem, whose test splits
/// stay unused), calling `on_epoch` after every epoch. With `checkpoint`, a folder, the
/// run continues from the checkpoint there if there is one (refusing one of other
/// settings) and writes one after every epoch.
#[allow(clippy::too_many_arguments)] // the run's inputs, each of its own kind
pub fn train<P: Ocp + Clone>(
    problem: P,
    dataset: &Dataset,
    dataset_dir: &Path,
    extra: &[(Dataset, PathBuf)],
    name: &str,
    o: &TrainOptions,
    checkpoint: Option<&Path>,
    mut on_epoch: impl FnMut(&EpochRecord, usize),
) -> Result<Trained, TrainError> {
    let nlp = Nlp::new(problem).map_err(|e| TrainError::Data(e.to_string()))?;
    let layout = LayoutInfo::of(&nlp);
    let meta = &dataset.meta;
    let sets: Vec<(&Dataset, &Path)> =
        std::iter::once((dataset, dataset_dir)).chain(extra.iter().map(|(d, p)| (d, p.as_path()))).collect();
    for &(d, dir) in &sets {
        if d.meta.settings.problem != nlp.problem().name() || d.meta.layout != layout {
            return Err(TrainError::Data(format!(
                "{} holds a {} dataset whose layout differs from this build's {} problem",
                dir.display(),
                d.meta.settings.problem,
                nlp.problem().name()
            )));
        }
        if d.meta.settings.problem_settings != meta.settings.problem_settings {
            return Err(TrainError::Data(format!(
                "{} was generated with other problem settings ({}) than {} ({})",
                dir.display(),
                d.meta.settings.problem_settings,
                dataset_dir.display(),
                meta.settings.problem_settings
            )));
        }
    }
    let map = OutputMap::new(&nlp);
    // (dataset, record) of every solved training sample.
    let mut train_idx: Vec<(usize, usize)> =
        sets.iter().enumerate().flat_map(|(s, (d, _))| d.solved_split().0.into_iter().map(move |k| (s, k))).collect();
    if let Some(limit) = o.max_dual {
        let within = |&(s, k): &(usize, usize)| {
            let r = &sets[s].0.records;
            r.lambda_of(k).iter().chain(r.nu_of(k)).all(|x| x.abs() <= limit)
        };
        train_idx.retain(within);
    }
    // The seeded shuffle, the cap, the validation hold-out: of records, or with several
    // plans of whole instances, each with all its optima.
    let (train_idx, val_idx, instances) = if o.plans > 1 {
        let (t, v) = hold_out(instances::group_by_instance(&sets, train_idx), o, dataset_dir, "instances")?;
        let counts = (t.len(), v.len());
        (t.concat(), v.concat(), Some(counts))
    } else {
        let (t, v) = hold_out(train_idx, o, dataset_dir, "samples")?;
        (t, v, None)
    };
    // Every sample in the frame the network will see (the world frame unless `frame`).
    let moved = |&(s, k): &(usize, usize)| -> Point {
        let r = &sets[s].0.records;
        let (mut theta, mut w, mut lambda, mut nu) =
            (r.theta_of(k).to_vec(), r.w_of(k).to_vec(), r.lambda_of(k).to_vec(), r.nu_of(k).to_vec());
        if o.frame {
            let problem = nlp.problem();
            let f = problem.frame(&theta);
            problem.move_theta(&f, &mut theta, true);
            problem.move_point(&f, PointMut { w: &mut w, lambda: &mut lambda, nu: &mut nu }, true);
        }
        (theta, w, lambda, nu)
    };
    let train_points: Vec<_> = train_idx.iter().map(moved).collect();
    let val_points: Vec<_> = val_idx.iter().map(moved).collect();
    let norm = Normalization::fit(
        &layout,
        &map,
        train_points.iter().map(|(t, w, l, n)| (t.as_slice(), w.as_slice(), l.as_slice(), n.as_slice())),
        o.dual_clip,
    );
    let threads = o.threads.max(1);
    // The batch's shares run on a pool of `threads` workers, and candle's GEMMs inside
    // them (rayon-parallel) on the same pool: their own threads on top of ours
    // oversubscribed the cores.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| TrainError::Data(format!("cannot start {threads} training threads: {e}")))?;
    let mut workspaces: Vec<LossWorkspace<P>> = (0..threads).map(|_| LossWorkspace::new(nlp.clone())).collect();
    let mut make = |points: Vec<Point>| -> Vec<Sample> {
        points
            .into_iter()
            .map(|(theta, w, lambda, nu)| {
                let mut theta_norm = vec![0.0f32; theta.len()];
                norm.theta(&theta, &mut theta_norm);
                let target = workspaces[0].target(&map, &theta, &w, &lambda, &nu, o.dual_clip);
                Sample { theta, theta_norm, target }
            })
            .collect()
    };
    let train_set = make(train_points);
    let val_set = make(val_points);
    let mut settings = o.loss;
    if o.lagrangian_spread {
        settings.l_unit = spread(train_set.iter().map(|s| s.target.l_star)).ok_or_else(|| {
            TrainError::Data("L* takes one value over the training split: it has no spread to measure in".into())
        })?;
    }

    let dev = Device::Cpu;
    let shape = NetShape {
        arch: o.arch,
        inputs: layout.n_theta,
        steps: map.steps,
        width: map.width,
        hidden: o.hidden,
        layers: o.layers,
        heads: o.heads,
        plans: o.plans.max(1),
    };
    let plans = shape.plans;
    let mut params = Params::new(&dev, o.seed);
    let net = Network::new(shape, &mut params)?;
    let mut opt = Adam::new(params.vars(), AdamSettings::with_lr(o.lr))?;
    let mut clip = o.clip_grad.map(|factor| GradClip::new(params.vars(), factor));
    let slots = Tensor::from_vec(map.slot.iter().map(|&s| s as u32).collect::<Vec<_>>(), map.n_pred(), &dev)?;
    let to_t = |v: &[f64]| Tensor::from_vec(v.iter().map(|&x| x as f32).collect::<Vec<_>>(), (1, v.len()), &dev);
    // prediction = mean + scale y / 2 (see Normalization::prediction).
    let phalf: Vec<f64> = norm.pred_scale.iter().map(|s| 0.5 * s).collect();
    let (pmin, pscale) = (to_t(&norm.pred_mean)?, to_t(&phalf)?);
    // Dual feasibility: p -> free * p + s * relu(s * p), s the required sign (0: free).
    let signs = if o.dual_feasible { map.dual_signs(&nlp) } else { vec![0.0; map.n_pred()] };
    let free: Vec<f64> = signs.iter().map(|s| if *s == 0.0 { 1.0 } else { 0.0 }).collect();
    let (sign_t, free_t) = (to_t(&signs)?, to_t(&free)?);
    let predict = |batch: &[&Sample]| -> candle_core::Result<Tensor> {
        let x: Vec<f32> = batch.iter().flat_map(|s| s.theta_norm.iter().copied()).collect();
        let x = Tensor::from_vec(x, (batch.len(), layout.n_theta), &dev)?;
        // [B, plans * outputs] -> [B * plans, outputs]: one row per plan of each sample.
        let y = net.forward(&x)?.reshape((batch.len() * plans, map.n_outputs()))?;
        let p = y.index_select(&slots, 1)?.broadcast_mul(&pscale)?.broadcast_add(&pmin)?;
        if !o.dual_feasible {
            return Ok(p);
        }
        p.broadcast_mul(&free_t)? + p.broadcast_mul(&sign_t)?.relu()?.broadcast_mul(&sign_t)?
    };
    // Validation batches are shared out like training batches (the network's forward
    // pass on one thread was 6% of an LSTM epoch with both cores otherwise idle).
    let evaluate = |workspaces: &mut [LossWorkspace<P>], set: &[Sample]| -> candle_core::Result<f64> {
        let mut total = 0.0;
        for chunk in set.chunks(o.batch.max(1)) {
            let refs: Vec<&Sample> = chunk.iter().collect();
            let parts = in_shares(&pool, &refs, workspaces, |part, ws| -> candle_core::Result<f64> {
                let p = to_f64(&predict(part)?.detach())?;
                Ok(part.len() as f64 * batch_loss(ws, &settings, &norm, &map, part, &p, (plans, 0.0), None))
            });
            for part in parts {
                total += part?;
            }
        }
        Ok(total / set.len() as f64)
    };

    let settings_json = run_settings(o, &sets);
    let resumed = match checkpoint {
        Some(dir) => match Checkpoint::read(dir)? {
            Some(c) => {
                c.check_settings(dir, &settings_json)?;
                Some(resume(dir, c, &params, &mut opt, clip.as_mut(), train_set.len(), o.epochs)?)
            }
            None => None,
        },
        None => None,
    };
    let mut p = resumed.unwrap_or_else(|| Progress {
        done: 0,
        history: Vec::new(),
        best: None,
        order: (0..train_set.len()).collect(),
        seen: 0,
        seconds: 0.0,
        stopped: None,
        resumed_after: Vec::new(),
    });
    let started = Instant::now();
    let batches_per_epoch = train_set.len().div_ceil(o.batch.max(1));
    let first = if p.stopped.is_some() { o.epochs + 1 } else { p.done + 1 };
    for epoch in first..=o.epochs {
        if let Some(last) = o.lr_final {
            let progress = if o.epochs > 1 { (epoch - 1) as f64 / (o.epochs - 1) as f64 } else { 1.0 };
            opt.set_learning_rate(last + 0.5 * (o.lr - last) * (1.0 + (std::f64::consts::PI * progress).cos()));
        }
        let mut loss = settings;
        if o.beta_warmup > 0 {
            let ramp = ((epoch - 1) as f64 / o.beta_warmup as f64).min(1.0);
            loss.beta_l *= ramp;
            loss.beta_grad *= ramp;
        }
        let t0 = Instant::now();
        Sampler::for_sample(o.seed, epoch as u64).shuffle(&mut p.order);
        let mut total = 0.0;
        for (b, chunk) in p.order.chunks(o.batch.max(1)).enumerate() {
            let refs: Vec<&Sample> = chunk.iter().map(|&k| &train_set[k]).collect();
            // Data parallel: each thread takes a share of the batch through the network,
            // the loss and the backward pass (one GEMM thread each: rayon's parallel GEMMs
            // measured no faster at these sizes); the gradients are summed.
            let (loss, share_of) = (&loss, |part: &[&Sample]| part.len() as f64 / refs.len() as f64);
            let results =
                in_shares(&pool, &refs, &mut workspaces, |part, ws| -> candle_core::Result<(f64, GradStore)> {
                    let pred = predict(part)?;
                    let p = to_f64(&pred)?;
                    let mut g = vec![0.0; p.len()];
                    let part_loss = batch_loss(ws, loss, &norm, &map, part, &p, (plans, o.wta_relax), Some(&mut g));
                    // The part's mean, weighed by its share of the batch.
                    let share = share_of(part);
                    let g: Vec<f32> = g.iter().map(|&x| (x * share) as f32).collect();
                    let g = Tensor::from_vec(g, pred.dims(), &dev)?;
                    // The surrogate sum(grad * prediction) has the loss's gradient.
                    let grads = (pred * g)?.sum_all()?.backward()?;
                    Ok((part_loss * part.len() as f64, grads))
                });
            let mut merged: Option<GradStore> = None;
            for result in results {
                let (part_total, grads) = result?;
                total += part_total;
                match merged.as_mut() {
                    Some(m) => m.extend(grads)?,
                    None => merged = Some(grads),
                }
            }
            if let Some(mut grads) = merged {
                if let Some(clip) = clip.as_mut() {
                    clip.apply(&mut grads)?;
                }
                opt.step(&grads)?;
            }
            p.seen += chunk.len();
            on_epoch(
                &EpochRecord { epoch, train_loss: f64::NAN, val_loss: f64::NAN, seconds: 0.0 },
                (epoch - 1) * batches_per_epoch + b + 1,
            );
        }
        let train_loss = total / train_set.len() as f64;
        let val_loss = evaluate(&mut workspaces, &val_set)?;
        let record = EpochRecord { epoch, train_loss, val_loss, seconds: t0.elapsed().as_secs_f64() };
        on_epoch(&record, epoch * batches_per_epoch);
        if p.best.as_ref().is_none_or(|(v, _, _)| val_loss < *v || v.is_nan()) {
            p.best = Some((val_loss, epoch, params.snapshot()?));
        }
        p.history.push(record);
        p.done = epoch;
        if let (Some(patience), Some(&(_, best_epoch, _))) = (o.patience, p.best.as_ref()) {
            // Epochs of the ramp change the loss itself: they do not count as stalls.
            if epoch.saturating_sub(best_epoch.max(o.beta_warmup)) >= patience && epoch < o.epochs {
                p.stopped = Some(epoch);
            }
        }
        if let Some(dir) = checkpoint {
            let seconds = p.seconds + started.elapsed().as_secs_f64();
            save_checkpoint(dir, &p, &settings_json, &params, &opt, clip.as_ref(), seconds, threads)?;
        }
        if p.stopped.is_some() {
            break;
        }
    }
    let elapsed = p.seconds + started.elapsed().as_secs_f64();
    let (history, seen, stopped, resumed_after) = (p.history, p.seen, p.stopped, p.resumed_after);
    let (_, best_epoch, weights) = p.best.ok_or_else(|| TrainError::Data("no epoch ran (--epochs 0?)".into()))?;
    let model = ModelFile {
        format: MODEL_FORMAT.into(),
        name: name.into(),
        problem: nlp.problem().name().into(),
        problem_settings: meta.settings.problem_settings.clone(),
        legacy_r_dist: None,
        net: shape,
        onnx: None,
        loss: settings,
        dual_clip: o.dual_clip,
        frame: o.frame,
        dual_feasible: o.dual_feasible,
        normalization: norm,
        output_map: map,
        layout,
        dataset: dataset_ref(dataset, dataset_dir),
        repair: o.repair,
        floor_duals: o.floor_duals,
        extra_datasets: extra.iter().map(|(d, p)| dataset_ref(d, p)).collect(),
        training: TrainingRecord {
            epochs: o.epochs,
            batch: o.batch,
            lr: o.lr,
            lr_final: o.lr_final,
            beta_warmup: o.beta_warmup,
            seed: o.seed,
            max_samples: o.max_samples,
            max_dual: o.max_dual,
            train_samples: train_set.len(),
            val_samples: val_set.len(),
            best_epoch,
            patience: o.patience,
            stopped,
            clip_grad: o.clip_grad,
            clipped_batches: clip.as_ref().map(GradClip::clipped),
            history,
            resumed_after,
            wta_relax: (plans > 1).then_some(o.wta_relax),
            instances,
            samples_per_second: seen as f64 / elapsed.max(1e-9),
            threads,
        },
        code_version: format!("toast-predictor {}", env!("CARGO_PKG_VERSION")),
        recipe: None,
    };
    Ok(Trained { model, weights })
}
