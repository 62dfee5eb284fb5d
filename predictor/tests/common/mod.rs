//! What the predictor's integration tests share: a small synthetic dataset (rolled-out
//! random controls stored as if solved: the commands only need the format).

use std::path::Path;
use std::process::{Command, Output};
use toast_planner::Ocp;
use toast_planner::dataset::write_synthetic;

/// Runs `toast-predictor` with `args`.
pub fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_toast-predictor")).args(args).output().expect("toast-predictor runs")
}

/// Asserts a successful exit, showing stderr otherwise.
pub fn ok(out: &Output) {
    assert!(out.status.success(), "exit {:?}: {}", out.status.code(), String::from_utf8_lossy(&out.stderr));
}

/// Writes a dataset of `samples` synthetic records of `problem` into `dir`.
#[allow(dead_code)] // not every test binary uses every helper
pub fn synthetic_dataset<P: Ocp>(problem: P, dir: &Path, samples: u64) {
    write_synthetic(problem, dir, samples, |_| 0.0).unwrap();
}
