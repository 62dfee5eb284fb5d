//! A network of one's own from an ONNX file, run by tract (pure Rust, no runtime
//! download): the engine behind [`crate::net::Arch::Onnx`] models (docs/onnx.md).
//!
//! The contract is the built-in engines': one input, f32 `[batch, inputs]` (batch 1 or
//! symbolic) of normalized theta; one output, f32, `plans * steps * width` numbers per
//! instance, plan-major, each plan step-major (`plans` is 1 unless the model says more). The graph is typed with batch 1, optimized and planned once at load, and
//! run once on zeros there, so that whatever does not fit (an operator or opset tract
//! lacks, a shape, a type) is refused at load in one line. tract allocates its tensors
//! per run (the built-in engines allocate nothing after load).

use crate::model_file::ModelError;
use crate::net::NetShape;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use tract_onnx::prelude::*;

/// A planned ONNX network.
///
/// Each forward pass runs in a fresh state: a state kept between runs keeps the
/// recurrent ops' hidden states too (tract's streaming semantics), which would carry
/// an LSTM's last sequence into the next prediction.
pub struct OnnxNet {
    plan: Arc<TypedRunnableModel>,
    inputs: usize,
}

/// The most of a tract error a message keeps (its contexts can dump whole graphs).
const MESSAGE_CHARS: usize = 400;

/// An error of tract's (a chain of contexts) as one line of at most [`MESSAGE_CHARS`].
fn one_line(e: &TractError) -> String {
    let line = e.chain().map(|c| c.to_string().replace('\n', " ")).collect::<Vec<_>>().join(": ");
    match line.char_indices().nth(MESSAGE_CHARS) {
        Some((cut, _)) => format!("{} ...", &line[..cut]),
        None => line,
    }
}

impl OnnxNet {
    /// Reads, types (input `[1, inputs]` f32), optimizes and plans `path`, then checks
    /// that one run on zeros gives `plans * steps * width` f32 numbers.
    pub fn load(path: &Path, shape: &NetShape) -> Result<Self, ModelError> {
        let bad = |message: String| ModelError::Onnx { path: path.into(), message };
        if !path.is_file() {
            return Err(ModelError::Read {
                path: path.into(),
                source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
            });
        }
        let planned = catch_unwind(AssertUnwindSafe(|| plan(path, shape)))
            .map_err(|_| bad("tract failed on it (a panic inside tract)".into()))?
            .map_err(bad)?;
        let net = Self { plan: planned, inputs: shape.inputs };
        let mut out = vec![0.0; shape.outputs()];
        net.run(&vec![0.0; shape.inputs], &mut out).map_err(bad)?;
        Ok(net)
    }

    /// Normalized theta to the network's outputs; NaN outputs if tract fails (it does
    /// not after the trial run of [`load`](Self::load), but if it did the serving
    /// answers a non-finite prediction with the cold start).
    pub fn forward(&mut self, x: &[f32], out: &mut [f32]) {
        let ran = catch_unwind(AssertUnwindSafe(|| self.run(x, out)));
        if !matches!(ran, Ok(Ok(()))) {
            out.fill(f32::NAN);
        }
    }

    fn run(&self, x: &[f32], out: &mut [f32]) -> Result<(), String> {
        if x.len() != self.inputs {
            return Err(format!("{} inputs given, the network takes {}", x.len(), self.inputs));
        }
        let input = Tensor::from_shape(&[1, x.len()], x).map_err(|e| one_line(&e))?;
        let outputs = self.plan.run(tvec!(input.into_tvalue())).map_err(|e| one_line(&e))?;
        let [y] = outputs.as_slice() else {
            return Err(format!("it has {} outputs, expected one", outputs.len()));
        };
        let wrong_type = |_| format!("its output is {:?}, expected f32", y.datum_type());
        let view = y.try_as_plain_ram().map_err(|e| one_line(&e))?;
        let y = view.as_slice::<f32>().map_err(wrong_type)?;
        if y.len() != out.len() {
            return Err(format!(
                "its output has {} numbers (shape {:?}), the model's plans x steps x width is {}",
                y.len(),
                outputs[0].shape(),
                out.len()
            ));
        }
        out.copy_from_slice(y);
        Ok(())
    }
}

/// tract's load, typed with batch 1, optimized and planned: one line on failure.
fn plan(path: &Path, shape: &NetShape) -> Result<Arc<TypedRunnableModel>, String> {
    let onnx = tract_onnx::onnx();
    let model = onnx.model_for_path(path).map_err(|e| one_line(&e))?;
    if model.inputs.len() != 1 || model.outputs.len() != 1 {
        return Err(format!(
            "it has {} inputs and {} outputs, expected one of each",
            model.inputs.len(),
            model.outputs.len()
        ));
    }
    let fact = f32::fact([1, shape.inputs]);
    let typed = model
        .with_input_fact(0, fact.into())
        .and_then(|m| m.into_optimized())
        .map_err(|e| format!("with input f32 [1, {}] (normalized theta): {}", shape.inputs, one_line(&e)))?;
    typed.into_runnable().map_err(|e| one_line(&e))
}
