//! `toast-predictor` as a user runs it, on a small synthetic dataset (rolled-out random
//! controls stored as if solved: the commands only need the format).

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Output};
use toast_planner::dataset::{
    DatasetMeta, FORMAT, LayoutInfo, Record, Records, Settings, Shard, Split, chunk_file_name, test_indices,
};
use toast_planner::{Nlp, Ocp, Pdg, Rover, Sampler};

const BIN: &str = env!("CARGO_BIN_EXE_toast-predictor");

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("toast-predictor runs")
}

fn synthetic_dataset<P: Ocp>(problem: P, dir: &Path, samples: u64) {
    let mut nlp = Nlp::new(problem).unwrap();
    let layout = LayoutInfo::of(&nlp);
    let meta = DatasetMeta {
        format: FORMAT.into(),
        settings: Settings {
            problem: nlp.problem().name().into(),
            r_dist: (nlp.problem().name() == "rover").then_some(0.075),
            samples,
            seed: 1,
            chunk_size: samples,
            solver: serde_json::json!({}),
        },
        layout: layout.clone(),
        shard_count: 1,
        shards: vec![0],
        split: Split { rule: "test".into(), test_fraction: 0.2, test_indices: test_indices(samples, 1, 0.2) },
        status_codes: BTreeMap::from([(0, "Solve_Succeeded".to_string())]),
        code_version: "test".into(),
    };
    std::fs::create_dir_all(dir).unwrap();
    meta.write(dir).unwrap();
    let mut records = Records::new(layout.n_theta, layout.n_w, layout.n_g);
    let l = nlp.layout();
    for i in 0..samples {
        let theta = nlp.problem().sample_theta(&mut Sampler::for_sample(1, i));
        nlp.set_theta(&theta).unwrap();
        let mut rng = Sampler::for_sample(2, i);
        let (lo, hi) = nlp.w_bounds();
        let u: Vec<f64> =
            (0..l.intervals()).flat_map(|t| l.controls(t)).map(|j| 0.3 * rng.uniform(lo[j], hi[j])).collect();
        let mut w = vec![0.0; nlp.n_w()];
        nlp.rollout(&u, &mut w);
        let lambda: Vec<f64> = (0..nlp.n_g()).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let nu: Vec<f64> = (0..nlp.n_w()).map(|_| rng.uniform(-0.1, 0.1)).collect();
        records.push(Record {
            index: i,
            theta: &theta,
            optimum: Some((&w, &lambda, &nu)),
            cost: 0.0,
            iterations: 1,
            solve_time_s: 0.0,
            status: 0,
        });
    }
    records.write(&dir.join(chunk_file_name(Shard::ALL, 0)), Default::default()).unwrap();
}

fn train(data: &Path, out: &Path, arch: &str, loss: &str, seed: &str) -> Output {
    run(&[
        "train",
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

fn ok(out: &Output) {
    assert!(out.status.success(), "exit {:?}: {}", out.status.code(), String::from_utf8_lossy(&out.stderr));
}

fn bad(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(err.contains(needle), "{err:?} lacks {needle:?}");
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
    bad(&run(&["predict", "--model", m, "--instance", &rover_inst]), "pdg model");
    let short = write("s.json", r#"{"problem": "pdg", "theta": [1, 2, 3]}"#);
    bad(&run(&["predict", "--model", m, "--instance", &short]), "s.json");
    let nan = write("n.json", r#"{"problem": "pdg", "theta": [1, 2, 3, 4, 5, 6, NaN]}"#);
    bad(&run(&["predict", "--model", m, "--instance", &nan]), "NaN");
    let good = write("g.json", r#"{"problem": "pdg", "theta": [100, 200, 1500, 10, -10, -50, 4000]}"#);
    bad(&run(&["predict", "--model", d.join("missing").to_str().unwrap(), "--instance", &good]), "missing.json");
    std::fs::write(model.with_extension("safetensors"), b"garbage").unwrap();
    bad(&run(&["predict", "--model", m, "--instance", &good]), "pdg-ff.safetensors");
    std::fs::write(model.with_extension("json"), b"{}").unwrap();
    bad(&run(&["predict", "--model", m, "--instance", &good]), "not a toast-rt model");

    // A dataset whose layout is not this build's is refused.
    let data = d.join("pdg");
    let mut meta = DatasetMeta::read(&data).unwrap();
    meta.layout.blocks[2].1 += 1;
    meta.write(&data).unwrap();
    bad(&train(&data, &d.join("x"), "ff", "mse", "1"), "layout differs");
    bad(&train(&d.join("nothing"), &d.join("x"), "ff", "mse", "1"), "dataset.json");
}
