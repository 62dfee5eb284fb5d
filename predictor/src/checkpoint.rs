//! The checkpoint of a training run (`toast-predictor train --resume`): `STEM.ckpt/`
//! beside the model's stem, written after every epoch, from which a killed or preempted
//! run continues where it stopped and ends with the model an uninterrupted run gives.
//!
//! It holds `state.json` (the run's settings, the epochs done, the loss history, the
//! best epoch, the batch order, the optimizer's step count and the gradient clip's
//! running mean) and `epoch-<k>.safetensors` (the weights, Adam's two moments and the
//! best epoch's weights). Each file is written to a temporary name, synced and renamed,
//! the tensors first: `state.json` always names a complete tensor file. Nothing else of
//! the run is random: the initialization is drawn before the first epoch and each
//! epoch's shuffle is seeded by the seed and the epoch.

use crate::model_file::EpochRecord;
use candle_core::Tensor;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Format tag of `state.json`.
pub const CHECKPOINT_FORMAT: &str = "toast-rt training checkpoint 1";

/// `STEM` (as `--out` names it, with or without `.json`) to `STEM.ckpt`.
pub fn checkpoint_dir(stem: &Path) -> PathBuf {
    let (json, _) = crate::model_file::model_paths(stem);
    json.with_extension("ckpt")
}

/// `state.json`: where the run stands after `epoch` epochs.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointState {
    /// [`CHECKPOINT_FORMAT`].
    pub format: String,
    /// What decides the run's arithmetic ([`TrainOptions`](crate::train::TrainOptions)
    /// but the threads, and the datasets): a checkpoint continues only a run of the same.
    pub settings: serde_json::Value,
    /// Epochs done.
    pub epoch: usize,
    /// The file of the tensors after that epoch.
    pub tensors: String,
    /// Losses of the epochs done.
    pub history: Vec<EpochRecord>,
    /// The epoch of the lowest validation loss so far.
    pub best_epoch: usize,
    /// Its validation loss (null: not a number).
    #[serde(with = "crate::model_file::number_or_null")]
    pub best_val_loss: f64,
    /// The order of the training samples after the last epoch's shuffle (each epoch
    /// shuffles the previous epoch's order).
    pub order: Vec<usize>,
    /// Adam's steps so far.
    pub adam_steps: usize,
    /// The gradient clip's running mean norm and the batches it clipped (absent: no clip).
    pub clip: Option<(Option<f64>, usize)>,
    /// The epoch after which early stopping ended the run, if it did.
    pub stopped: Option<usize>,
    /// The epochs after which an interrupted run continued.
    pub resumed_after: Vec<usize>,
    /// Samples trained on so far, over every run (for the throughput).
    pub seen: usize,
    /// Seconds of training so far, over every run.
    pub seconds: f64,
    /// Threads of the run that wrote it.
    pub threads: usize,
}

/// Why a checkpoint cannot be continued.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// A file is unreadable, damaged, or does not fit the network.
    #[error("{}: {message}", dir.display())]
    Damaged {
        /// The checkpoint.
        dir: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The checkpoint is of a run with other settings.
    #[error(
        "{} was written by a run with other settings ({key}: {theirs} there, {ours} here): rerun with its settings, or delete it to start afresh",
        dir.display()
    )]
    Settings {
        /// The checkpoint.
        dir: PathBuf,
        /// The first setting that differs.
        key: String,
        /// Its value in the checkpoint.
        theirs: String,
        /// Its value in this run.
        ours: String,
    },
    /// A file could not be written.
    #[error("{}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// A checkpoint read back: its state and its tensors by name.
pub struct Checkpoint {
    /// `state.json`.
    pub state: CheckpointState,
    /// `param.NAME`, `best.NAME`, `adam.m.NAME`, `adam.v.NAME`.
    pub tensors: HashMap<String, Tensor>,
}

fn damaged(dir: &Path, message: impl Into<String>) -> CheckpointError {
    CheckpointError::Damaged { dir: dir.into(), message: message.into() }
}

/// The epochs a checkpoint in `dir` has done, if it has a readable state (for the
/// command line's first message; [`Checkpoint::read`] reports what is wrong with one).
pub fn epochs_done(dir: &Path) -> Option<usize> {
    let text = std::fs::read_to_string(dir.join("state.json")).ok()?;
    serde_json::from_str::<CheckpointState>(&text).ok().map(|s| s.epoch)
}

impl Checkpoint {
    /// Reads the checkpoint in `dir`: `None` when there is none (no `state.json`).
    pub fn read(dir: &Path) -> Result<Option<Self>, CheckpointError> {
        let path = dir.join("state.json");
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(damaged(dir, format!("state.json: {e}"))),
        };
        let state: CheckpointState =
            serde_json::from_str(&text).map_err(|e| damaged(dir, format!("state.json: {e}")))?;
        if state.format != CHECKPOINT_FORMAT {
            return Err(damaged(dir, format!("format `{}`, expected `{CHECKPOINT_FORMAT}`", state.format)));
        }
        if state.epoch == 0 || state.history.len() != state.epoch || !(1..=state.epoch).contains(&state.best_epoch) {
            return Err(damaged(dir, "state.json: its epochs, history and best epoch disagree"));
        }
        if state.tensors.contains('/') || state.tensors.contains('\\') || state.tensors.starts_with('.') {
            return Err(damaged(dir, format!("state.json names the tensor file `{}`", state.tensors)));
        }
        let file = dir.join(&state.tensors);
        let tensors = candle_core::safetensors::load(&file, &candle_core::Device::Cpu)
            .map_err(|e| damaged(dir, format!("{}: {e}", state.tensors)))?;
        Ok(Some(Self { state, tensors }))
    }

    /// Refuses a checkpoint of a run whose settings differ from `ours`, naming the first
    /// that does.
    pub fn check_settings(&self, dir: &Path, ours: &serde_json::Value) -> Result<(), CheckpointError> {
        let theirs = &self.state.settings;
        if theirs == ours {
            return Ok(());
        }
        let show = |v: Option<&serde_json::Value>| v.map_or_else(|| "absent".to_string(), |v| v.to_string());
        let (key, t, o) = match (theirs.as_object(), ours.as_object()) {
            (Some(t), Some(o)) => {
                let key = o.keys().chain(t.keys()).find(|k| t.get(*k) != o.get(*k)).cloned().unwrap_or_default();
                (key.clone(), show(t.get(&key)), show(o.get(&key)))
            }
            _ => ("settings".to_string(), show(Some(theirs)), show(Some(ours))),
        };
        Err(CheckpointError::Settings { dir: dir.into(), key, theirs: t, ours: o })
    }

    /// Removes the tensor `NAME` of the kind `prefix` (`param`, `best`, `adam.m`,
    /// `adam.v`), which must have the shape of `like`.
    pub fn take(&mut self, dir: &Path, prefix: &str, name: &str, like: &Tensor) -> Result<Tensor, CheckpointError> {
        let key = format!("{prefix}.{name}");
        let t = self.tensors.remove(&key).ok_or_else(|| damaged(dir, format!("{} lacks {key}", self.state.tensors)))?;
        if t.dims() != like.dims() || t.dtype() != like.dtype() {
            return Err(damaged(
                dir,
                format!("{key} is {:?} {:?}, the network's {:?} {:?}", t.dtype(), t.dims(), like.dtype(), like.dims()),
            ));
        }
        Ok(t)
    }
}

/// Writes `bytes` to `path` through a synced temporary file and a rename.
fn write_atomic(path: &Path, write: impl FnOnce(&Path) -> std::io::Result<()>) -> Result<(), CheckpointError> {
    let err = |source| CheckpointError::Write { path: path.into(), source };
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    write(&tmp).map_err(err)?;
    std::fs::File::open(&tmp).and_then(|f| f.sync_all()).map_err(err)?;
    std::fs::rename(&tmp, path).map_err(err)
}

/// Writes the checkpoint of `state.epoch` into `dir`: its tensors, then `state.json`,
/// then removes the tensor files of earlier epochs.
pub fn write(dir: &Path, state: &CheckpointState, tensors: &HashMap<String, Tensor>) -> Result<(), CheckpointError> {
    std::fs::create_dir_all(dir).map_err(|source| CheckpointError::Write { path: dir.into(), source })?;
    write_atomic(&dir.join(&state.tensors), |tmp| {
        candle_core::safetensors::save(tensors, tmp).map_err(std::io::Error::other)
    })?;
    let mut text = serde_json::to_string(state)
        .map_err(|e| CheckpointError::Write { path: dir.join("state.json"), source: std::io::Error::other(e) })?;
    text.push('\n');
    write_atomic(&dir.join("state.json"), |tmp| std::fs::File::create(tmp)?.write_all(text.as_bytes()))?;
    // What no state names any more: earlier epochs' tensors and unfinished writes.
    if let Ok(entries) = std::fs::read_dir(dir) {
        for entry in entries.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            let stale = (name.starts_with("epoch-") && name != state.tensors) || name.ends_with(".tmp");
            if stale {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
    Ok(())
}

/// The tensor file name of epoch `epoch`.
pub fn tensor_file(epoch: usize) -> String {
    format!("epoch-{epoch:05}.safetensors")
}
