//! The LSTM as ONNX: theta repeated at every step (a product by ones), one ONNX `LSTM` per layer,
//! the head applied to every step's hidden state.
//!
//! ONNX orders the gates i, o, f, c; the project's weights (PyTorch's order) are i, f,
//! g, o, with one bias: the rows are reordered, and the recurrent bias `Rb` is zero.

use super::graph::{Attr, Graph, INPUT, OUTPUT};
use crate::infer::Weights;
use crate::model_file::ModelError;
use crate::net::NetShape;

/// For each ONNX gate block (i, o, f, c), the project's block (i, f, g, o).
const GATES: [usize; 4] = [0, 3, 1, 2];

/// The `[4H, cols]` row-major `rows` with their gate blocks in ONNX's order.
fn onnx_order(rows: &[f32], h: usize, cols: usize) -> Vec<f32> {
    GATES.iter().flat_map(|&b| &rows[b * h * cols..(b + 1) * h * cols]).copied().collect()
}

/// Writes the network of `shape` into `g`, from [`INPUT`] to [`OUTPUT`].
pub fn write(g: &mut Graph, s: &NetShape, w: &Weights) -> Result<(), ModelError> {
    let (h, t) = (s.hidden, s.steps);
    // [B, n] -> [B, 1, n] -> ones [T, 1] x -> [B, T, n] -> [T, B, n]: theta at every
    // step (a product, not Expand or Tile, whose broadcast tract 0.23.10 mis-optimizes
    // into the LSTM's input projection).
    let axis1 = g.ints("axes", &[1]);
    let once = g.node("Unsqueeze", &[INPUT, &axis1], vec![]);
    let ones = g.floats("lstm.steps", &[t, 1], vec![1.0; t]);
    let repeated = g.node("MatMul", &[&ones, &once], vec![]);
    let mut x = g.node("Transpose", &[&repeated], vec![Attr::Ints("perm", vec![1, 0, 2])]);
    for k in 0..s.layers {
        let inputs = if k == 0 { s.inputs } else { h };
        let name = |p: &str| format!("lstm.l{k}.{p}");
        let w_ih = onnx_order(&w.tensor(&name("w_ih"), &[4 * h, inputs])?, h, inputs);
        let w_hh = onnx_order(&w.tensor(&name("w_hh"), &[4 * h, h])?, h, h);
        let mut bias = onnx_order(&w.tensor(&name("bias"), &[4 * h])?, h, 1);
        bias.resize(8 * h, 0.0);
        let w_ih = g.floats(&name("W"), &[1, 4 * h, inputs], w_ih);
        let w_hh = g.floats(&name("R"), &[1, 4 * h, h], w_hh);
        let bias = g.floats(&name("B"), &[1, 8 * h], bias);
        let y = g.node("LSTM", &[&x, &w_ih, &w_hh, &bias], vec![Attr::Int("hidden_size", h as i64)]);
        // Y is [T, directions = 1, B, H].
        let axis1 = g.ints("axes", &[1]);
        x = g.node("Squeeze", &[&y, &axis1], vec![]);
    }
    let batch_major = g.node("Transpose", &[&x], vec![Attr::Ints("perm", vec![1, 0, 2])]);
    let head = g.linear(w, "lstm.head", &batch_major, h, s.width)?;
    let flat = g.ints("shape", &[0, (t * s.width) as i64]);
    g.node_into("Reshape", &[&head, &flat], vec![], OUTPUT);
    Ok(())
}
