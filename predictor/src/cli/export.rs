//! `toast-predictor export`.

use super::{Failure, Outcome};
use std::path::PathBuf;

/// Write a built-in model's network (ff, lstm or transformer) as an ONNX graph (opset
/// 17), and beside it (FILE with the extension .json) the model JSON that serves it as
/// an onnx model: `toast-predictor serve --model FILE-without-extension` predicts what
/// MODEL does. The graph maps `theta` [batch, inputs] (normalized theta) to `outputs`
/// [batch, plans * steps * width], plan-major (docs/onnx.md).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model stem: reads MODEL.json and MODEL.safetensors.
    #[arg(long)]
    model: PathBuf,
    /// The ONNX file to write (its JSON goes beside it).
    #[arg(long, value_name = "FILE")]
    onnx: PathBuf,
}

/// Runs the command.
pub fn run(args: Args) -> Outcome {
    let json = crate::export::export(&args.model, &args.onnx).map_err(Failure::input)?;
    toast_shared::outln!("wrote {} and {}", args.onnx.display(), json.display())
}
