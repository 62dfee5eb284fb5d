//! The transformer encoder as ONNX: the embedded theta plus the sinusoidal positional
//! encoding as one token per step, post-norm layers of multi-head attention (MatMul,
//! Softmax) and a Relu feedforward with LayerNormalization, the head on every token
//! (as [`crate::net`]'s `transformer.*`).

use super::graph::{Attr, Graph, INPUT, OUTPUT};
use crate::infer::Weights;
use crate::model_file::ModelError;
use crate::net::{NetShape, positional_encoding};

/// LayerNormalization of `x` by the layer `name`'s alpha and beta (eps 1e-5, last axis).
fn norm(g: &mut Graph, w: &Weights, name: &str, x: &str, d: usize) -> Result<String, ModelError> {
    let alpha = g.floats(&format!("{name}.alpha"), &[d], w.tensor(&format!("{name}.alpha"), &[d])?);
    let beta = g.floats(&format!("{name}.beta"), &[d], w.tensor(&format!("{name}.beta"), &[d])?);
    Ok(g.node("LayerNormalization", &[x, &alpha, &beta], vec![Attr::Int("axis", -1), Attr::Float("epsilon", 1e-5)]))
}

/// Writes the network of `shape` into `g`, from [`INPUT`] to [`OUTPUT`].
pub fn write(g: &mut Graph, s: &NetShape, w: &Weights) -> Result<(), ModelError> {
    let (d, t, nh) = (s.hidden, s.steps, s.heads);
    let dh = d / nh;
    let embedded = g.gemm(w, "transformer.embed", INPUT, s.inputs, d)?;
    let axis1 = g.ints("axes", &[1]);
    let token = g.node("Unsqueeze", &[&embedded, &axis1], vec![]); // [B, 1, d]
    let position = g.floats("transformer.position", &[t, d], positional_encoding(t, d));
    let mut x = g.node("Add", &[&token, &position], vec![]); // [B, T, d]
    let heads = g.ints("shape", &[0, t as i64, nh as i64, dh as i64]);
    let merged = g.ints("shape", &[0, t as i64, d as i64]);
    let scale = g.floats("transformer.scale", &[], vec![1.0 / (dh as f32).sqrt()]);
    for k in 0..s.layers {
        let n = |p: &str| format!("transformer.l{k}.{p}");
        let split = |g: &mut Graph, p: &str, perm: Vec<i64>| -> Result<String, ModelError> {
            let y = g.linear(w, &n(p), &x, d, d)?;
            let y = g.node("Reshape", &[&y, &heads], vec![]); // [B, T, h, dh]
            Ok(g.node("Transpose", &[&y], vec![Attr::Ints("perm", perm)]))
        };
        let q = split(g, "q", vec![0, 2, 1, 3])?; // [B, h, T, dh]
        let kt = split(g, "k", vec![0, 2, 3, 1])?; // [B, h, dh, T]
        let v = split(g, "v", vec![0, 2, 1, 3])?;
        let scores = g.node("MatMul", &[&q, &kt], vec![]);
        let scores = g.node("Mul", &[&scores, &scale], vec![]);
        let weights = g.node("Softmax", &[&scores], vec![Attr::Int("axis", -1)]);
        let attn = g.node("MatMul", &[&weights, &v], vec![]); // [B, h, T, dh]
        let attn = g.node("Transpose", &[&attn], vec![Attr::Ints("perm", vec![0, 2, 1, 3])]);
        let attn = g.node("Reshape", &[&attn, &merged], vec![]); // [B, T, d]
        let o = g.linear(w, &n("o"), &attn, d, d)?;
        let sum = g.node("Add", &[&x, &o], vec![]);
        x = norm(g, w, &n("norm1"), &sum, d)?;
        let f1 = g.linear(w, &n("ff1"), &x, d, 4 * d)?;
        let f1 = g.node("Relu", &[&f1], vec![]);
        let f2 = g.linear(w, &n("ff2"), &f1, 4 * d, d)?;
        let sum = g.node("Add", &[&x, &f2], vec![]);
        x = norm(g, w, &n("norm2"), &sum, d)?;
    }
    let k = s.plans;
    let head = g.linear(w, "transformer.head", &x, d, k * s.width)?; // [B, T, plans * width]
    // Plan-major, as the engines give it: [B, T, K, W] -> [B, K, T, W] -> [B, K * T * W].
    let split = g.ints("shape", &[0, t as i64, k as i64, s.width as i64]);
    let head = g.node("Reshape", &[&head, &split], vec![]);
    let head = g.node("Transpose", &[&head], vec![Attr::Ints("perm", vec![0, 2, 1, 3])]);
    let flat = g.ints("shape", &[0, (k * t * s.width) as i64]);
    g.node_into("Reshape", &[&head, &flat], vec![], OUTPUT);
    Ok(())
}
