//! # toast-predictor: networks, losses, training and real-time inference
//!
//! The learned half of TOAST: a network maps the normalized parameters `theta` of a
//! problem to its controls and dual multipliers; the states come from rolling the
//! controls out through the planner's dynamics; the losses of `SPEC.md` section 6 know
//! the problem's Lagrangian.
//!
//! * [`outputs`]: the fixed map between network outputs and the SPEC layout.
//! * [`normalize`]: min-max scaling fit on the training split.
//! * [`losses`]: the five losses with exact gradients, from the planner.
//! * [`net`] and `train`: the networks in candle and their training (the LSTM through
//!   one fused forward/BPTT operation per layer), with the `train` feature (default):
//!   the pipeline's build leaves candle out; `checkpoint`: the per-epoch checkpoint
//!   an interrupted training continues from (`train --resume`).
//! * [`infer`]: real-time inference, rollout and warm-start conditioning; a network of
//!   one's own from an ONNX file (tract) behind the same engine.
//! * [`export`]: a built-in model's network as ONNX (`toast-predictor export`).
//! * [`serving`]: the predictor process's policy ([`serving::WarmStarter`]): which warm
//!   start answers each problem.
//!
//! Depends on the planner and the wire only: evaluation against IPOPT, relabeling and
//! the paper's figures are the offline lab's (`toast-lab`).
//! * [`cli`]: the `toast-predictor` command line (`train`, `predict`, `serve`, `export`) for any
//!   registry of problems: `cli::main::<R>()`.
// Denied, not forbidden: `candle_threads` allows it for its one `std::env::set_var`.
#![deny(unsafe_code)]
// What a command prints goes through `toast_shared::out!` / `outln!` (an output the system
// refuses is exit 2, not `println!`'s panic).
#![cfg_attr(not(test), deny(clippy::print_stdout))]

#[cfg(feature = "train")]
pub mod adam;
#[cfg(feature = "train")]
mod candle_threads;
#[cfg(feature = "train")]
pub mod checkpoint;
pub mod cli;
pub mod export;
#[cfg(feature = "train")]
pub mod grad_clip;
pub mod infer;
pub mod losses;
pub mod model_file;
pub mod net;
pub mod normalize;
pub mod outputs;
pub mod serving;
#[cfg(feature = "train")]
pub mod train;

/// Candle on one thread per caller, as `toast-predictor train` runs it: for a process
/// that trains in-process (`toast-lab recipe`), called while it has one thread.
#[cfg(feature = "train")]
pub use candle_threads::single_threaded_candle;
