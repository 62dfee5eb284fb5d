//! The `toast-solver` command as a user runs it: exit codes, one-line messages for bad
//! input, and the files it reads and writes.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn toast_solver(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_toast-solver")).args(args).output().expect("toast-solver runs")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Exit 2 with exactly one line on stderr that contains every `needle`.
fn assert_bad_input(out: &Output, needles: &[&str]) {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err:?}");
    for n in needles {
        assert!(err.contains(n), "{err:?} does not mention {n:?}");
    }
    assert!(out.stdout.is_empty(), "bad input printed to stdout");
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn sample(dir: &Path, problem: &str, seed: &str, count: &str) -> Vec<PathBuf> {
    let out = toast_solver(&[
        "sample",
        "--problem",
        problem,
        "--seed",
        seed,
        "--count",
        count,
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    files
}

fn rover_theta() -> Vec<f64> {
    let tmp = tempfile::tempdir().unwrap();
    let files = sample(tmp.path(), "rover", "3", "1");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&files[0]).unwrap()).unwrap();
    v["theta"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

#[test]
fn bad_instance_files_exit_2_with_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let theta = rover_theta();
    let short = serde_json::to_string(&theta[..18]).unwrap();

    let missing = d.join("missing.json");
    assert_bad_input(
        &toast_solver(&["solve", "--instance", missing.to_str().unwrap()]),
        &["missing.json", "cannot read"],
    );

    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "malformed.json",
            r#"{"problem": "rover", "theta": [1, 2"#.into(),
            vec!["malformed.json", "not a valid instance"],
        ),
        ("shape.json", r#"{"problem": "rover", "theta": "seven"}"#.into(), vec!["shape.json", "not a valid instance"]),
        (
            "unknown.json",
            r#"{"problem": "glider", "theta": [1]}"#.into(),
            vec!["unknown.json", "unknown problem `glider`"],
        ),
        (
            "short.json",
            format!(r#"{{"problem": "rover", "theta": {short}}}"#),
            vec!["short.json", "rover", "19", "got 18"],
        ),
        (
            "nan.json",
            r#"{"problem": "pdg", "theta": [0, 0, 1000, 0, 0, -10, NaN]}"#.into(),
            vec!["nan.json", "NaN", "finite"],
        ),
        (
            "inf.json",
            r#"{"problem": "pdg", "theta": [0, 0, 1000, 0, 0, -10, Infinity]}"#.into(),
            vec!["inf.json", "Infinity"],
        ),
        ("big.json", r#"{"problem": "pdg", "theta": [0, 0, 1000, 0, 0, -10, 1e999]}"#.into(), vec!["big.json"]),
        (
            "rdist.json",
            r#"{"problem": "pdg", "theta": [0, 0, 1000, 0, 0, -10, 3000], "r_dist": 0.1}"#.into(),
            vec!["rdist.json", "pdg has no setting `r_dist`"],
        ),
        (
            "pdg-short.json",
            r#"{"problem": "pdg", "theta": [0, 0, 1000]}"#.into(),
            vec!["pdg-short.json", "pdg", "7", "got 3"],
        ),
    ];
    for (name, text, needles) in cases {
        let p = write(d, name, &text);
        assert_bad_input(&toast_solver(&["solve", "--instance", p.to_str().unwrap()]), &needles);
    }
}

#[test]
fn solve_cold_then_warm_from_its_own_output() {
    let tmp = tempfile::tempdir().unwrap();
    let files = sample(&tmp.path().join("inst"), "rover", "3", "1");
    let inst = files[0].to_str().unwrap();
    let sol_path = tmp.path().join("sol.json");
    let out = toast_solver(&["solve", "--instance", inst, "--out", sol_path.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let sol: Value = serde_json::from_slice(&out.stdout).expect("stdout is the solution JSON");
    assert_eq!(sol["status"], "Solve_Succeeded");
    for key in ["cost", "iterations", "solve_time_s"] {
        assert!(sol[key].is_number(), "{key} missing");
    }
    assert_eq!(sol["w"].as_array().unwrap().len(), 486);
    assert_eq!(sol["lambda"].as_array().unwrap().len(), 669);
    assert_eq!(sol["nu"].as_array().unwrap().len(), 486);
    let saved: Value = serde_json::from_str(&std::fs::read_to_string(&sol_path).unwrap()).unwrap();
    assert_eq!(saved, sol);

    let out = toast_solver(&["solve", "--instance", inst, "--warm", sol_path.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let warm: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(warm["status"], "Solve_Succeeded");
    assert!(warm["iterations"].as_u64().unwrap() <= 3, "warm start took {}", warm["iterations"]);
    let (c, w) = (sol["cost"].as_f64().unwrap(), warm["cost"].as_f64().unwrap());
    assert!((c - w).abs() <= 1e-6 * c.abs().max(1.0));
}

/// `--batch` solves a list in one process with the results one process per solve gives,
/// in the list's order, and refuses a bad list before it solves anything.
#[test]
fn a_batch_gives_the_single_solves_results_in_order() {
    let tmp = tempfile::tempdir().unwrap();
    let files = sample(&tmp.path().join("inst"), "rover", "3", "2");
    let (a, b) = (files[0].to_str().unwrap(), files[1].to_str().unwrap());
    let sol_a = tmp.path().join("a.json");
    let single = |args: &[&str]| -> Value {
        let out = toast_solver(args);
        assert!(out.status.success(), "{}", stderr(&out));
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let cold_a = single(&["solve", "--instance", a, "--out", sol_a.to_str().unwrap()]);
    let cold_b = single(&["solve", "--instance", b]);
    let warm_a = single(&["solve", "--instance", a, "--warm", sol_a.to_str().unwrap()]);
    let line = |inst: &str, warm: Option<&Path>| match warm {
        None => serde_json::json!({ "instance": inst }).to_string(),
        Some(w) => serde_json::json!({ "instance": inst, "warm": w }).to_string(),
    };
    let list = [line(b, None), line(a, Some(&sol_a)), String::new(), line(a, None)].join("\n");
    let list = write(tmp.path(), "list.jsonl", &list);
    let out = toast_solver(&["solve", "--batch", list.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let got: Vec<Value> =
        String::from_utf8(out.stdout).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(got.len(), 3, "one line per listed solve");
    for (g, want) in got.iter().zip([&cold_b, &warm_a, &cold_a]) {
        for key in ["status", "iterations", "cost", "w", "lambda", "nu"] {
            assert_eq!(g[key], want[key], "{key}");
        }
    }

    // A bad line anywhere: exit 2 naming it, nothing solved.
    let missing = tmp.path().join("missing.json");
    let bad = write(tmp.path(), "bad.jsonl", &[line(a, None), line(missing.to_str().unwrap(), None)].join("\n"));
    assert_bad_input(
        &toast_solver(&["solve", "--batch", bad.to_str().unwrap()]),
        &["bad.jsonl line 2", "missing.json"],
    );
    let pdg = sample(&tmp.path().join("pdg"), "pdg", "3", "1");
    let mixed = write(tmp.path(), "mixed.jsonl", &[line(a, None), line(pdg[0].to_str().unwrap(), None)].join("\n"));
    assert_bad_input(&toast_solver(&["solve", "--batch", mixed.to_str().unwrap()]), &["line 2", "one problem"]);
    let typo = write(tmp.path(), "typo.jsonl", "{\"instanc\": \"x\"}\n");
    assert_bad_input(&toast_solver(&["solve", "--batch", typo.to_str().unwrap()]), &["typo.jsonl line 1", "instanc"]);
    // A warm start of the wrong length on the last line: refused before the first line
    // is solved (stdout stays empty).
    let short = write(
        tmp.path(),
        "short-warm.json",
        r#"{"status": "x", "cost": 0, "iterations": 0, "solve_time_s": 0, "w": [1, 2], "lambda": [], "nu": []}"#,
    );
    let late = write(tmp.path(), "late.jsonl", &[line(a, None), line(b, Some(&short))].join("\n"));
    assert_bad_input(&toast_solver(&["solve", "--batch", late.to_str().unwrap()]), &["short-warm.json", "w has 2"]);
    let empty = write(tmp.path(), "empty.jsonl", "\n");
    assert_bad_input(&toast_solver(&["solve", "--batch", empty.to_str().unwrap()]), &["no instance"]);
    let both = toast_solver(&["solve", "--batch", list.to_str().unwrap(), "--instance", a]);
    assert_eq!(both.status.code(), Some(2));
}

#[test]
fn bad_warm_files_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let files = sample(&d.join("inst"), "rover", "3", "1");
    let inst = files[0].to_str().unwrap();
    let warm = write(
        d,
        "short-warm.json",
        r#"{"status": "x", "cost": 0, "iterations": 0, "solve_time_s": 0, "w": [1, 2], "lambda": [], "nu": []}"#,
    );
    assert_bad_input(
        &toast_solver(&["solve", "--instance", inst, "--warm", warm.to_str().unwrap()]),
        &["short-warm.json", "w has 2 numbers", "rover needs 486"],
    );
    let warm = write(d, "bad-warm.json", r#"{"w": [1, 2]"#);
    assert_bad_input(
        &toast_solver(&["solve", "--instance", inst, "--warm", warm.to_str().unwrap()]),
        &["bad-warm.json", "not a valid solution"],
    );
    let warm = write(
        d,
        "null-warm.json",
        r#"{"status": "x", "cost": null, "iterations": 0, "solve_time_s": 0, "w": [], "lambda": [], "nu": []}"#,
    );
    assert_bad_input(
        &toast_solver(&["solve", "--instance", inst, "--warm", warm.to_str().unwrap()]),
        &["null-warm.json", "null"],
    );
}

#[test]
fn an_infeasible_instance_is_an_answer() {
    // Far to the side and heavy: no 30 s trajectory reaches the pad (SPEC section 3).
    let tmp = tempfile::tempdir().unwrap();
    let p = write(tmp.path(), "heavy.json", r#"{"problem": "pdg", "theta": [2500, 2500, 600, 80, 80, 0, 6600]}"#);
    let out = toast_solver(&["solve", "--instance", p.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let sol: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_ne!(sol["status"], "Solve_Succeeded");
    assert_eq!(sol["w"].as_array().unwrap().len(), 207);
}

#[test]
fn sample_is_deterministic_and_follows_the_file_format() {
    let tmp = tempfile::tempdir().unwrap();
    let a = sample(&tmp.path().join("a"), "pdg", "9", "4");
    let b = sample(&tmp.path().join("b"), "pdg", "9", "4");
    assert_eq!(a.len(), 4);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(std::fs::read(x).unwrap(), std::fs::read(y).unwrap());
        let v: Value = serde_json::from_slice(&std::fs::read(x).unwrap()).unwrap();
        assert_eq!(v["problem"], "pdg");
        assert_eq!(v["theta"].as_array().unwrap().len(), 7);
    }
    let r = sample(&tmp.path().join("r"), "rover", "9", "1");
    let v: Value = serde_json::from_slice(&std::fs::read(&r[0]).unwrap()).unwrap();
    assert_eq!(v["r_dist"], 0.075);
}

#[test]
fn bench_reports_json() {
    let out =
        toast_solver(&["bench", "--problem", "rover", "--count", "2", "--seed", "1", "--warm-from-optimum", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["cold"]["solves"], 2);
    assert_eq!(r["solver_threads"], 1);
    assert!(r["cores_available"].as_u64().unwrap() >= 1);
    assert!(r["cold"]["time_s"]["median"].as_f64().unwrap() > 0.0);
    assert!(r["warm_from_optimum"]["iterations"]["max"].as_f64().unwrap() <= 3.0);
}

#[test]
fn every_command_has_help_and_bad_flags_are_refused() {
    for cmd in [vec!["--help"], vec!["sample", "--help"], vec!["solve", "--help"], vec!["bench", "--help"]] {
        let out = toast_solver(&cmd);
        assert!(out.status.success());
        assert!(String::from_utf8_lossy(&out.stdout).contains("Usage"));
    }
    let out = toast_solver(&["bench", "--problem", "glider"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("unknown problem `glider`"));
    let out = toast_solver(&["bench", "--problem", "pdg", "--set", "r_dist=0.1", "--count", "1"]);
    assert_bad_input(&out, &["pdg has no setting `r_dist`"]);
    let out = toast_solver(&["bench", "--problem", "rover", "--set", "r_dist=-1", "--count", "1"]);
    assert_bad_input(&out, &["rover: r_dist -1 is not a finite length"]);
    let out = toast_solver(&["bench", "--problem", "rover", "--set", "r_dist", "--count", "1"]);
    assert_bad_input(&out, &["--set", "is not NAME=NUMBER"]);
    let out = toast_solver(&["bench", "--problem", "boat", "--count", "1"]);
    assert_bad_input(&out, &["unknown problem `boat`", "rover", "pdg"]);
    let out = toast_solver(&["bench", "--problem", "pdg", "--count", "1", "--tol=-1"]);
    assert_bad_input(&out, &["tol"]);
}

#[test]
fn problems_lists_the_registry_with_what_each_is_sizes_settings_and_events() {
    let out = toast_solver(&["problems"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    // Each problem: a line of what it is, then its sizes.
    for name in ["rover", "pdg", "rendezvous"] {
        let line =
            text.lines().find(|l| l.starts_with(&format!("{name}: "))).unwrap_or_else(|| panic!("{name}: {text}"));
        assert!(line.contains("SPEC section"), "{name} says what it is: {line}");
    }
    assert!(text.contains("\n  nx 6, nu 2, N 61; theta 19, w 486, g 669\n"), "{text}");
    assert!(text.contains("--set r_dist=0.075 (default)"), "{text}");
    assert!(text.contains("\n  nx 7, nu 3, N 21; theta 7, w 207, g 194\n"), "{text}");
    assert!(text.contains("events goal, obstacle, slip") && text.contains("events divert, kick"), "{text}");
}
