//! Bad inputs that `scripts/faults.sh`'s sweep of the binaries (`inputs`, fresh seeds)
//! found mishandled, kept as plain tests with the seed that found them: each is refused
//! with exit 2 and one line on stderr, the line its only output.

mod workspace;

use std::process::{Command, Stdio};
use workspace::{bin, root};

/// `name args` exits 2, and stderr is one line, `name: error: ...` containing `says`.
fn one_line(name: &str, args: &[&str], says: &str) {
    let out = Command::new(bin(name)).args(args).stdin(Stdio::null()).output().expect("spawn");
    let err = String::from_utf8_lossy(&out.stderr);
    let what = format!("{name} {}", args.join(" "));
    assert_eq!(out.status.code(), Some(2), "{what}: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{what}: {err}");
    assert!(lines[0].starts_with(&format!("{name}: error: ")) && lines[0].contains(says), "{what}: {err}");
}

/// Seed 78237035894611 (2026-12-25): a service prefix or scenario starts the problem
/// refuses stopped `toast-simulator run` with exit 1, as an internal error.
#[test]
fn the_simulator_refuses_a_bad_prefix_and_bad_starts_as_bad_input() {
    one_line("toast-simulator", &["run", "--problem", "rover", "--prefix", "=-1", "--cycles", "1"], "service prefix");
    let dir = tempfile::tempdir().unwrap();
    let start = serde_json::json!({ "problem": "rover", "theta": vec![0.0; 21], "r_dist": 0.075 });
    std::fs::write(dir.path().join("s.json"), start.to_string()).unwrap();
    let starts = dir.path().to_str().unwrap();
    let out = dir.path().join("out");
    one_line(
        "toast-simulator",
        &[
            "run",
            "--problem",
            "rover",
            "--scenarios",
            "1",
            "--starts",
            starts,
            "--cycles",
            "1",
            "--out",
            out.to_str().unwrap(),
        ],
        "19 parameters",
    );
}

/// Seed 144360196523275 (2026-12-25): `toast-lab heldout` printed its seeds line before
/// refusing an `--against` model that is not there or an `--out` the system refuses.
#[test]
fn heldout_refuses_a_missing_model_and_a_refused_output_in_one_line() {
    let model = root().join("models/rover-ff-lagrangian-mse");
    let model = model.to_str().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let out = out.to_str().unwrap();
    one_line("toast-lab", &["heldout", "--model", model, "--against", "8", "--seed", "0", "--out", out], "8.json");
    let long = "9".repeat(300);
    one_line("toast-lab", &["heldout", "--model", model, "--seed", "0", "--count", "1", "--out", &long], "too long");
}
