//! `eval`, `compare` and `sensitivity` as a user runs them, and the canonical frame of a
//! trained model.

mod common;

use common::{ok, predictor, run, synthetic_dataset};
use serde_json::Value;
use std::path::Path;
use toast_planner::frame::Frame;
use toast_planner::{Ocp, Pdg, Rover, Sampler};
use toast_predictor::infer::Predictor;

fn train(data: &Path, out: &Path, loss: &str) {
    ok(&predictor(&[
        "train",
        "--data",
        data.to_str().unwrap(),
        "--arch",
        "ff",
        "--loss",
        loss,
        "--epochs",
        "2",
        "--batch",
        "8",
        "--hidden",
        "16",
        "--layers",
        "1",
        "--beta-warmup",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]));
}

fn is_png(path: &Path) -> bool {
    std::fs::read(path).is_ok_and(|b| b.len() > 1000 && b.starts_with(b"\x89PNG"))
}

#[test]
fn eval_solves_the_test_split_and_compare_tabulates_it_beside_the_paper() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("rover");
    synthetic_dataset(Rover::default(), &data, 30);
    let mut evals = Vec::new();
    for loss in ["mse", "lagrangian-mse"] {
        let model = tmp.path().join(format!("rover-ff-{loss}"));
        train(&data, &model, loss);
        let out = tmp.path().join(format!("eval-{loss}"));
        let args = ["eval", "--model", model.to_str().unwrap(), "--data", data.to_str().unwrap()];
        let printed =
            run(&[&args[..], &["--solve", "--max-samples", "3", "--examples", "2", "--out", out.to_str().unwrap()]]
                .concat());
        ok(&printed);
        let md = String::from_utf8_lossy(&printed.stdout);
        assert!(md.contains("| CV (%) / AD |") && md.contains("| cold |") && md.contains("| warm |"), "{md}");

        let report: Value = serde_json::from_str(&std::fs::read_to_string(out.join("eval.json")).unwrap()).unwrap();
        assert_eq!(report["test_samples"], 3);
        assert_eq!(report["loss"], loss);
        let samples = report["samples"].as_array().unwrap();
        assert_eq!(samples.len(), 3);
        // The summary is recomputable from the samples.
        let mean = |key: &str, field: &str| {
            samples.iter().map(|s| s[key][field].as_f64().unwrap()).sum::<f64>() / samples.len() as f64
        };
        let (cold, warm) = (mean("cold", "time_ms"), mean("warm", "time_ms"));
        let reported = report["solve"]["time_reduction_percent"].as_f64().unwrap();
        assert!((reported - 100.0 * (1.0 - warm / cold)).abs() < 1e-9, "{reported} vs {cold} {warm}");
        let iterations = report["solve"]["cold"]["iterations"]["mean"].as_f64().unwrap();
        assert!((iterations - mean("cold", "iterations")).abs() < 1e-9);
        assert!(iterations >= 1.0, "IPOPT ran: {iterations}");
        let cv = samples.iter().map(|s| s["cv_percent"].as_f64().unwrap()).sum::<f64>() / 3.0;
        assert!((cv - report["prediction"]["cv_percent"].as_f64().unwrap()).abs() < 1e-9);
        assert_eq!(report["examples"].as_array().unwrap().len(), 2);
        for figure in ["trajectories.png", "cost-vs-cv.png", "solve-times.png"] {
            assert!(is_png(&out.join(figure)), "{figure}");
        }
        evals.push(out);
    }
    let results = tmp.path().join("results");
    let printed =
        run(&["compare", evals[0].to_str().unwrap(), evals[1].to_str().unwrap(), "--out", results.to_str().unwrap()]);
    ok(&printed);
    let md = std::fs::read_to_string(results.join("compare.md")).unwrap();
    assert_eq!(md, String::from_utf8_lossy(&printed.stdout));
    // The paper's Table 6 beside ours, mse before lagrangian-mse as in the paper.
    assert!(md.contains("/ 9.42 |") && md.contains("/ 1.21 |"), "{md}");
    assert!(md.find("| mse |").unwrap() < md.find("| lagrangian-mse |").unwrap());
    assert!(md.contains("up to 54%"), "{md}");
    for figure in ["cost-vs-cv", "solve-times", "trajectories"] {
        assert!(is_png(&results.join(format!("rover-ff-{figure}.png"))), "{figure}");
    }

    // Evaluations holding many examples (a file's count): the figure draws the first
    // MAX_PANELS, its width 520 px a panel whatever the files say.
    let many = tmp.path().join("many");
    let mut dirs = Vec::new();
    for (k, e) in evals.iter().enumerate() {
        let mut v: Value = serde_json::from_str(&std::fs::read_to_string(e.join("eval.json")).unwrap()).unwrap();
        v["examples"] = Value::Array(vec![v["examples"][0].clone(); 40]);
        let dir = many.join(k.to_string());
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("eval.json"), v.to_string()).unwrap();
        dirs.push(dir.to_str().unwrap().to_string());
    }
    let drawn = many.join("results");
    ok(&run(&["compare", &dirs[0], &dirs[1], "--out", drawn.to_str().unwrap()]));
    let png = std::fs::read(drawn.join("rover-ff-trajectories.png")).unwrap();
    let width = u32::from_be_bytes(png[16..20].try_into().unwrap());
    assert_eq!(width as usize, 520 * toast_lab::figures::MAX_PANELS);

    // A model of the other problem, and a file that is not an evaluation, are refused.
    let pdg = tmp.path().join("pdg");
    synthetic_dataset(Pdg::default(), &pdg, 10);
    let model = tmp.path().join("rover-ff-mse");
    let wrong = run(&["eval", "--model", model.to_str().unwrap(), "--data", pdg.to_str().unwrap()]);
    assert_eq!(wrong.status.code(), Some(2), "{}", String::from_utf8_lossy(&wrong.stderr));
    let junk = tmp.path().join("junk.json");
    std::fs::write(&junk, "{}").unwrap();
    let refused = run(&["compare", junk.to_str().unwrap(), "--out", results.to_str().unwrap()]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("not an evaluation file"));
}

#[test]
fn sensitivity_curves_scale_as_their_losses() {
    let tmp = tempfile::tempdir().unwrap();
    ok(&run(&["sensitivity", "--scales", "5", "--out", tmp.path().to_str().unwrap()]));
    let study: Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("sensitivity.json")).unwrap()).unwrap();
    let curves = study["curves"].as_array().unwrap();
    assert_eq!(curves.len(), 4 * 5);
    let curve = |group: &str, loss: &str| -> Vec<f64> {
        let c = curves.iter().find(|c| c["group"] == group && c["loss"] == loss).unwrap();
        c["points"].as_array().unwrap().iter().map(|p| p[1].as_f64().unwrap()).collect()
    };
    // MSE is quadratic in the perturbation: MSE / scale grows 1e4-fold over 1e-6 .. 1e-2.
    let mse = curve("u", "primal-mse");
    let ratio = mse[4] / mse[0];
    assert!((ratio / 1e4 - 1.0).abs() < 1e-3, "{ratio}");
    // Perturbing the multipliers leaves the primal MSE at zero.
    assert!(curve("lambda", "primal-mse").iter().all(|v| *v == 0.0));
    assert!(curves.iter().all(|c| c["points"].as_array().unwrap().iter().all(|p| p[1].as_f64().unwrap().is_finite())));
    assert!(is_png(&tmp.path().join("sensitivity.png")));
}

#[test]
fn a_canonical_frame_model_is_equivariant_to_rigid_motions() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("rover");
    synthetic_dataset(Rover::default(), &data, 20);
    let stem = tmp.path().join("m");
    train(&data, &stem, "mse");
    let rover = Rover::default();
    let mut predictor = Predictor::load(&stem, rover.clone()).unwrap();
    assert!(predictor.model.frame);
    let theta = rover.sample_theta(&mut Sampler::for_sample(4, 0));
    predictor.predict(&theta).unwrap();
    let (w, lambda) = (predictor.w.clone(), predictor.lambda.clone());
    // The same instance moved and turned: the prediction moves and turns with it.
    let motion = Frame::new(1.1, [3.0, -2.0]);
    let mut moved = theta.clone();
    rover.move_theta(&motion, &mut moved, false);
    predictor.predict(&moved).unwrap();
    let layout = rover.layout();
    for t in 0..layout.nodes {
        let s = layout.state(t);
        let p = motion.point_out([w[s], w[s + 1]]);
        assert!((predictor.w[s] - p[0]).abs() < 1e-4 && (predictor.w[s + 1] - p[1]).abs() < 1e-4, "node {t}");
        assert!((predictor.w[s + 2] - (w[s + 2] + 1.1)).abs() < 1e-4);
        assert!((predictor.w[s + 4] - w[s + 4]).abs() < 1e-5, "speed is invariant");
    }
    // Obstacle multipliers are scalars: the same set, whatever the motion.
    let sum = |l: &[f64]| l[366..666].iter().sum::<f64>();
    assert!((sum(&predictor.lambda) - sum(&lambda)).abs() < 1e-3);
}
