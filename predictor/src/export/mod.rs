//! ONNX out: a built-in model's network, from its safetensors weights, as an ONNX graph
//! (opset [`graph::OPSET`]), and the model JSON beside it that serves it as an
//! [`Arch::Onnx`] model (docs/onnx.md).
//!
//! The graph takes `theta` `[batch, inputs]` (normalized theta, f32) and gives `outputs`
//! `[batch, plans * steps * width]`, plan-major, each plan step-major: exactly the
//! built-in engines' contract, so
//! that the exported model predicts what the original does.

mod ff;
pub mod graph;
mod lstm;
mod transformer;

use crate::infer::Weights;
use crate::model_file::{ModelError, ModelFile, model_paths};
use crate::net::Arch;
use prost::Message;
use std::path::{Path, PathBuf};
use tract_onnx::pb::ModelProto;

/// An export that cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The model cannot be read.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The model is an ONNX network already.
    #[error("{}: is an ONNX network already (its file: {})", json.display(), onnx.display())]
    AlreadyOnnx {
        /// The model's JSON.
        json: PathBuf,
        /// Its ONNX file.
        onnx: PathBuf,
    },
    /// The JSON beside the ONNX file would replace the model's own.
    #[error("{}: the exported model's JSON would replace the model's own; give --onnx another name", json.display())]
    Overwrite {
        /// The JSON.
        json: PathBuf,
    },
    /// The description cannot be written.
    #[error(transparent)]
    Description(#[from] toast_planner::files::FileError),
    /// The ONNX file cannot be written.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// The ONNX graph of the model `model` whose weights are `weights`.
pub fn graph(model: &ModelFile, weights: &Weights) -> Result<ModelProto, ModelError> {
    let s = &model.net;
    let mut g = graph::Graph::default();
    match s.arch {
        Arch::Ff => ff::write(&mut g, s, weights)?,
        Arch::Lstm => lstm::write(&mut g, s, weights)?,
        Arch::Transformer => transformer::write(&mut g, s, weights)?,
        Arch::Onnx => return Err(weights.refuse("an onnx model has no safetensors weights to export")),
    }
    Ok(g.finish(&model.name, s.inputs, s.outputs()))
}

/// The description of the exported network `onnx`: the model's own, but for its
/// network, now [`Arch::Onnx`] in the file `onnx` (named relative to the JSON, which
/// lies beside it).
pub fn description(model: &ModelFile, onnx: &Path) -> ModelFile {
    let mut m = model.clone();
    m.name = onnx.file_stem().map_or_else(|| model.name.clone(), |s| s.to_string_lossy().into_owned());
    m.net.arch = Arch::Onnx;
    (m.net.hidden, m.net.layers, m.net.heads) = (0, 0, 0);
    m.onnx = onnx.file_name().map(PathBuf::from);
    m
}

/// Exports the model `stem` (`stem.json`, `stem.safetensors`) to `onnx` and writes its
/// description beside it (`onnx` with the extension `json`); returns that JSON's path.
pub fn export(stem: &Path, onnx: &Path) -> Result<PathBuf, ExportError> {
    let (json, weights) = model_paths(stem);
    let model = ModelFile::read(&json)?;
    if let Some(file) = model.onnx_path(&json) {
        return Err(ExportError::AlreadyOnnx { json, onnx: file });
    }
    let out_json = onnx.with_extension("json");
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    };
    if same(&out_json, &json) {
        return Err(ExportError::Overwrite { json: out_json });
    }
    let proto = graph(&model, &Weights::read(&weights)?)?;
    std::fs::write(onnx, proto.encode_to_vec()).map_err(|source| ExportError::Write { path: onnx.into(), source })?;
    toast_planner::files::write_json(&out_json, &description(&model, onnx))?;
    Ok(out_json)
}
