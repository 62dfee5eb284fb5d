//! The feedforward network as ONNX: `layers` Gemm + Relu, then the Gemm of the head
//! (as [`crate::net`]'s `ff.l{k}` and `ff.head`).

use super::graph::{Graph, INPUT, OUTPUT};
use crate::infer::Weights;
use crate::model_file::ModelError;
use crate::net::NetShape;

/// Writes the network of `shape` into `g`, from [`INPUT`] to [`OUTPUT`].
pub fn write(g: &mut Graph, s: &NetShape, w: &Weights) -> Result<(), ModelError> {
    let mut x = INPUT.to_string();
    let mut inputs = s.inputs;
    for k in 0..s.layers {
        let y = g.gemm(w, &format!("ff.l{k}"), &x, inputs, s.hidden)?;
        x = g.node("Relu", &[&y], vec![]);
        inputs = s.hidden;
    }
    let head = g.gemm(w, "ff.head", &x, inputs, s.outputs())?;
    g.node_into("Identity", &[&head], vec![], OUTPUT);
    Ok(())
}
