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

/// Asserts a refusal: exit 2 and one line on stderr that holds every one of `needles`.
#[allow(dead_code)]
pub fn refused(out: &Output, needles: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    for n in needles {
        assert!(err.contains(n), "{err:?} lacks {n:?}");
    }
}

/// Writes a dataset of `samples` synthetic records of `problem` into `dir`.
#[allow(dead_code)] // not every test binary uses every helper
pub fn synthetic_dataset<P: Ocp>(problem: P, dir: &Path, samples: u64) {
    let settings = settings_of(&problem);
    write_synthetic(problem, &settings, dir, samples, |_| 0.0).unwrap();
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
