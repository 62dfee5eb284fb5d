//! ONNX in and out: every shipped model exported (`toast-predictor export`) and served
//! as an ONNX model through tract predicts what the built-in engine predicts; files
//! that do not fit are refused with an error, never a panic.
//!
//! Tolerance of the network outputs: `|onnx - builtin| <= 1e-5 * max(|builtin|, 1)` for
//! every output of the feedforward and transformer networks (f32 throughout; the
//! outputs are normalized, of order 1, so the floor of 1 makes it 1e-5 absolute where
//! an output is near 0): about 80 f32 epsilons. The two engines sum their dot products
//! in different orders (tract's kernels and gemm's, each picked by the CPU's vector
//! extensions), so the bound is one of f32 round-off over a few layers of 128-wide sums,
//! not a figure measured on one machine: 1e-6 held on one VM and failed by 1.3% on a
//! machine with AVX-512 (the PDG transformer, 1.01e-6). A wrong graph (a gate out of
//! order, a missing bias or norm) is off by far more than 1e-3. The LSTMs' bound is
//! 2e-5: the built-in LSTM kernel's `exp` is also a polynomial (2e-7 relative,
//! `infer/kernels.rs`) whose error the 60-step recurrence compounds (rover-lstm-
//! lagrangian-grad 3.1e-6 on the first machine, where onnxruntime differs from the
//! built-in engine by the same 2.9e-6, `python/tests/test_onnxruntime.py`).

use std::path::{Path, PathBuf};
use toast_planner::{Builtin, Problem, ProblemSettings, ProblemTask, Registry, Sampler};
use toast_predictor::infer::{Engine, Predictor, Weights};
use toast_predictor::model_file::{ModelError, ModelFile, model_paths};

const RELATIVE: f32 = 1e-5;
const RELATIVE_LSTM: f32 = 2e-5;
const FLOOR: f32 = 1.0;

fn models() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    let mut stems: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            (p.extension()? == "json").then(|| p.with_extension(""))
        })
        .collect();
    stems.sort();
    assert!(!stems.is_empty());
    stems
}

/// The worst `|a - b| / max(|b|, FLOOR)`.
fn worst(onnx: &[f32], builtin: &[f32]) -> f32 {
    assert_eq!(onnx.len(), builtin.len());
    onnx.iter().zip(builtin).map(|(a, b)| (a - b).abs() / b.abs().max(FLOOR)).fold(0.0, f32::max)
}

/// Exports `stem` into `dir`; the exported stem.
fn export(stem: &Path, dir: &Path) -> PathBuf {
    let name = stem.file_name().unwrap().to_string_lossy().into_owned();
    let onnx = dir.join(format!("{name}.onnx"));
    let json = toast_predictor::export::export(stem, &onnx).unwrap();
    assert_eq!(json, onnx.with_extension("json"));
    onnx.with_extension("")
}

/// Both predictors of one model on a few sampled instances: the network outputs to the
/// tolerance, and the warm starts (rollout, repair, dual floor) close.
struct Compare<'a> {
    builtin: &'a Path,
    onnx: &'a Path,
}

impl ProblemTask for Compare<'_> {
    type Output = (f32, f64);

    fn run<P: Problem>(self, problem: P, _: &ProblemSettings) -> (f32, f64) {
        let mut a = Predictor::load(self.builtin, problem.clone()).unwrap();
        let mut b = Predictor::load(self.onnx, problem.clone()).unwrap();
        assert_eq!((a.repair, a.floor_duals), (b.repair, b.floor_duals));
        let (mut outputs, mut start) = (0.0f32, 0.0f64);
        for k in 0..4 {
            let theta = problem.sample_theta(&mut Sampler::for_sample(44, k));
            let x = a.network_outputs(&theta).to_vec();
            outputs = outputs.max(worst(b.network_outputs(&theta), &x));
            a.predict(&theta).unwrap();
            b.predict(&theta).unwrap();
            let pairs = [(&a.w, &b.w), (&a.lambda, &b.lambda), (&a.nu, &b.nu)];
            for (x, y) in pairs {
                for (p, q) in x.iter().zip(y.iter()) {
                    start = start.max((p - q).abs() / p.abs().max(1.0));
                }
            }
        }
        (outputs, start)
    }
}

/// With `TOAST_ONNX_REFERENCE=DIR` the exports stay in DIR, each beside
/// `NAME.reference.json` (the inputs and the built-in engine's outputs), for
/// `python/tests/test_onnxruntime.py` to run them through onnxruntime.
#[test]
fn every_shipped_model_exports_and_predicts_as_the_builtin_engine() {
    let tmp = tempfile::tempdir().unwrap();
    let keep = std::env::var_os("TOAST_ONNX_REFERENCE").map(PathBuf::from);
    let dir = keep.as_deref().unwrap_or(tmp.path());
    for stem in models() {
        let model = ModelFile::read(&model_paths(&stem).0).unwrap();
        let exported = export(&stem, dir);
        let mut reference = Vec::new();
        // The engines alone, on inputs inside and outside the training range [-1, 1].
        let mut builtin = Engine::load(&model.net, &Weights::read(&model_paths(&stem).1).unwrap()).unwrap();
        let onnx_model = ModelFile::read(&model_paths(&exported).0).unwrap();
        let file = onnx_model.onnx_path(&model_paths(&exported).0).unwrap();
        let mut onnx = Engine::onnx(&file, &onnx_model.net).unwrap();
        let n = model.net.outputs();
        let (mut x, mut y) = (vec![0.0f32; n], vec![0.0f32; n]);
        let mut engines = 0.0f32;
        for case in 0..5 {
            let theta: Vec<f32> =
                (0..model.net.inputs).map(|i| ((i * 7 + case * 13) % 11) as f32 / 11.0 * 2.4 - 1.2).collect();
            builtin.forward(&theta, &mut x);
            onnx.forward(&theta, &mut y);
            engines = engines.max(worst(&y, &x));
            reference.push(serde_json::json!({ "input": theta, "output": x }));
        }
        if keep.is_some() {
            std::fs::write(exported.with_extension("reference.json"), serde_json::Value::from(reference).to_string())
                .unwrap();
        }
        let (outputs, start) =
            Builtin::run(&model.problem, &model.problem_settings, Compare { builtin: &stem, onnx: &exported }).unwrap();
        println!(
            "{}: {} outputs; engines {engines:.2e}, predictor outputs {outputs:.2e}, warm start {start:.2e}",
            model.name, n
        );
        let bound = if model.net.arch == toast_predictor::net::Arch::Lstm { RELATIVE_LSTM } else { RELATIVE };
        assert!(engines <= bound, "{}: the engines differ by {engines:e} relative", model.name);
        assert!(outputs <= bound, "{}: the network outputs differ by {outputs:e} relative", model.name);
    }
}

/// The exported rover feedforward in `dir`, its stem.
fn rover_ff(dir: &Path) -> PathBuf {
    let stem = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/rover-ff-lagrangian-mse");
    export(&stem, dir)
}

fn refused(stem: &Path) -> String {
    match Predictor::load(stem, toast_planner::Rover::default()) {
        Ok(_) => panic!("{} loaded", stem.display()),
        Err(e) => {
            let text = e.to_string();
            assert!(!text.contains('\n'), "not one line: {text}");
            text
        }
    }
}

#[test]
fn a_file_that_is_not_onnx_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let stem = rover_ff(tmp.path());
    for bytes in [&b"not a network"[..], &[], &[0xff; 64]] {
        std::fs::write(stem.with_extension("onnx"), bytes).unwrap();
        let e = refused(&stem);
        assert!(e.contains("not a usable ONNX network"), "{e}");
    }
    std::fs::remove_file(stem.with_extension("onnx")).unwrap();
    assert!(refused(&stem).contains("cannot read"));
}

#[test]
fn a_network_of_other_sizes_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let stem = rover_ff(tmp.path());
    let json = stem.with_extension("json");
    let model = ModelFile::read(&json).unwrap();
    let file = model.onnx_path(&json).unwrap();
    // Another input size: tract cannot type the graph.
    let mut shape = model.net;
    shape.inputs += 1;
    let e = Engine::onnx(&file, &shape).err().unwrap().to_string();
    assert!(e.contains("input f32 [1, 20]") && !e.contains('\n'), "{e}");
    // Another output size: the trial run says so.
    let mut shape = model.net;
    shape.steps -= 1;
    let e = Engine::onnx(&file, &shape).err().unwrap().to_string();
    assert!(e.contains("output has 2100 numbers") && !e.contains('\n'), "{e}");
    // The rover's graph named by a JSON of another problem: refused by the layout check
    // before tract reads it.
    let pdg = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/pdg-transformer-lagrangian-mse.json");
    let mut other = ModelFile::read(&pdg).unwrap();
    other.net.arch = toast_predictor::net::Arch::Onnx;
    other.onnx = Some(file.file_name().unwrap().into());
    toast_planner::files::write_json(&json, &other).unwrap();
    assert!(refused(&stem).contains("not one of this build's rover problem"));
}

#[test]
fn an_onnx_model_json_must_name_its_file_and_may_leave_out_its_training() {
    let tmp = tempfile::tempdir().unwrap();
    let stem = rover_ff(tmp.path());
    let json = stem.with_extension("json");
    let mut value: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    // The small JSON of a network trained elsewhere: no dataset, training or code version.
    for key in ["dataset", "training", "code_version", "loss"] {
        value.as_object_mut().unwrap().remove(key);
    }
    value["loss"] = serde_json::json!({"kind": "mse", "beta_l": 0.0, "beta_grad": 0.0});
    std::fs::write(&json, value.to_string()).unwrap();
    let p = Predictor::load(&stem, toast_planner::Rover::default()).unwrap();
    assert_eq!(p.model.training.epochs, 0);
    // Without its file it is refused.
    value.as_object_mut().unwrap().remove("onnx");
    std::fs::write(&json, value.to_string()).unwrap();
    assert!(refused(&stem).contains("names no `onnx` file"));
    // A built-in network naming an ONNX file is refused too.
    value["onnx"] = "x.onnx".into();
    value["net"]["arch"] = "ff".into();
    std::fs::write(&json, value.to_string()).unwrap();
    let e: ModelError = ModelFile::read(&json).unwrap_err();
    assert!(e.to_string().contains("net.arch is ff, not onnx"), "{e}");
}
