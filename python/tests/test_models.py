"""Models and datasets as arrays; predict as `toast-predictor predict` does."""

import json
import subprocess

import numpy as np
import pytest

import toast_rt
from conftest import ROOT, binary, rel

MODELS = ["rover-ff-lagrangian-mse", "rover-lstm-lagrangian-mse", "pdg-transformer-lagrangian-mse"]


@pytest.mark.parametrize("name", MODELS)
def test_a_shipped_model_opens_and_predicts(name):
    m = toast_rt.Model(ROOT / "models" / name)
    assert m.name == name and m.problem_name == name.split("-")[0]
    j = m.json
    assert j["format"] == "toast-rt model 1"
    weights = m.weights()
    assert weights and all(v.dtype == np.float32 for v in weights.values())
    p = m.problem()
    theta = p.sample(4, 1)[0]
    w, lam, nu = m.predictor().predict(theta)
    assert w.shape == (p.n_w,) and lam.shape == (p.n_g,) and nu.shape == (p.n_w,)
    assert np.all(np.isfinite(w))
    y = m.predictor().network_outputs(theta)
    assert y.dtype == np.float32 and y.size == np.prod(p.output_shape)
    w2, _, _ = toast_rt.predict(ROOT / "models" / name, theta)
    assert np.array_equal(w, w2)


def test_predict_is_toast_predictor_predict(tmp):
    exe = binary("toast-predictor")
    stem = ROOT / "models" / "rover-ff-lagrangian-mse"
    p = toast_rt.Problem("rover")
    theta = p.sample(9, 1)[0]
    inst = tmp / "i.json"
    inst.write_text(json.dumps({"problem": "rover", "theta": list(theta), "r_dist": 0.075}))
    cli = json.loads(subprocess.run([exe, "predict", "--model", str(stem), "--instance", str(inst)],
                                    check=True, capture_output=True, text=True).stdout)
    w, lam, nu = toast_rt.Model(stem).predictor().predict(theta)
    assert rel(w, cli["w"]) < 1e-12 and rel(lam, cli["lambda"]) < 1e-12 and rel(nu, cli["nu"]) < 1e-12
    # The repair override reaches the predictor.
    w0, _, _ = toast_rt.Model(stem).predictor(repair=0).predict(theta)
    assert w0.shape == w.shape


def test_a_prediction_warm_starts_ipopt():
    m = toast_rt.Model(ROOT / "models" / "rover-ff-lagrangian-mse")
    p = m.problem()
    pred = m.predictor()
    cold, warm = [], []
    for theta in p.sample(21, 6):
        c = p.solve(theta)
        if not c.success:
            continue
        cold.append(c.iterations)
        warm.append(p.solve(theta, pred.predict(theta)).iterations)
    assert cold and np.mean(warm) < np.mean(cold)


def test_a_dataset_opens_as_arrays(tmp):
    exe = binary("toast-solver")
    out = tmp / "data"
    subprocess.run([exe, "dataset", "--problem", "rover", "--samples", "24", "--seed", "0", "--out", str(out),
                    "--jobs", "1"], check=True, capture_output=True)
    d = toast_rt.Dataset(out)
    p = d.problem()
    assert d.problem_name == "rover" and len(d) == 24
    assert d.theta.shape == (24, p.n_theta) and d.w.shape == (24, p.n_w)
    assert d.lam.shape == (24, p.n_g) and d.nu.shape == (24, p.n_w)
    assert d.meta["settings"]["samples"] == 24
    train, test = d.solved_split()
    assert len(train) + len(test) == int(d.solved.sum())
    assert set(np.flatnonzero(d.test)) >= set(test)
    k = int(train[0])
    assert np.array_equal(d.theta[k], p.sample(0, int(d.index[k]) + 1)[-1])
    s = p.solve(d.theta[k])
    assert s.iterations == d.iterations[k] and rel(s.w, d.w[k]) < 1e-9
    ts = toast_rt.TrainingSet(d)
    assert len(ts) == len(train) and ts.theta_norm.dtype == np.float32
    assert np.all(np.abs(ts.theta_norm) <= 1.0 + 1e-6)
    loss = toast_rt.BatchLoss(p, ts.normalization, "lagrangian-mse", beta_l=1e-4)
    value, grad = loss(ts.theta_net, ts.target_pred, *ts.batch(slice(None))[1:])
    assert value < 1e-12 and grad.shape == ts.target_pred.shape
