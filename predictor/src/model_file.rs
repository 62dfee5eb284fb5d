//! Model files: `NAME.safetensors` (the weights, f32, by parameter name) and `NAME.json`
//! (everything else needed to use them: problem, network shape, loss, normalization,
//! output map, dataset fingerprint, training history).

use crate::losses::LossSettings;
use crate::net::{Arch, MAX_HIDDEN, MAX_LAYERS, MAX_PLANS, NetShape};
use crate::normalize::Normalization;
use crate::outputs::OutputMap;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use toast_planner::ProblemSettings;
use toast_planner::dataset::{DatasetMeta, LayoutInfo};

/// Format tag of model descriptions.
pub const MODEL_FORMAT: &str = "toast-rt model 1";

/// One epoch of training.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochRecord {
    /// Epoch number, from 1.
    pub epoch: usize,
    /// Mean training loss over the epoch (null in the file: not a number).
    #[serde(with = "number_or_null")]
    pub train_loss: f64,
    /// Mean validation loss after the epoch (null in the file: not a number).
    #[serde(with = "number_or_null")]
    pub val_loss: f64,
    /// Wall time of the epoch, s.
    pub seconds: f64,
}

/// An `f64` that JSON holds as a number, or as `null` where it is not finite (JSON has
/// no NaN): written as serde_json writes any `f64`, read back with `null` as NaN.
pub mod number_or_null {
    use serde::{Deserialize, Deserializer, Serializer};

    /// Writes `x` (serde_json writes a non-finite one as `null`).
    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_f64(*x)
    }

    /// Reads a number, or `null` as NaN.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// How the model was trained (all zero in the JSON of an ONNX network trained elsewhere,
/// which may leave it out).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainingRecord {
    /// Epochs run.
    pub epochs: usize,
    /// Batch size.
    pub batch: usize,
    /// Adam learning rate (of the first epoch).
    pub lr: f64,
    /// Learning rate of the last epoch (cosine schedule), if it decayed.
    #[serde(default)]
    pub lr_final: Option<f64>,
    /// Epochs of the linear ramp of the Lagrangian weights (0: none).
    #[serde(default)]
    pub beta_warmup: usize,
    /// Seed of the initialization and the shuffles.
    pub seed: u64,
    /// Cap on the training samples, if any.
    pub max_samples: Option<usize>,
    /// Records with a larger multiplier were left out, if set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_dual: Option<f64>,
    /// Training samples used.
    pub train_samples: usize,
    /// Validation samples (held out of the training split).
    pub val_samples: usize,
    /// The epoch whose weights were kept (lowest validation loss).
    pub best_epoch: usize,
    /// The early-stopping patience, if one was set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub patience: Option<usize>,
    /// The epoch after which training stopped for want of progress (`None`: it ran all
    /// of `epochs`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stopped: Option<usize>,
    /// The gradient clip's factor over the running mean norm, if one was set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clip_grad: Option<f64>,
    /// Batches whose gradient the clip scaled down.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clipped_batches: Option<usize>,
    /// Per-epoch losses.
    pub history: Vec<EpochRecord>,
    /// The epochs after which an interrupted run continued from its checkpoint
    /// (`train --resume`); empty for a run that was not interrupted.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub resumed_after: Vec<usize>,
    /// A network of several plans: the relaxed winner-takes-all share of the plans that
    /// lose ([`crate::losses::batch_loss_plans`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wta_relax: Option<f64>,
    /// A network of several plans: the instances (distinct theta) of the training and
    /// validation splits, which hold every distinct optimum of their theta.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub instances: Option<(usize, usize)>,
    /// Training throughput, samples per second (forward, loss, backward, update).
    pub samples_per_second: f64,
    /// Threads the loss computation used.
    pub threads: usize,
}

/// A dataset a model was trained on (empty where a model's JSON leaves it out: an ONNX
/// network trained elsewhere).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DatasetRef {
    /// Where it was.
    pub path: PathBuf,
    /// Hash of its settings, layout and split.
    pub fingerprint: String,
    /// Its sample count and seed.
    pub samples: u64,
    /// Its seed.
    pub seed: u64,
}

/// `NAME.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelFile {
    /// [`MODEL_FORMAT`].
    pub format: String,
    /// The model's name (`<problem>-<arch>-<loss>` by convention).
    pub name: String,
    /// The problem's name.
    pub problem: String,
    /// The problem's settings the data used.
    #[serde(default, skip_serializing_if = "ProblemSettings::is_empty")]
    pub problem_settings: ProblemSettings,
    /// Older models wrote the rover's clearance radius as its own field; [`ModelFile::read`]
    /// moves it into `problem_settings`.
    #[serde(default, rename = "r_dist", skip_serializing)]
    pub legacy_r_dist: Option<f64>,
    /// Network sizes.
    pub net: NetShape,
    /// The ONNX file of an [`Arch::Onnx`] network, relative to this JSON's directory
    /// (docs/onnx.md); absent for the built-in networks, whose weights are
    /// `NAME.safetensors`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub onnx: Option<PathBuf>,
    /// The training loss.
    pub loss: LossSettings,
    /// Multiplier clipping of the paper's ablation, if used.
    pub dual_clip: Option<f64>,
    /// Whether the network sees each instance in its canonical frame
    /// ([`toast_planner::frame`]); false in models written before frames existed.
    #[serde(default)]
    pub frame: bool,
    /// Whether one-sided multipliers are projected onto their dual-feasible sign (as in
    /// training); false in models written before.
    #[serde(default)]
    pub dual_feasible: bool,
    /// Scaling of inputs and outputs.
    pub normalization: Normalization,
    /// Network outputs to SPEC layout.
    pub output_map: OutputMap,
    /// The problem's layout.
    pub layout: LayoutInfo,
    /// The training data: the dataset whose test split evaluates the model.
    #[serde(default)]
    pub dataset: DatasetRef,
    /// Gauss-Newton repair steps the predictor takes after the rollout unless told
    /// otherwise ([`toast_planner::Nlp::repair`]; 0: the paper's plain rollout). A
    /// deployment setting chosen by measurement (`eval --solve --repair N`).
    #[serde(default)]
    pub repair: usize,
    /// Whether the predictor raises the multipliers of the constraints its point touches
    /// to a floor ([`toast_planner::Nlp::floor_active_duals`]) unless told otherwise. A
    /// deployment setting chosen by measurement (`eval --solve --floor-duals true`).
    #[serde(default)]
    pub floor_duals: bool,
    /// Further datasets whose training splits joined the training set (`--extra-data`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub extra_datasets: Vec<DatasetRef>,
    /// The training run.
    #[serde(default)]
    pub training: TrainingRecord,
    /// Version of the training code.
    #[serde(default)]
    pub code_version: String,
    /// How `toast-lab recipe` chose this model's settings, where it made the model: the
    /// data, every trial with its validation scores, the choice and why (absent in
    /// models trained by `toast-predictor train`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recipe: Option<serde_json::Value>,
}

/// A model file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// A file is missing or unreadable.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The description is not valid.
    #[error("{}: not a toast-rt model description: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The weights are missing a tensor, or have another shape.
    #[error("{}: {message}", path.display())]
    Weights {
        /// The weights file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// An ONNX network that tract cannot read or run, or whose input or output does not
    /// have the model's sizes.
    #[error("{}: not a usable ONNX network: {message}", path.display())]
    Onnx {
        /// The ONNX file.
        path: PathBuf,
        /// What is wrong (one line).
        message: String,
    },
}

/// `models/NAME` (or `NAME.json`, `NAME.safetensors`, `NAME.onnx`) to `models/NAME.json`
/// and `models/NAME.safetensors` (an ONNX network's file is the JSON's `onnx`:
/// [`ModelFile::onnx_path`]).
pub fn model_paths(stem: &Path) -> (PathBuf, PathBuf) {
    let s = stem.to_string_lossy();
    let s = [".json", ".safetensors", ".onnx"].iter().find_map(|x| s.strip_suffix(x)).unwrap_or(&s);
    (PathBuf::from(format!("{s}.json")), PathBuf::from(format!("{s}.safetensors")))
}

impl ModelFile {
    /// The ONNX file of an [`Arch::Onnx`] model whose JSON is `json`: its `onnx`, relative
    /// to the JSON's directory unless absolute.
    pub fn onnx_path(&self, json: &Path) -> Option<PathBuf> {
        let file = self.onnx.as_ref()?;
        Some(json.parent().map_or_else(|| file.clone(), |dir| dir.join(file)))
    }

    /// Whether `dataset` holds instances of this model's problem, with its settings, in
    /// its layout.
    pub fn fits(&self, dataset: &DatasetMeta) -> bool {
        dataset.settings.problem == self.problem
            && dataset.settings.problem_settings == self.problem_settings
            && dataset.layout == self.layout
    }

    /// Reads `NAME.json`.
    pub fn read(path: &Path) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Read { path: path.into(), source })?;
        let mut m: ModelFile =
            serde_json::from_str(&text).map_err(|e| ModelError::Parse { path: path.into(), message: e.to_string() })?;
        m.problem_settings = std::mem::take(&mut m.problem_settings)
            .with_legacy_r_dist(m.legacy_r_dist.take())
            .map_err(|e| ModelError::Parse { path: path.into(), message: e.to_string() })?;
        if m.format != MODEL_FORMAT {
            return Err(ModelError::Parse {
                path: path.into(),
                message: format!("format `{}`, expected `{MODEL_FORMAT}`", m.format),
            });
        }
        m.check().map_err(|message| ModelError::Parse { path: path.into(), message })?;
        Ok(m)
    }

    /// Whether the parts of the description agree with one another: every vector the
    /// predictor indexes has the length it is indexed with, the network's shape emits
    /// what the output map reads, and every scale is finite. What is checked here cannot
    /// panic later in `predict` or `serve`.
    pub fn check(&self) -> Result<(), String> {
        let (map, norm, l) = (&self.output_map, &self.normalization, &self.layout);
        // Sizes read from the file: their sums and products are checked, not trusted (a
        // sum that wrapped could even match the layout's in a release build). Once they
        // pass, `OutputMap::n_controls` and `n_outputs` cannot overflow.
        let overflow = || {
            format!(
                "output_map: steps {}, width {}, nu {}, n_g {}, n_w {} overflow",
                map.steps, map.width, map.nu, map.n_g, map.n_w
            )
        };
        let n_pred = (map.steps.checked_mul(map.nu))
            .and_then(|u| u.checked_add(map.n_g)?.checked_add(map.n_w))
            .ok_or_else(overflow)?;
        let n_outputs = map.steps.checked_mul(map.width).ok_or_else(overflow)?;
        let lengths = [
            ("normalization.theta_min", norm.theta_min.len(), l.n_theta),
            ("normalization.theta_scale", norm.theta_scale.len(), l.n_theta),
            ("normalization.pred_min", norm.pred_min.len(), n_pred),
            ("normalization.pred_scale", norm.pred_scale.len(), n_pred),
            ("normalization.pred_mean", norm.pred_mean.len(), n_pred),
            ("normalization.w_scale", norm.w_scale.len(), l.n_w),
            ("output_map.slot", map.slot.len(), n_pred),
            ("output_map.n_g", map.n_g, l.n_g),
            ("output_map.n_w", map.n_w, l.n_w),
            ("net.inputs", self.net.inputs, l.n_theta),
            ("net.steps", self.net.steps, map.steps),
            ("net.width", self.net.width, map.width),
        ];
        if self.repair > toast_planner::MAX_REPAIR_STEPS {
            return Err(format!("repair is {}, more than {} steps", self.repair, toast_planner::MAX_REPAIR_STEPS));
        }
        for (what, got, expected) in lengths {
            if got != expected {
                return Err(format!("{what} is {got}, the layout needs {expected}"));
            }
        }
        if let Some(k) = map.slot.iter().position(|&s| s >= n_outputs) {
            return Err(format!("output_map.slot[{k}] = {} is past the {n_outputs} network outputs", map.slot[k]));
        }
        let n = &self.net;
        if !(1..=MAX_PLANS).contains(&n.plans) || (n.arch == Arch::Lstm && n.plans != 1) {
            return Err(format!("net: {} plans is not a network's (1..={MAX_PLANS}; an lstm has 1)", n.plans));
        }
        if n_outputs.checked_mul(n.plans).is_none() {
            return Err(format!("net: {} plans of {n_outputs} outputs overflow", n.plans));
        }
        match (n.arch, &self.onnx) {
            (Arch::Onnx, None) => return Err("net.arch is onnx but the model names no `onnx` file".into()),
            (Arch::Onnx, Some(_)) => {}
            (arch, Some(_)) => return Err(format!("an `onnx` file is given but net.arch is {arch}, not onnx")),
            (_, None) => {}
        }
        if n.arch != Arch::Onnx
            && (!(1..=MAX_HIDDEN).contains(&n.hidden)
                || !(1..=MAX_LAYERS).contains(&n.layers)
                || (n.arch == Arch::Transformer && (n.heads == 0 || !n.hidden.is_multiple_of(n.heads))))
        {
            return Err(format!(
                "net: hidden {}, layers {}, heads {} is not a network (hidden 1..={MAX_HIDDEN}, layers 1..={MAX_LAYERS})",
                n.hidden, n.layers, n.heads
            ));
        }
        let vectors = [
            ("normalization.theta_min", &norm.theta_min),
            ("normalization.theta_scale", &norm.theta_scale),
            ("normalization.pred_min", &norm.pred_min),
            ("normalization.pred_scale", &norm.pred_scale),
            ("normalization.pred_mean", &norm.pred_mean),
            ("normalization.w_scale", &norm.w_scale),
        ];
        for (what, v) in vectors {
            if let Some(k) = v.iter().position(|x| !x.is_finite()) {
                return Err(format!("{what}[{k}] is {}", v[k]));
            }
        }
        if let Some(k) = norm.theta_scale.iter().position(|&x| x == 0.0) {
            return Err(format!("normalization.theta_scale[{k}] is 0"));
        }
        Ok(())
    }
}

/// A stable fingerprint of a dataset's settings, layout and split (FNV-1a, 64 bits).
pub fn fingerprint(meta: &DatasetMeta) -> String {
    let text = serde_json::to_string(&(&meta.settings, &meta.layout, &meta.split, meta.shard_count, &meta.shards))
        .unwrap_or_default();
    let mut h: u64 = 0xcbf29ce484222325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}
