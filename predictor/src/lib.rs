//! # toast-predictor: networks, losses, training and real-time inference
//!
//! The learned half of TOAST. Offline, it trains networks (LSTM, feedforward,
//! transformer) that map a problem's parameters `theta` to controls and dual multipliers,
//! with the five losses of `SPEC.md` section 6; the states come from rolling the
//! predicted controls out through the planner's dynamics. Online, its `serve` process
//! answers each problem with a primal-dual warm start for the solver.
//!
//! Not built yet: this crate marks the folder's role until the learning issue lands.
#![forbid(unsafe_code)]
