//! Synthetic datasets: rolled-out random controls stored as if solved, with random
//! multipliers. They have the format and layout of real ones (the commands that read
//! datasets only need that) and cost no solve: for tests and smoke runs, never training.

use super::{DatasetError, DatasetMeta, FORMAT, LayoutInfo, Record, Records, Settings, Shard, Split};
use super::{chunk_file_name, test_indices};
use crate::{Nlp, Ocp, Sampler};
use std::collections::BTreeMap;
use std::path::Path;

/// Writes a one-chunk dataset of `samples` synthetic records of `problem` into `dir`,
/// the label of sample `i` claiming the cost `cost(i)` (`settings`: what it was built
/// with, recorded).
pub fn write_synthetic<P: Ocp>(
    problem: P,
    settings: &crate::ProblemSettings,
    dir: &Path,
    samples: u64,
    cost: impl Fn(u64) -> f64,
) -> Result<(), DatasetError> {
    let mut nlp = Nlp::new(problem).map_err(|e| DatasetError::Mismatch(e.to_string()))?;
    let layout = LayoutInfo::of(&nlp);
    let meta = DatasetMeta {
        format: FORMAT.into(),
        settings: Settings {
            problem: nlp.problem().name().into(),
            problem_settings: settings.clone(),
            samples,
            seed: 1,
            chunk_size: samples.max(1),
            solver: serde_json::json!({}),
            instances: None,
        },
        layout: layout.clone(),
        shard_count: 1,
        shards: vec![0],
        split: Split { rule: "test".into(), test_fraction: 0.2, test_indices: test_indices(samples, 1, 0.2) },
        status_codes: BTreeMap::from([(0, "Solve_Succeeded".to_string())]),
        code_version: "synthetic".into(),
        relabeled: Vec::new(),
    };
    std::fs::create_dir_all(dir).map_err(|source| DatasetError::Io { path: dir.into(), source })?;
    meta.write(dir)?;
    let mut records = Records::new(layout.n_theta, layout.n_w, layout.n_g);
    let l = nlp.layout();
    for i in 0..samples {
        let theta = nlp.problem().sample_theta(&mut Sampler::for_sample(1, i));
        nlp.set_theta(&theta).map_err(|e| DatasetError::Mismatch(e.to_string()))?;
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
    records.write(&dir.join(chunk_file_name(Shard::ALL, 0)), Default::default())
}
