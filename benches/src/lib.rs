//! # toast-benches: benchmarks of toast-rt
//!
//! * `benches/derivatives.rs` (criterion): one evaluation of the objective gradient,
//!   the constraint Jacobian and the Lagrangian Hessian for each problem, together and
//!   apart.
//! * `benches/solve.rs` (criterion): a full IPOPT solve, cold and warm-started from the
//!   optimum, through the reusable [`toast_solver::Solver`].
//! * `casadi/`: an independent CasADi implementation of the SPEC and the script that
//!   compares statuses, costs and IPOPT times with `toast-solver` in one run.
//!
//! Every benchmark runs on one thread and prints the number of cores the process may
//! use, so that results from different machines can be told apart.
#![forbid(unsafe_code)]

use toast_planner::{Nlp, Ocp, Sampler};

/// Prints the cores this process may run on (its CPU affinity), once per benchmark binary.
pub fn print_cores(benchmark: &str) {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    eprintln!("{benchmark}: single-threaded, on a machine where this process may use {cores} core(s)");
}

/// A point of `nlp` near the cold start of sample `index`: every variable moved by a few
/// percent of its range, so that no derivative is evaluated at a special point.
pub fn typical_point<P: Ocp>(nlp: &mut Nlp<P>, index: u64) -> Vec<f64> {
    let theta = nlp.problem().sample_theta(&mut Sampler::for_sample(1, index));
    nlp.set_theta(&theta).expect("a sampled theta is valid");
    let mut w = vec![0.0; nlp.n_w()];
    nlp.cold_start(&mut w);
    let mut rng = Sampler::for_sample(2, index);
    let (lo, hi) = nlp.w_bounds();
    for j in 0..w.len() {
        let scale =
            if lo[j].is_finite() && hi[j].is_finite() { 0.1 * (hi[j] - lo[j]) } else { 0.02 * w[j].abs().max(1.0) };
        w[j] = (w[j] + rng.uniform(-scale, scale)).clamp(lo[j], hi[j]);
    }
    w
}

/// Writes an untrained model of the paper's size for `problem` under `stem` (its
/// `.json` and `.safetensors`): random weights, normalization fit on a few rollouts.
/// Inference costs the same whatever the weights.
pub fn untrained_model<P: Ocp + Clone>(
    problem: P,
    arch: toast_predictor::net::Arch,
    stem: &std::path::Path,
) -> std::path::PathBuf {
    use toast_planner::dataset::LayoutInfo;
    use toast_predictor::model_file::*;
    use toast_predictor::net::{NetShape, Network, Params};
    use toast_predictor::normalize::Normalization;
    use toast_predictor::outputs::OutputMap;
    let mut nlp = Nlp::new(problem).expect("problem transcribes");
    let layout = LayoutInfo::of(&nlp);
    let map = OutputMap::new(&nlp);
    let mut samples = Vec::new();
    for i in 0..8 {
        let w = typical_point(&mut nlp, i);
        let theta = nlp.theta().to_vec();
        samples.push((theta, w, vec![0.5; nlp.n_g()], vec![0.1; nlp.n_w()]));
    }
    let norm =
        Normalization::fit(&layout, &map, samples.iter().map(|(t, w, l, n)| (&t[..], &w[..], &l[..], &n[..])), None);
    let shape = NetShape::paper(arch, layout.n_theta, map.steps, map.width);
    let mut params = Params::new(&candle_core::Device::Cpu, 0);
    Network::new(shape, &mut params).expect("network builds");
    let model = ModelFile {
        format: MODEL_FORMAT.into(),
        name: "untrained".into(),
        problem: nlp.problem().name().into(),
        problem_settings: Default::default(),
        legacy_r_dist: None,
        net: shape,
        onnx: None,
        loss: toast_predictor::losses::LossSettings {
            kind: toast_predictor::losses::LossKind::Mse,
            beta_l: 0.1,
            beta_grad: 0.01,
            l_unit: 1.0,
        },
        dual_clip: None,
        frame: false,
        dual_feasible: false,
        normalization: norm,
        output_map: map,
        layout,
        dataset: DatasetRef { path: "none".into(), fingerprint: "0".into(), samples: 0, seed: 0 },
        repair: 0,
        floor_duals: false,
        extra_datasets: Vec::new(),
        training: TrainingRecord {
            epochs: 0,
            batch: 0,
            lr: 0.0,
            lr_final: None,
            beta_warmup: 0,
            seed: 0,
            max_samples: None,
            max_dual: None,
            train_samples: 0,
            val_samples: 0,
            best_epoch: 0,
            patience: None,
            stopped: None,
            clip_grad: None,
            clipped_batches: None,
            history: vec![],
            resumed_after: vec![],
            wta_relax: None,
            instances: None,
            samples_per_second: 0.0,
            threads: 1,
        },
        code_version: "bench".into(),
        recipe: None,
    };
    let (json, weights) = model_paths(stem);
    candle_core::safetensors::save(&params.snapshot().expect("weights"), &weights).expect("weights written");
    std::fs::write(&json, serde_json::to_string(&model).expect("json")).expect("json written");
    json
}
