//! Outputs the system refuses, through the real binaries: an `--out` under a regular
//! file (the system answers "Not a directory" however privileged the user), and a stdout
//! that is `/dev/full` ("No space left on device"). Each command exits 2 with one line on
//! stderr naming what was refused, as for every bad input: no panic (`println!` on such
//! a stdout panics, exit 101), no exit 1. (An `--out` of `/dev/full` itself is not tried:
//! the commands write a `.tmp` beside their output and rename it, which in `/dev`, as
//! root, would replace the device.)

mod workspace;

use std::path::Path;
use std::process::{Command, Stdio};
use workspace::{bin, root};

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// Runs `args` of `name` with stdout to `/dev/full` or nowhere; its exit code and stderr.
fn run(name: &str, args: &[String], full_stdout: bool) -> (Option<i32>, String) {
    let stdout = if full_stdout {
        Stdio::from(std::fs::OpenOptions::new().write(true).open("/dev/full").expect("/dev/full"))
    } else {
        Stdio::null()
    };
    let out = Command::new(bin(name)).args(args).stdin(Stdio::null()).stdout(stdout).output().expect("spawn");
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// `name args` is refused in one line with exit 2, the line containing `says`.
fn refused(name: &str, args: &[String], full_stdout: bool, says: &str) {
    let (code, err) = run(name, args, full_stdout);
    let what = format!("{name} {} (stdout {})", args.join(" "), if full_stdout { "/dev/full" } else { "null" });
    assert!(!err.contains("panicked"), "{what}: a panic: {err}");
    assert_eq!(code, Some(2), "{what}: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    let last = lines.last().copied().unwrap_or_default();
    assert!(last.starts_with(&format!("{name}: error: ")) && last.contains(says), "{what}: {err}");
    assert_eq!(lines.iter().filter(|l| l.contains(": error: ")).count(), 1, "{what}: one error line: {err}");
}

fn words(v: &[&str]) -> Vec<String> {
    v.iter().map(|w| w.to_string()).collect()
}

#[test]
fn refused_outputs_exit_2_in_one_line_in_every_binary() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a-file");
    std::fs::write(&file, "not a folder\n").unwrap();
    let under = |name: &str| s(&file.join(name));
    let (enotdir, enospc) = ("Not a directory", "No space left on device");

    // Good inputs: an instance, a run's records.
    let instances = dir.path().join("instances");
    let (code, err) = run(
        "toast-solver",
        &words(&["sample", "--problem", "rover", "--count", "1", "--seed", "0", "--out", &s(&instances)]),
        false,
    );
    assert_eq!(code, Some(0), "{err}");
    let instance = std::fs::read_dir(&instances).unwrap().next().unwrap().unwrap().path();
    let records = dir.path().join("run");
    std::fs::create_dir(&records).unwrap();
    let record = r#"{"phase": 0, "scenario": 0, "step": 0, "seq": 1, "answered": true, "status": 0, "solved": true,
        "iterations": 9, "ipopt_us": 1000.0, "warm": "predictor", "warm_source": "cold", "predictor": "cold",
        "predictor_compute_us": 9.0, "applied": "solver", "cost": 12.5, "cycle_us": 2000.0,
        "solver_to_simulator_us": 30.0, "distance": 4.0, "reached": false}"#;
    std::fs::write(records.join("records.jsonl"), record.replace('\n', "") + "\n").unwrap();
    let model = s(&root().join("models/rover-ff-lagrangian-mse"));
    let eval = s(&root().join("models/rover-ff-lagrangian-mse.eval/eval.json"));
    let (inst, run_dir) = (s(&instance), s(&records));

    // Every binary's help.
    for name in ["toast-solver", "toast-predictor", "toast-simulator", "toast-lab"] {
        refused(name, &words(&["--help"]), true, enospc);
    }
    // toast-solver
    refused("toast-solver", &words(&["problems"]), true, enospc);
    refused(
        "toast-solver",
        &words(&["sample", "--problem", "rover", "--count", "1", "--out", &under("s")]),
        false,
        enotdir,
    );
    refused(
        "toast-solver",
        &words(&["solve", "--max-iter", "5", "--instance", &inst, "--out", &under("x.json")]),
        false,
        enotdir,
    );
    refused("toast-solver", &words(&["solve", "--max-iter", "5", "--instance", &inst]), true, enospc);
    refused(
        "toast-solver",
        &words(&["bench", "--problem", "rover", "--count", "1", "--max-iter", "5", "--json"]),
        true,
        enospc,
    );
    refused("toast-solver", &words(&["bench", "--problem", "rover", "--count", "1", "--max-iter", "5"]), true, enospc);
    refused(
        "toast-solver",
        &words(&[
            "dataset",
            "--problem",
            "rover",
            "--samples",
            "1",
            "--jobs",
            "1",
            "--max-iter",
            "5",
            "--out",
            &under("d"),
        ]),
        false,
        enotdir,
    );
    // toast-predictor
    refused(
        "toast-predictor",
        &words(&["predict", "--model", &model, "--instance", &inst, "--out", &under("p.json")]),
        false,
        enotdir,
    );
    refused("toast-predictor", &words(&["predict", "--model", &model, "--instance", &inst]), true, enospc);
    // toast-simulator
    refused("toast-simulator", &words(&["rounds", "--phases", "2", "--scenarios", "2"]), true, enospc);
    refused("toast-simulator", &words(&["report", "--dir", &run_dir, "--problem", "rover"]), true, enospc);
    refused(
        "toast-simulator",
        &words(&["report", "--dir", &run_dir, "--problem", "rover", "--json", &under("r.json")]),
        false,
        enotdir,
    );
    refused("toast-simulator", &words(&["seeds", "--dir", &run_dir, "--baseline", "cold"]), true, enospc);
    refused(
        "toast-simulator",
        &words(&["seeds", "--dir", &run_dir, "--baseline", "cold", "--json", &under("s.json")]),
        false,
        enotdir,
    );
    let prefix = format!("toast-refused-{}", std::process::id());
    refused(
        "toast-simulator",
        &words(&[
            "run",
            "--problem",
            "rover",
            "--scenarios",
            "1",
            "--cycles",
            "1",
            "--solver-deadline-ms",
            "1",
            "--prefix",
            &prefix,
            "--out",
            &under("o"),
        ]),
        false,
        enotdir,
    );
    // toast-lab
    refused("toast-lab", &words(&["compare", &eval, "--out", &under("c")]), false, enotdir);
    refused("toast-lab", &words(&["compare", &eval, "--out", &s(&dir.path().join("c"))]), true, enospc);
}
