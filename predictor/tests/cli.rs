//! `toast-predictor` as a user runs it, on a small synthetic dataset (rolled-out random
//! controls stored as if solved: the commands only need the format).

mod common;

use common::{ok, refused, run, synthetic_dataset};
use serde_json::Value;
use std::path::Path;
use std::process::Output;
use toast_planner::dataset::DatasetMeta;
use toast_planner::{Ocp, Pdg, Rover, Sampler};

fn train(data: &Path, out: &Path, arch: &str, loss: &str, seed: &str) -> Output {
    train_on(data, out, arch, loss, seed, "2")
}

fn train_on(data: &Path, out: &Path, arch: &str, loss: &str, seed: &str, threads: &str) -> Output {
    run(&[
        "train",
        "--threads",
        threads,
        "--data",
        data.to_str().unwrap(),
        "--arch",
        arch,
        "--loss",
        loss,
        "--epochs",
        "2",
        "--batch",
        "8",
        "--hidden",
        "8",
        "--layers",
        "1",
        "--heads",
        "2",
        "--seed",
        seed,
        "--out",
        out.to_str().unwrap(),
    ])
}

#[test]
fn the_batch_split_over_threads_gives_the_one_thread_gradient() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("rover");
    synthetic_dataset(Rover::default(), &data, 40);
    for arch in ["ff", "lstm"] {
        // Batches of 8 split 8, 3+3+2: the same steps up to float rounding.
        let (one, three) = (tmp.path().join(format!("{arch}-1")), tmp.path().join(format!("{arch}-3")));
        ok(&train_on(&data, &one, arch, "lagrangian-mse", "3", "1"));
        ok(&train_on(&data, &three, arch, "lagrangian-mse", "3", "3"));
        let history = |p: &Path| -> Vec<f64> {
            let m: Value = serde_json::from_str(&std::fs::read_to_string(p.with_extension("json")).unwrap()).unwrap();
            let h = m["training"]["history"].as_array().unwrap().clone();
            h.iter().flat_map(|e| [e["train_loss"].as_f64().unwrap(), e["val_loss"].as_f64().unwrap()]).collect()
        };
        let (a, b) = (history(&one), history(&three));
        assert_eq!(a.len(), 4);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() <= 1e-4 * x.abs().max(1e-12), "{arch}: losses {a:?} against {b:?}");
        }
    }
}

#[test]
fn train_is_reproducible_and_predict_writes_a_warm_start() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("rover");
    synthetic_dataset(Rover::default(), &data, 40);
    for arch in ["ff", "lstm", "transformer"] {
        let (a, b) = (tmp.path().join(format!("{arch}-a")), tmp.path().join(format!("{arch}-b")));
        ok(&train(&data, &a, arch, "lagrangian-grad", "5"));
        ok(&train(&data, &b, arch, "lagrangian-grad", "5"));
        let weights = |p: &Path| std::fs::read(p.with_extension("safetensors")).unwrap();
        assert_eq!(weights(&a), weights(&b), "{arch}: same seed, different weights");
        let model: Value = serde_json::from_str(&std::fs::read_to_string(a.with_extension("json")).unwrap()).unwrap();
        assert_eq!(model["problem"], "rover");
        assert_eq!(model["net"]["arch"], arch);
        assert_eq!(model["loss"]["kind"], "lagrangian-grad");
        assert_eq!(model["training"]["history"].as_array().unwrap().len(), 2);
        assert_eq!(model["dataset"]["fingerprint"].as_str().unwrap().len(), 16);

        let inst = tmp.path().join("inst.json");
        std::fs::write(
            &inst,
            format!(
                r#"{{"problem": "rover", "theta": {:?}}}"#,
                Rover::default().sample_theta(&mut Sampler::for_sample(9, 0))
            ),
        )
        .unwrap();
        let out = run(&["predict", "--model", a.to_str().unwrap(), "--instance", inst.to_str().unwrap()]);
        ok(&out);
        let p: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(p["status"], "Predicted");
        assert_eq!(p["iterations"], 0);
        assert_eq!(p["w"].as_array().unwrap().len(), 486);
        assert_eq!(p["lambda"].as_array().unwrap().len(), 669);
        assert_eq!(p["nu"].as_array().unwrap().len(), 486);
    }
    let other = tmp.path().join("ff-c");
    ok(&train(&data, &other, "ff", "lagrangian-grad", "6"));
    assert_ne!(
        std::fs::read(other.with_extension("safetensors")).unwrap(),
        std::fs::read(tmp.path().join("ff-a.safetensors")).unwrap()
    );
}

#[test]
fn bad_models_instances_and_datasets_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    synthetic_dataset(Pdg::default(), &d.join("pdg"), 20);
    let model = d.join("pdg-ff");
    ok(&train(&d.join("pdg"), &model, "ff", "mse", "1"));
    let m = model.to_str().unwrap();
    let write = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let rover_inst = write(
        "r.json",
        &format!(
            r#"{{"problem": "rover", "theta": {:?}}}"#,
            Rover::default().sample_theta(&mut Sampler::for_sample(1, 0))
        ),
    );
    refused(&run(&["predict", "--model", m, "--instance", &rover_inst]), &["pdg model"]);
    let short = write("s.json", r#"{"problem": "pdg", "theta": [1, 2, 3]}"#);
    refused(&run(&["predict", "--model", m, "--instance", &short]), &["s.json"]);
    let nan = write("n.json", r#"{"problem": "pdg", "theta": [1, 2, 3, 4, 5, 6, NaN]}"#);
    refused(&run(&["predict", "--model", m, "--instance", &nan]), &["NaN"]);
    let good = write("g.json", r#"{"problem": "pdg", "theta": [100, 200, 1500, 10, -10, -50, 4000]}"#);
    refused(&run(&["predict", "--model", d.join("missing").to_str().unwrap(), "--instance", &good]), &["missing.json"]);
    std::fs::write(model.with_extension("safetensors"), b"garbage").unwrap();
    refused(&run(&["predict", "--model", m, "--instance", &good]), &["pdg-ff.safetensors"]);
    std::fs::write(model.with_extension("json"), b"{}").unwrap();
    refused(&run(&["predict", "--model", m, "--instance", &good]), &["not a toast-rt model"]);

    // A dataset whose layout is not this build's is refused.
    let data = d.join("pdg");
    let mut meta = DatasetMeta::read(&data).unwrap();
    meta.layout.blocks[2].1 += 1;
    meta.write(&data).unwrap();
    refused(&train(&data, &d.join("x"), "ff", "mse", "1"), &["layout differs"]);
    refused(&train(&d.join("nothing"), &d.join("x"), "ff", "mse", "1"), &["dataset.json"]);
}

/// Model descriptions whose parts disagree, chunk files with non-finite parameters and a
/// dataset description without shards: each is refused on reading with one line and
/// exit 2, never a panic later in `predict`, `serve` or training.
#[test]
fn crafted_bad_files_are_refused_where_they_are_read() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let data = d.join("pdg");
    synthetic_dataset(Pdg::default(), &data, 20);
    let model = d.join("pdg-ff");
    ok(&train(&data, &model, "ff", "mse", "1"));
    let json = model.with_extension("json");
    let original: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let inst = d.join("i.json");
    std::fs::write(&inst, r#"{"problem": "pdg", "theta": [100, 200, 1500, 10, -10, -50, 4000]}"#).unwrap();
    let (m, i) = (model.to_str().unwrap(), inst.to_str().unwrap());
    ok(&run(&["predict", "--model", m, "--instance", i]));

    type Edit = fn(&mut Value);
    let edits: [(Edit, &str); 5] = [
        (|v| drop(v["normalization"]["pred_mean"].as_array_mut().unwrap().pop()), "normalization.pred_mean is"),
        (|v| drop(v["normalization"]["pred_scale"].as_array_mut().unwrap().pop()), "normalization.pred_scale is"),
        (|v| v["output_map"]["slot"][4] = Value::from(1_000_000), "output_map.slot[4]"),
        (|v| v["net"]["width"] = Value::from(3), "net.width is 3"),
        (|v| v["normalization"]["theta_scale"][0] = Value::from(0.0), "theta_scale[0] is 0"),
    ];
    for (edit, needle) in edits {
        let mut v = original.clone();
        edit(&mut v);
        std::fs::write(&json, serde_json::to_string(&v).unwrap()).unwrap();
        refused(&run(&["predict", "--model", m, "--instance", i]), &[needle]);
        // The predictor process refuses it before it says it is ready.
        let ready = d.join("serve.ready");
        let serve =
            run(&["serve", "--model", m, "--prefix", "toast-bad-model", "--ready-file", ready.to_str().unwrap()]);
        refused(&serve, &[needle]);
        assert!(!ready.exists());
    }
    // A consistent description of another output map than this build's.
    let mut v = original.clone();
    let slot = v["output_map"]["slot"].as_array_mut().unwrap();
    slot.swap(0, 1);
    std::fs::write(&json, serde_json::to_string(&v).unwrap()).unwrap();
    refused(&run(&["predict", "--model", m, "--instance", i]), &["output_map is not the one"]);
    std::fs::write(&json, serde_json::to_string(&original).unwrap()).unwrap();

    // A chunk whose first record's theta is NaN: refused when the dataset is opened.
    let chunk = std::fs::read_dir(&data)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|x| x == "safetensors"))
        .unwrap();
    let meta = DatasetMeta::read(&data).unwrap();
    let l = &meta.layout;
    let (mut records, header) = toast_planner::dataset::Records::read(&chunk, l.n_theta, l.n_w, l.n_g).unwrap();
    let good_chunk = std::fs::read(&chunk).unwrap();
    records.theta[2] = f64::NAN;
    records.write(&chunk, header).unwrap();
    refused(&train(&data, &d.join("x"), "ff", "mse", "1"), &["theta is not finite"]);
    std::fs::write(&chunk, good_chunk).unwrap();

    // No shards to walk.
    let mut zero = meta.clone();
    zero.shard_count = 0;
    zero.write(&data).unwrap();
    refused(&train(&data, &d.join("x"), "ff", "mse", "1"), &["shard_count is 0"]);
    meta.write(&data).unwrap();
    ok(&train(&data, &d.join("x"), "ff", "mse", "1"));
}

#[test]
fn a_spread_lagrangian_unit_is_measured_on_the_training_split_and_recorded() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("rover");
    synthetic_dataset(Rover::default(), &data, 24);
    let unit = |how: &str| {
        let out = tmp.path().join(how);
        let mut args = vec!["train", "--data", data.to_str().unwrap(), "--arch", "ff", "--loss", "lagrangian-mse"];
        args.extend(["--epochs", "1", "--batch", "8", "--hidden", "8", "--lagrangian-unit", how]);
        args.extend(["--out", out.to_str().unwrap()]);
        ok(&run(&args));
        let m: Value = serde_json::from_str(&std::fs::read_to_string(out.with_extension("json")).unwrap()).unwrap();
        m["loss"]["l_unit"].as_f64().unwrap()
    };
    assert_eq!(unit("raw"), 1.0);
    let spread = unit("spread");
    assert!(spread.is_finite() && spread > 0.0 && spread != 1.0, "{spread}");
    let mut args = vec!["train", "--data", data.to_str().unwrap(), "--lagrangian-unit", "relative"];
    args.extend(["--out", "unused"]);
    let out = run(&args);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
}

#[test]
fn max_dual_leaves_out_the_records_with_larger_multipliers() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("rover");
    synthetic_dataset(Rover::default(), &data, 40);
    let d = toast_planner::dataset::Dataset::open(&data).unwrap();
    let r = &d.records;
    let largest: Vec<f64> = d
        .solved_split()
        .0
        .iter()
        .map(|&k| r.lambda_of(k).iter().chain(r.nu_of(k)).fold(0.0, |m: f64, x| m.max(x.abs())))
        .collect();
    let mut sorted = largest.clone();
    sorted.sort_by(f64::total_cmp);
    let limit = sorted[sorted.len() / 2];
    let within = largest.iter().filter(|&&m| m <= limit).count();
    assert!(within > 2 && within < largest.len(), "the synthetic multipliers must differ: {sorted:?}");
    let out = tmp.path().join("m");
    let limit_arg = limit.to_string();
    let mut args = vec!["train", "--data", data.to_str().unwrap(), "--arch", "ff", "--loss", "mse", "--epochs", "1"];
    args.extend(["--batch", "8", "--hidden", "8", "--max-dual", &limit_arg, "--out", out.to_str().unwrap()]);
    ok(&run(&args));
    let m: Value = serde_json::from_str(&std::fs::read_to_string(out.with_extension("json")).unwrap()).unwrap();
    let t = &m["training"];
    let used = t["train_samples"].as_u64().unwrap() + t["val_samples"].as_u64().unwrap();
    assert_eq!(used as usize, within);
    assert_eq!(t["max_dual"].as_f64(), Some(limit));
}

#[test]
fn patience_stops_training_once_the_validation_loss_stalls_and_records_where() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("rover");
    synthetic_dataset(Rover::default(), &data, 24);
    let train = |patience: Option<&str>, warmup: &str| {
        let out = tmp.path().join(format!("p{}-{warmup}", patience.unwrap_or("none")));
        // A learning rate below f32's resolution of the weights: no epoch after the
        // first can lower the validation loss.
        let mut args =
            vec!["train", "--data", data.to_str().unwrap(), "--arch", "ff", "--loss", "mse", "--lr", "1e-30"];
        args.extend(["--epochs", "6", "--batch", "8", "--hidden", "8", "--out", out.to_str().unwrap()]);
        args.extend(["--beta-warmup", warmup]);
        if let Some(p) = patience {
            args.extend(["--patience", p]);
        }
        let output = run(&args);
        (output, out)
    };
    let record = |out: &Path| -> Value {
        let m: Value = serde_json::from_str(&std::fs::read_to_string(out.with_extension("json")).unwrap()).unwrap();
        m["training"].clone()
    };
    let (output, out) = train(Some("2"), "0");
    ok(&output);
    let t = record(&out);
    assert_eq!(t["history"].as_array().unwrap().len(), 3, "{t}");
    assert_eq!((t["best_epoch"].as_u64(), t["stopped"].as_u64(), t["patience"].as_u64()), (Some(1), Some(3), Some(2)));
    // The epochs of the Lagrangian ramp do not count as stalls.
    let (output, out) = train(Some("2"), "3");
    ok(&output);
    let t = record(&out);
    assert_eq!((t["best_epoch"].as_u64(), t["stopped"].as_u64()), (Some(1), Some(5)), "{t}");
    let (output, out) = train(None, "0");
    ok(&output);
    let t = record(&out);
    assert_eq!(t["history"].as_array().unwrap().len(), 6, "{t}");
    assert!(t.get("stopped").is_none() && t.get("patience").is_none(), "{t}");
    refused(&train(Some("0"), "0").0, &["--patience must be positive"]);
}

/// Sizes in a model description that overflow when the check adds or multiplies them
/// (issue 40: `output_map.n_g` of 18446744073709551615 panicked in a debug build and was
/// refused in a release one only because the wrapped sum missed the layout's): refused
/// by `ModelFile::read` and by `predict`, exit 2 and one line, in either build.
#[test]
fn sizes_that_overflow_in_a_model_description_are_refused_in_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/rover-ff-lagrangian-mse");
    let original: Value =
        serde_json::from_str(&std::fs::read_to_string(shipped.with_extension("json")).unwrap()).unwrap();
    let model = d.join("m");
    std::fs::copy(shipped.with_extension("safetensors"), model.with_extension("safetensors")).unwrap();
    let inst = d.join("i.json");
    let theta = Rover::default().sample_theta(&mut Sampler::for_sample(0, 0));
    std::fs::write(&inst, serde_json::json!({"problem": "rover", "theta": theta}).to_string()).unwrap();
    let (m, i) = (model.to_str().unwrap(), inst.to_str().unwrap());
    let json = model.with_extension("json");
    std::fs::write(&json, original.to_string()).unwrap();
    ok(&run(&["predict", "--model", m, "--instance", i]));

    const MAX: u64 = u64::MAX;
    type Edit = fn(&mut Value);
    let edits: [(Edit, &str); 6] = [
        (|v| v["output_map"]["n_g"] = MAX.into(), "overflow"),
        (|v| v["output_map"]["n_w"] = MAX.into(), "overflow"),
        (|v| v["output_map"]["steps"] = (MAX / 2 + 1).into(), "overflow"),
        (|v| v["output_map"]["width"] = MAX.into(), "overflow"),
        // steps x nu fits (nu 0), steps x width does not; the network says the same steps.
        (
            |v| {
                (v["output_map"]["nu"], v["output_map"]["steps"], v["net"]["steps"]) =
                    (0.into(), (MAX / 4).into(), (MAX / 4).into())
            },
            "overflow",
        ),
        // An LSTM's buffers are 4 x hidden long.
        (|v| (v["net"]["arch"], v["net"]["hidden"]) = ("lstm".into(), (1u64 << 62).into()), "not a network"),
    ];
    for (edit, needle) in edits {
        let mut v = original.clone();
        edit(&mut v);
        std::fs::write(&json, v.to_string()).unwrap();
        let e = toast_predictor::model_file::ModelFile::read(&json).unwrap_err().to_string();
        assert!(e.contains(needle) && !e.contains('\n'), "{e}");
        refused(&run(&["predict", "--model", m, "--instance", i]), &["m.json", needle]);
    }
}

/// Flags whose values size the run (epochs, batch, network, threads): out of their
/// ranges, refused by the parser in one line, before any data is read.
#[test]
fn training_flags_out_of_range_are_refused_in_one_line() {
    let d = tempfile::tempdir().unwrap();
    let (data, out) = (d.path().join("none"), d.path().join("m"));
    for (flag, value) in [
        ("--epochs", "18446744073709551615"),
        ("--epochs", "0"),
        ("--batch", "0"),
        ("--hidden", "4097"),
        ("--layers", "1000000"),
        ("--threads", "1000000000000"),
    ] {
        let mut a = vec!["train", "--data", data.to_str().unwrap(), "--arch", "lstm", "--loss", "mse"];
        a.extend(["--out", out.to_str().unwrap(), flag, value]);
        refused(&run(&a), &[flag, value]);
    }
}

#[test]
fn several_plans_train_by_instance_keep_an_optimum_once_and_predict() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("rover");
    synthetic_dataset(Rover::default(), &data, 40);
    let solved = toast_planner::dataset::Dataset::open(&data).unwrap().solved_split().0.len();
    for arch in ["ff", "transformer"] {
        let out = tmp.path().join(format!("{arch}-plans"));
        // The dataset again as --extra-data: the same theta with the same optimum, kept once.
        let mut args = vec!["train", "--data", data.to_str().unwrap(), "--extra-data", data.to_str().unwrap()];
        args.extend(["--arch", arch, "--loss", "lagrangian-mse", "--epochs", "2", "--batch", "8", "--hidden", "8"]);
        args.extend(["--layers", "1", "--heads", "2", "--plans", "3", "--out", out.to_str().unwrap()]);
        ok(&run(&args));
        let m: Value = serde_json::from_str(&std::fs::read_to_string(out.with_extension("json")).unwrap()).unwrap();
        let t = &m["training"];
        assert_eq!(m["net"]["plans"], 3);
        let (train, val) = (t["train_samples"].as_u64().unwrap(), t["val_samples"].as_u64().unwrap());
        assert_eq!((train + val) as usize, solved, "{arch}: every optimum once");
        assert_eq!(t["instances"], serde_json::json!([train, val]));
        assert_eq!(t["wta_relax"], 0.05);
        let inst = tmp.path().join("inst.json");
        let theta = Rover::default().sample_theta(&mut Sampler::for_sample(9, 0));
        std::fs::write(&inst, format!(r#"{{"problem": "rover", "theta": {theta:?}}}"#)).unwrap();
        let p = run(&["predict", "--model", out.to_str().unwrap(), "--instance", inst.to_str().unwrap()]);
        ok(&p);
    }
    // One plan records neither; an lstm of several plans is refused in one line.
    let one = tmp.path().join("one");
    ok(&train(&data, &one, "ff", "mse", "1"));
    let m: Value = serde_json::from_str(&std::fs::read_to_string(one.with_extension("json")).unwrap()).unwrap();
    assert!(m["net"].get("plans").is_none() && m["training"].get("instances").is_none());
    let args =
        ["train", "--data", data.to_str().unwrap(), "--arch", "lstm", "--loss", "mse", "--plans", "2", "--out", "x"];
    refused(&run(&args), &["--plans above 1"]);
}
