//! `toast-lab recipe` as a user runs it, at toy sizes on the rover: the dataset, the
//! trials that fit the budget, the best-scored one chosen and recorded in the model's
//! JSON, the report on fresh seeds; a killed run continued without training again what
//! it had trained; bad input refused in one line with exit 2.

mod common;

use common::{ok, run};
use serde_json::Value;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

/// The toy run's flags into `out`.
fn args<'a>(out: &'a str, budget: &'a str) -> Vec<&'a str> {
    vec![
        "recipe",
        "--problem",
        "rover",
        "--out",
        out,
        "--samples",
        "40",
        "--epochs",
        "2",
        "--val-count",
        "3",
        "--report-count",
        "2",
        "--relabel",
        "1",
        "--budget",
        budget,
        "--jobs",
        "2",
    ]
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// (trial id, repair, floor) of the highest score recorded.
fn best_scored(state: &Value) -> (u64, u64, bool, f64) {
    let mut best = (0, 0, false, f64::NEG_INFINITY);
    for t in state["trials"].as_array().unwrap() {
        for s in t["scores"].as_array().unwrap() {
            let v = s["time_reduction_percent"].as_f64().unwrap();
            if v > best.3 {
                let c = &s["conditioning"];
                best =
                    (t["id"].as_u64().unwrap(), c["repair"].as_u64().unwrap(), c["floor_duals"].as_bool().unwrap(), v);
            }
        }
    }
    best
}

#[test]
fn a_small_budget_picks_the_best_scored_trial_and_a_killed_run_continues() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    let out = dir.to_str().unwrap();

    // Killed once its first trial is trained and being scored.
    let mut child = Command::new(env!("CARGO_BIN_EXE_toast-lab"))
        .args(args(out, "30s"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    let state_file = dir.join("recipe.json");
    let trained = loop {
        let state: Option<Value> =
            std::fs::read_to_string(&state_file).ok().and_then(|t| serde_json::from_str(&t).ok());
        if let Some(s) = state.filter(|s| s["trials"][0]["scores"].as_array().is_some_and(|a| !a.is_empty())) {
            break s;
        }
        assert!(started.elapsed() < Duration::from_secs(300), "the first trial was never scored");
        assert!(child.try_wait().unwrap().is_none(), "the run ended before it was killed");
        std::thread::sleep(Duration::from_millis(20));
    };
    child.kill().unwrap();
    child.wait().unwrap();
    let weights = std::fs::read(dir.join("trials/t01.safetensors")).unwrap();

    // Continued: the first trial is not trained again.
    let printed = run(&args(out, "30s"));
    ok(&printed);
    let state = json(&state_file);
    assert_eq!(state["trials"][0]["training"], trained["trials"][0]["training"]);
    assert_eq!(std::fs::read(dir.join("trials/t01.safetensors")).unwrap(), weights);
    let stderr = String::from_utf8_lossy(&printed.stderr);
    assert!(stderr.contains("recipe: continuing"), "{stderr}");

    // The choice is the best score recorded, and the model carries it and the record.
    let (trial, repair, floor, score) = best_scored(&state);
    let choice = &state["choice"];
    assert_eq!(choice["trial"].as_u64(), Some(trial));
    assert_eq!(choice["time_reduction_percent"].as_f64(), Some(score));
    let model = json(&dir.join("model.json"));
    assert_eq!(model["repair"].as_u64(), Some(repair));
    assert_eq!(model["floor_duals"].as_bool(), Some(floor));
    assert_eq!(model["recipe"], state);
    // Every trial either ran (trained, six scores) or says why not.
    for t in state["trials"].as_array().unwrap() {
        let ran = t["training"].is_object() && t["scores"].as_array().unwrap().len() == 6;
        assert!(ran || t["skipped"].is_string(), "{t}");
    }
    // The report: three fresh seeds, recorded, none of them the dataset's or the
    // validation seed, and toast-lab heldout's files beside the model.
    let seeds: Vec<u64> = state["report_seeds"].as_array().unwrap().iter().map(|s| s.as_u64().unwrap()).collect();
    assert_eq!(seeds.len(), 3);
    assert!(seeds.iter().all(|&s| s > 1));
    let heldout = json(&dir.join("model.heldout/heldout.json"));
    assert_eq!(heldout["instances"].as_array().unwrap().len(), 6);
    let md = String::from_utf8_lossy(&printed.stdout);
    assert!(md.contains("Chosen: trial") && md.contains("Fresh seeds"), "{md}");

    // A finished run started again repeats nothing.
    let before = std::fs::read_to_string(&state_file).unwrap();
    ok(&run(&args(out, "30s")));
    assert_eq!(std::fs::read_to_string(&state_file).unwrap(), before);
}

#[test]
fn bad_input_exits_2_in_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let out = out.to_str().unwrap();
    for bad in [
        &["recipe", "--problem", "boat", "--out", out][..],
        &["recipe", "--problem", "rover", "--out", out, "--budget", "2y"],
        &["recipe", "--problem", "rover", "--out", out, "--budget", "0"],
        &["recipe", "--problem", "rover", "--out", out, "--val-seed", "0"],
        &["recipe", "--problem", "rover", "--out", out, "--report-seed", "1"],
        &["recipe", "--problem", "rover", "--out", out, "--samples", "5"],
        &["recipe", "--problem", "rover", "--out", out, "--set", "r_dist=-1"],
        &["recipe", "--problem", "rover", "--out", out, "--arch", "cnn"],
        &["recipe", "--problem", "rover"],
    ] {
        let printed = run(bad);
        assert_eq!(printed.status.code(), Some(2), "{bad:?}");
        let stderr = String::from_utf8_lossy(&printed.stderr);
        assert_eq!(stderr.trim().lines().count(), 1, "{bad:?}: {stderr}");
    }
}
