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
//! * [`eval`]: test-split metrics, solves, the paper's tables and figures.
//! * [`relabel`]: better dataset labels from a model's warm starts.
// Denied, not forbidden: `net::gemm` allows it for its one call into the `gemm` crate.
#![deny(unsafe_code)]

pub mod eval;
pub mod infer;
pub mod losses;
pub mod model_file;
pub mod net;
pub mod normalize;
pub mod outputs;
pub mod relabel;
pub mod train;
