//! What the lab's integration tests share: the binaries, and a small synthetic dataset
//! (rolled-out random controls stored as if solved: the commands only need the format).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use toast_planner::Ocp;
use toast_planner::dataset::write_synthetic;

/// Runs `toast-lab` with `args`.
pub fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_toast-lab")).args(args).output().expect("toast-lab runs")
}

/// The binary `name` of another crate of the workspace, built next to this test by
/// `cargo test --workspace`.
fn sibling(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable");
    let dir = exe.parent().and_then(Path::parent).expect("target/<profile>");
    let path = dir.join(name);
    assert!(path.exists(), "{} is not built: run `cargo test --workspace`", path.display());
    path
}

/// Runs `toast-predictor` (training the models the lab evaluates) with `args`.
#[allow(dead_code)]
pub fn predictor(args: &[&str]) -> Output {
    Command::new(sibling("toast-predictor")).args(args).output().expect("toast-predictor runs")
}

/// Runs `toast-solver` (merging the shards the lab relabels) with `args`.
#[allow(dead_code)]
pub fn solver(args: &[&str]) -> Output {
    Command::new(sibling("toast-solver")).args(args).output().expect("toast-solver runs")
}

/// Asserts a successful exit, showing stderr otherwise.
pub fn ok(out: &Output) {
    assert!(out.status.success(), "exit {:?}: {}", out.status.code(), String::from_utf8_lossy(&out.stderr));
}

/// Writes a dataset of `samples` synthetic records of `problem` into `dir`.
#[allow(dead_code)] // not every test binary uses every helper
pub fn synthetic_dataset<P: Ocp>(problem: P, dir: &Path, samples: u64) {
    let settings = settings_of(&problem);
    write_synthetic(problem, &settings, dir, samples, |_| 0.0).unwrap();
}

/// [`synthetic_dataset`] with the label of sample `i` claiming the cost `cost(i)`.
#[allow(dead_code)]
pub fn synthetic_dataset_with_costs<P: Ocp>(problem: P, dir: &Path, samples: u64, cost: impl Fn(u64) -> f64) {
    let settings = settings_of(&problem);
    write_synthetic(problem, &settings, dir, samples, cost).unwrap();
}

/// The settings the problems of these tests are built with (the rover's default
/// clearance radius; the lander has none).
#[allow(dead_code)]
pub fn settings_of<P: toast_planner::Ocp>(problem: &P) -> toast_planner::ProblemSettings {
    let mut s = toast_planner::ProblemSettings::new();
    if problem.name() == "rover" {
        s.insert("r_dist", 0.075);
    }
    s
}
