//! # toast-simulator: the plant and the receding-horizon loop
//!
//! Owns the true state of a scenario (rover drive, powered descent), sends each new
//! problem to the predictor and solver processes, applies the first control of every
//! returned trajectory through the planner's dynamics, and records every stage in
//! latency histograms.
//!
//! Not built yet: this crate marks the folder's role until the pipeline issue lands.
#![forbid(unsafe_code)]
