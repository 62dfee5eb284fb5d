//! `toast-predictor train --resume`: a run killed between or inside epochs continues
//! from its checkpoint and ends with the model of an uninterrupted run; checkpoints of
//! other settings, and damaged ones, are refused with one line.

mod common;

use common::{ok, refused, run, synthetic_dataset};
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use toast_planner::Rover;

const EPOCHS: &str = "40";

/// The training flags of these tests: a small LSTM with a learning-rate schedule and a
/// gradient clip, so that every part of the state a checkpoint keeps is in use.
fn args<'a>(data: &'a Path, out: &'a Path, lr: &'a str) -> Vec<&'a str> {
    vec![
        "train",
        "--threads",
        "2",
        "--data",
        data.to_str().unwrap(),
        "--arch",
        "lstm",
        "--loss",
        "lagrangian-mse",
        "--epochs",
        EPOCHS,
        "--batch",
        "8",
        "--hidden",
        "8",
        "--layers",
        "1",
        "--lr",
        lr,
        "--lr-final",
        "1e-4",
        "--clip-grad",
        "3",
        "--beta-warmup",
        "4",
        "--seed",
        "7",
        "--out",
        out.to_str().unwrap(),
    ]
}

fn model(stem: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(stem.with_extension("json")).unwrap()).unwrap()
}

/// Every epoch's training and validation loss.
fn losses(m: &Value) -> Vec<(f64, f64)> {
    let h = m["training"]["history"].as_array().unwrap();
    h.iter().map(|e| (e["train_loss"].as_f64().unwrap(), e["val_loss"].as_f64().unwrap())).collect()
}

fn epochs_in_checkpoint(stem: &Path) -> Option<u64> {
    let text = std::fs::read_to_string(stem.with_extension("ckpt").join("state.json")).ok()?;
    serde_json::from_str::<Value>(&text).ok()?["epoch"].as_u64()
}

#[test]
fn a_killed_run_resumes_from_its_checkpoint_and_ends_with_the_uninterrupted_model() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("rover");
    synthetic_dataset(Rover::default(), &data, 40);
    let (straight, resumed) = (tmp.path().join("straight"), tmp.path().join("resumed"));

    // Uninterrupted, without checkpoints.
    ok(&run(&args(&data, &straight, "1e-2")));
    assert!(!straight.with_extension("ckpt").exists(), "a run without --resume keeps no checkpoint");

    // The same run with --resume, killed (SIGKILL) once it has checkpointed two epochs.
    let mut child = Command::new(env!("CARGO_BIN_EXE_toast-predictor"))
        .args(args(&data, &resumed, "1e-2"))
        .arg("--resume")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while epochs_in_checkpoint(&resumed).is_none_or(|e| e < 2) {
        assert!(child.try_wait().unwrap().is_none(), "the run ended before it was killed: raise EPOCHS");
        assert!(t0.elapsed() < Duration::from_secs(600), "no checkpoint after 10 minutes");
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert!(!status.success(), "killed, not finished");
    let killed_after = epochs_in_checkpoint(&resumed).unwrap();
    assert!((2..40).contains(&killed_after), "killed after epoch {killed_after}");
    assert!(!resumed.with_extension("json").exists(), "the model's JSON is written only when training is done");

    // Continued: the same weights, losses and best epoch as the uninterrupted run.
    let out = run(&[args(&data, &resumed, "1e-2"), vec!["--resume"]].concat());
    ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("continuing from {} after epoch", resumed.with_extension("ckpt").display())),
        "{err}"
    );
    let weights = |p: &Path| std::fs::read(p.with_extension("safetensors")).unwrap();
    assert_eq!(weights(&straight), weights(&resumed), "resumed weights differ from the uninterrupted run's");
    let (a, b) = (model(&straight), model(&resumed));
    assert_eq!(losses(&a), losses(&b));
    assert_eq!(losses(&a).len(), 40);
    assert_eq!(a["training"]["best_epoch"], b["training"]["best_epoch"]);
    assert_eq!(a["training"]["clipped_batches"], b["training"]["clipped_batches"]);
    let after: Vec<u64> =
        b["training"]["resumed_after"].as_array().unwrap().iter().map(|e| e.as_u64().unwrap()).collect();
    // The kill may land after the epoch read above was checkpointed and before the next.
    assert!(after.len() == 1 && (killed_after..40).contains(&after[0]), "resumed_after {after:?}");
    assert!(a["training"].get("resumed_after").is_none());

    // A finished checkpoint gives the same model again, training no epoch.
    let again = run(&[args(&data, &resumed, "1e-2"), vec!["--resume"]].concat());
    ok(&again);
    assert!(String::from_utf8_lossy(&again.stderr).contains("after epoch 40 of 40: no epoch was left to train"));
    assert_eq!(weights(&straight), weights(&resumed));
}

#[test]
fn a_checkpoint_of_other_settings_or_a_damaged_one_is_refused_in_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("rover");
    synthetic_dataset(Rover::default(), &data, 40);
    let stem = tmp.path().join("m");
    let short = |lr: &'static str| -> Vec<String> {
        let mut a: Vec<String> = args(&data, &stem, lr).into_iter().map(String::from).collect();
        let e = a.iter().position(|x| x == "--epochs").unwrap();
        a[e + 1] = "2".into();
        a.push("--resume".into());
        a
    };
    let call = |a: &[String]| run(&a.iter().map(String::as_str).collect::<Vec<_>>());

    // No checkpoint: it starts afresh and leaves one.
    let first = call(&short("1e-2"));
    ok(&first);
    assert!(String::from_utf8_lossy(&first.stderr).contains("starting afresh"));
    assert_eq!(epochs_in_checkpoint(&stem), Some(2));

    // Another learning rate: refused, naming it; nothing is overwritten.
    let json = std::fs::read(stem.with_extension("json")).unwrap();
    refused(&call(&short("2e-2")), &["other settings", "--lr", "0.01 there", "0.02 here"]);
    assert_eq!(std::fs::read(stem.with_extension("json")).unwrap(), json);

    // Other data: refused.
    let other = tmp.path().join("other");
    synthetic_dataset(Rover::default(), &other, 44);
    let mut moved = short("1e-2");
    let d = moved.iter().position(|x| x == "--data").unwrap();
    moved[d + 1] = other.to_str().unwrap().into();
    refused(&call(&moved), &["other settings", "--data and --extra-data"]);

    // A damaged state or tensor file: refused.
    let ckpt = stem.with_extension("ckpt");
    let state = std::fs::read_to_string(ckpt.join("state.json")).unwrap();
    std::fs::write(ckpt.join("state.json"), "{\"format\": 3").unwrap();
    refused(&call(&short("1e-2")), &["state.json"]);
    std::fs::write(ckpt.join("state.json"), &state).unwrap();
    std::fs::write(ckpt.join("epoch-00002.safetensors"), b"not tensors").unwrap();
    refused(&call(&short("1e-2")), &["epoch-00002.safetensors"]);
    let escape = state.replace("epoch-00002.safetensors", "../x.safetensors");
    std::fs::write(ckpt.join("state.json"), escape).unwrap();
    refused(&call(&short("1e-2")), &["names the tensor file"]);
}

/// Counts in `state.json` that the run goes on adding to (samples seen, Adam's steps),
/// set near `u64::MAX`: refused in one line, not added to until they overflow (a panic
/// in a debug build).
#[test]
fn a_checkpoint_with_counts_past_its_epochs_is_refused_in_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("rover");
    synthetic_dataset(Rover::default(), &data, 40);
    let stem = tmp.path().join("m");
    let mut a: Vec<&str> = args(&data, &stem, "1e-2");
    let e = a.iter().position(|x| *x == "--epochs").unwrap();
    a[e + 1] = "3";
    a.push("--resume");
    ok(&run(&a));
    // The checkpoint of a run stopped after its first epoch, with one count too large.
    let path = stem.with_extension("ckpt").join("state.json");
    let mut state: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    state["epoch"] = 1.into();
    state["best_epoch"] = 1.into();
    state["history"].as_array_mut().unwrap().truncate(1);
    let per_epoch = |count: &str| state[count].as_u64().unwrap() / 3;
    (state["seen"], state["adam_steps"]) = (per_epoch("seen").into(), per_epoch("adam_steps").into());
    state["clip"][1] = 0.into();
    for count in ["seen", "adam_steps"] {
        let mut bad = state.clone();
        bad[count] = u64::MAX.into();
        std::fs::write(&path, serde_json::to_string(&bad).unwrap()).unwrap();
        refused(&run(&a), &["m.ckpt", "counts", "more than 1 epochs"]);
    }
    // Counts the first epoch can have made: the run goes on from it.
    std::fs::write(&path, serde_json::to_string(&state).unwrap()).unwrap();
    let resumed = run(&a);
    ok(&resumed);
    assert!(String::from_utf8_lossy(&resumed.stderr).contains("after epoch 1 of 3"));
}
