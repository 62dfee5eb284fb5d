//! Networks of several plans: the predictor sends the plan of least merit, and an
//! exported network of several plans predicts what the built-in engine predicts.

use candle_core::{Device, Tensor};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use toast_planner::{Nlp, Ocp, Rover, Sampler};
use toast_predictor::infer::{Engine, Predictor, Weights};
use toast_predictor::model_file::{ModelFile, model_paths};
use toast_predictor::net::{Arch, NetShape, Network, Params};

fn shipped() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/rover-ff-lagrangian-mse")
}

/// Writes the model `stem` in `dir`: the shipped rover feedforward's description with
/// `net`, and `weights`.
fn write(dir: &Path, stem: &str, net: NetShape, weights: &HashMap<String, Tensor>) -> PathBuf {
    let mut model = ModelFile::read(&model_paths(&shipped()).0).unwrap();
    model.net = net;
    model.name = stem.into();
    let stem = dir.join(stem);
    let (json, st) = model_paths(&stem);
    candle_core::safetensors::save(weights, &st).unwrap();
    toast_planner::files::write_json(&json, &model).unwrap();
    stem
}

/// The shipped feedforward's weights with its head replaced by `heads` (each a
/// `(weight, bias)` of one plan, stacked plan-major).
fn with_heads(heads: &[(&Tensor, &Tensor)]) -> HashMap<String, Tensor> {
    let mut w = candle_core::safetensors::load(model_paths(&shipped()).1, &Device::Cpu).unwrap();
    let weight = Tensor::cat(&heads.iter().map(|h| h.0).collect::<Vec<_>>(), 0).unwrap();
    let bias = Tensor::cat(&heads.iter().map(|h| h.1).collect::<Vec<_>>(), 0).unwrap();
    w.insert("ff.head.weight".into(), weight);
    w.insert("ff.head.bias".into(), bias);
    w
}

/// The merit at `theta`, computed apart from the predictor.
fn merit(nlp: &mut Nlp<Rover>, theta: &[f64], p: &Predictor<Rover>) -> f64 {
    nlp.set_theta(theta).unwrap();
    let (mut scratch, mut work) = (nlp.scratch(), nlp.merit_work());
    nlp.merit(&p.w, &p.lambda, &p.nu, &mut scratch, &mut work).value()
}

#[test]
fn the_predictor_sends_the_plan_of_least_merit() {
    let tmp = tempfile::tempdir().unwrap();
    let model = ModelFile::read(&model_paths(&shipped()).0).unwrap();
    let own = candle_core::safetensors::load(model_paths(&shipped()).1, &Device::Cpu).unwrap();
    let (w, b) = (&own["ff.head.weight"], &own["ff.head.bias"]);
    // A poor plan: the head's weights a tenth of the trained ones (outputs near the means).
    let (pw, pb) = ((w * 0.1).unwrap(), (b * 0.1).unwrap());
    let one = NetShape { plans: 1, ..model.net };
    let two = NetShape { plans: 2, ..model.net };
    let poor = write(tmp.path(), "poor", one, &with_heads(&[(&pw, &pb)]));
    let good_first = write(tmp.path(), "good-first", two, &with_heads(&[(w, b), (&pw, &pb)]));
    let poor_first = write(tmp.path(), "poor-first", two, &with_heads(&[(&pw, &pb), (w, b)]));
    let load = |stem: &Path| Predictor::load(stem, Rover::default()).unwrap();
    let (mut good, mut poor) = (load(&shipped()), load(&poor));
    let (mut a, mut b) = (load(&good_first), load(&poor_first));
    assert_eq!((a.plans(), good.plans()), (2, 1));
    let mut nlp = Nlp::new(Rover::default()).unwrap();
    let mut chose_poor = 0;
    for k in 0..12 {
        let theta = Rover::default().sample_theta(&mut Sampler::for_sample(45, k));
        good.predict(&theta).unwrap();
        poor.predict(&theta).unwrap();
        let (mg, mp) = (merit(&mut nlp, &theta, &good), merit(&mut nlp, &theta, &poor));
        if (mg - mp).abs() <= 1e-9 * mg.abs().max(mp.abs()) {
            continue; // too close to call apart from rounding
        }
        let best_is_good = mg < mp;
        chose_poor += usize::from(!best_is_good);
        for (p, good_plan) in [(&mut a, 0), (&mut b, 1)] {
            p.predict(&theta).unwrap();
            let expected = if best_is_good { &good } else { &poor };
            assert_eq!(p.plan, if best_is_good { good_plan } else { 1 - good_plan }, "instance {k}");
            assert_eq!(p.w, expected.w, "instance {k}");
            assert_eq!(p.lambda, expected.lambda, "instance {k}");
            assert_eq!(p.nu, expected.nu, "instance {k}");
            assert!(p.plan_merits.iter().all(|m| m.is_finite()));
        }
    }
    // The trained head is the better one nearly everywhere; the test is of the choice.
    assert!(chose_poor < 12, "the poor plan won everywhere");
}

#[test]
fn several_plans_export_and_predict_as_the_builtin_engine() {
    let tmp = tempfile::tempdir().unwrap();
    let model = ModelFile::read(&model_paths(&shipped()).0).unwrap();
    for arch in [Arch::Ff, Arch::Transformer] {
        let net = NetShape { arch, hidden: 32, layers: 2, heads: 4, plans: 3, ..model.net };
        let mut params = Params::new(&Device::Cpu, 5);
        Network::new(net, &mut params).unwrap();
        let stem = write(tmp.path(), &format!("{arch}-3"), net, &params.snapshot().unwrap());
        let onnx = tmp.path().join(format!("{arch}-3-onnx.onnx"));
        let exported = toast_predictor::export::export(&stem, &onnx).unwrap().with_extension("");
        let mut builtin = Engine::load(&net, &Weights::read(&model_paths(&stem).1).unwrap()).unwrap();
        let mut tract = Engine::onnx(&onnx, &ModelFile::read(&model_paths(&exported).0).unwrap().net).unwrap();
        let (mut x, mut y) = (vec![0.0f32; net.outputs()], vec![0.0f32; net.outputs()]);
        for case in 0..3 {
            let theta: Vec<f32> = (0..net.inputs).map(|i| ((i * 5 + case * 3) % 7) as f32 / 7.0 - 0.5).collect();
            builtin.forward(&theta, &mut x);
            tract.forward(&theta, &mut y);
            let worst = x.iter().zip(&y).map(|(a, b)| (a - b).abs() / a.abs().max(1.0)).fold(0.0f32, f32::max);
            assert!(worst <= 1e-5, "{arch}: the engines differ by {worst:e}");
            // The plans differ (a plan-major layout that mixed them up would still be
            // three equal blocks only by accident).
            let n = net.plan_outputs();
            assert!(x[..n] != x[n..2 * n] && x[n..2 * n] != x[2 * n..]);
        }
        // Served: the predictor of the exported model picks the same plan.
        let mut a = Predictor::load(&stem, Rover::default()).unwrap();
        let mut b = Predictor::load(&exported, Rover::default()).unwrap();
        let theta = Rover::default().sample_theta(&mut Sampler::for_sample(46, 0));
        a.predict(&theta).unwrap();
        b.predict(&theta).unwrap();
        assert_eq!(a.plan, b.plan, "{arch}");
    }
}

#[test]
fn a_model_of_too_many_plans_or_an_lstm_of_several_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let json = model_paths(&shipped()).0;
    let mut value: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    for (arch, plans) in [("ff", 0), ("ff", 17), ("lstm", 2)] {
        value["net"]["arch"] = arch.into();
        value["net"]["plans"] = plans.into();
        let path = tmp.path().join("m.json");
        std::fs::write(&path, value.to_string()).unwrap();
        let e = ModelFile::read(&path).unwrap_err().to_string();
        assert!(e.contains(&format!("{plans} plans is not a network's")) && !e.contains('\n'), "{e}");
    }
}
