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

/// Seed 198589125710912 (2026-12-25): an `--ipopt` option IPOPT rejects stopped `bench`,
/// `solve` and `dataset` with exit 1, as an internal error (the dataset's in its
/// workers, after it had started them).
#[test]
fn an_ipopt_option_ipopt_rejects_is_bad_input() {
    one_line(
        "toast-solver",
        &["bench", "--problem", "rover", "--count", "1", "--ipopt", "r_dist=nan"],
        "rejected option",
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d");
    let out = out.to_str().unwrap();
    let args = ["dataset", "--problem", "rover", "--samples", "2", "--jobs", "1", "--out", out, "--ipopt", "r_dist=x"];
    one_line("toast-solver", &args, "rejected option");
    assert!(!dir.path().join("d").join("dataset.json").exists(), "refused before it started");
}

/// Seed 198589125710912 (2026-12-25): `dataset --print-level 3` and above had IPOPT
/// print its log into the workers' protocol (their stdout), and every chunk failed
/// (exit 1). The log now goes to stderr, and the dataset is written.
#[test]
fn a_dataset_with_ipopts_log_on_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d");
    let args =
        ["dataset", "--problem", "rover", "--samples", "2", "--jobs", "1", "--max-iter", "30", "--print-level", "5"];
    let run =
        Command::new(bin("toast-solver")).args(args).arg("--out").arg(&out).stdin(Stdio::null()).output().unwrap();
    assert_eq!(run.status.code(), Some(0), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(String::from_utf8_lossy(&run.stderr).contains("Number of Iterations"), "IPOPT's log on stderr");
    let info = Command::new(bin("toast-solver")).args(["dataset", "info"]).arg(&out).output().unwrap();
    assert_eq!(info.status.code(), Some(0), "{}", String::from_utf8_lossy(&info.stderr));
}

/// Seed 198589125710912 (2026-12-25): `toast-predictor serve --out` a name the system
/// refuses served on, then failed at its end after its usual lines (exit 2, three lines).
/// The serving processes now refuse it before they serve.
#[test]
fn the_serving_processes_refuse_a_refused_out_before_they_serve() {
    let long = format!("/tmp/{}", "9".repeat(300));
    let model = root().join("models/rover-ff-lagrangian-mse");
    let prefix = format!("found-out-{}", std::process::id());
    one_line(
        "toast-predictor",
        &["serve", "--model", model.to_str().unwrap(), "--prefix", &prefix, "--out", &long],
        "File name too long",
    );
    one_line(
        "toast-solver",
        &["serve", "--problem", "rover", "--prefix", &prefix, "--out", &long],
        "File name too long",
    );
}

/// Seed 198589125710912 (2026-12-25): `toast-simulator run --rate 0.006` (a 168 s period)
/// slept through SIGTERM between its cycles and needed SIGKILL. It now stops at once,
/// its run marked incomplete, and sleeps on through other signals.
#[test]
fn a_slow_paced_simulator_stops_on_sigterm() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let prefix = format!("found-rate-{}", std::process::id());
    let mut child = Command::new(bin("toast-simulator"))
        .args(["run", "--problem", "rover", "--scenarios", "1", "--cycles", "3", "--solver-deadline-ms", "1"])
        .args(["--prefix", &prefix, "--rate", "0.005962354707464209", "--out"])
        .arg(&out)
        .stdin(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Into its first pause: the first cycle's record is on disk.
    let records = out.join("records.jsonl");
    let started = std::time::Instant::now();
    while std::fs::read_to_string(&records).map_or(true, |r| r.lines().count() < 1) {
        assert!(started.elapsed().as_secs() < 30, "no first cycle");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let pid = child.id().to_string();
    let signal = |name: &str| {
        let kill = Command::new("kill").args([name, &pid]).status().unwrap();
        assert!(kill.success());
    };
    // A stop and a continue cut the pause short too, and are no request to stop (the
    // first version of the fix took them for one: faults.sh `stop`, fresh seed
    // 279046217736215).
    signal("-STOP");
    std::thread::sleep(std::time::Duration::from_millis(100));
    signal("-CONT");
    std::thread::sleep(std::time::Duration::from_millis(300));
    assert!(child.try_wait().unwrap().is_none(), "SIGSTOP and SIGCONT ended the run");
    signal("-TERM");
    let stopped = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if stopped.elapsed().as_secs() >= 10 {
            child.kill().unwrap();
            panic!("still running 10 s after SIGTERM");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    assert_ne!(status.code(), Some(0));
    assert!(out.join("INCOMPLETE").exists());
}
