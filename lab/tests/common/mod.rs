//! What the lab's integration tests share: the binaries, and a small synthetic dataset
//! (rolled-out random controls stored as if solved: the commands only need the format).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use toast_planner::dataset::{
    DatasetMeta, FORMAT, LayoutInfo, Record, Records, Settings, Shard, Split, chunk_file_name, test_indices,
};
use toast_planner::{Nlp, Ocp, Sampler};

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

/// Asserts a successful exit, showing stderr otherwise.
pub fn ok(out: &Output) {
    assert!(out.status.success(), "exit {:?}: {}", out.status.code(), String::from_utf8_lossy(&out.stderr));
}

/// Writes a dataset of `samples` synthetic records of `problem` into `dir`.
#[allow(dead_code)] // not every test binary uses every helper
pub fn synthetic_dataset<P: Ocp>(problem: P, dir: &Path, samples: u64) {
    synthetic_dataset_with_costs(problem, dir, samples, |_| 0.0);
}

/// [`synthetic_dataset`] with the label of sample `i` claiming the cost `cost(i)`.
#[allow(dead_code)]
pub fn synthetic_dataset_with_costs<P: Ocp>(problem: P, dir: &Path, samples: u64, cost: impl Fn(u64) -> f64) {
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
        relabeled: Vec::new(),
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
            cost: cost(i),
            iterations: 1,
            solve_time_s: 0.0,
            status: 0,
        });
    }
    records.write(&dir.join(chunk_file_name(Shard::ALL, 0)), Default::default()).unwrap();
}
