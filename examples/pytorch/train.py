#!/usr/bin/env python3
"""Trains a feedforward warm-start network in PyTorch with a TOAST loss from toast_rt, and
exports it as an ONNX model the pipeline serves (docs/onnx.md, docs/python.md).

The recipe defaults are those of a reference model (``--like``, default the shipped
``models/rover-ff-lagrangian-mse``): its loss and weights, hidden size and layers, epochs,
batch, learning rate and its cosine decay, the beta warm-up, the canonical frame, the
dual-feasible outputs, its repair and dual-floor settings. The data are a dataset folder's
solved training records (``toast_rt.TrainingSet``), a seeded share held out for
validation; the best epoch by validation loss is kept. Writes OUT.onnx and OUT.json:

    pip install ./python torch onnx
    python3 examples/pytorch/train.py --data data/rover --out out/torch/rover-ff-torch
    toast-predictor predict --model out/torch/rover-ff-torch --instance instance.json
    scripts/ab.sh --problem rover shift select:out/torch/rover-ff-torch

Not run in CI (CI installs no PyTorch). The loss's value and gradient are the built-in
trainer's (toast_rt.torch, tested in python/tests/test_torch.py); the network, its
initialization, Adam and the shuffles are PyTorch's, so the trained weights differ from
`toast-predictor train`'s.
"""

import argparse
import json
import math
import pathlib
import sys
import time

import numpy as np
import torch

import toast_rt
from toast_rt.torch import ToastLoss, prediction_from_outputs


def main():
    a = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    a.add_argument("--data", required=True, help="dataset folder (toast-solver dataset)")
    a.add_argument("--out", required=True, help="output stem: writes OUT.onnx and OUT.json")
    a.add_argument("--like", default=str(pathlib.Path(__file__).resolve().parents[2] / "models" /
                                         "rover-ff-lagrangian-mse"), help="reference model of the recipe")
    a.add_argument("--epochs", type=int, help="epochs (default: the reference's)")
    a.add_argument("--seed", type=int, default=0, help="seed of the hold-out, shuffles and initialization")
    a.add_argument("--val-fraction", type=float, default=0.1, help="share of the training split held out")
    a.add_argument("--threads", type=int, default=2, help="torch threads")
    o = a.parse_args()
    torch.manual_seed(o.seed)
    torch.set_num_threads(o.threads)
    like_file = o.like if o.like.endswith(".json") else o.like + ".json"
    o.like = like_file[:-len(".json")]
    like = json.load(open(like_file))
    t = like["training"]
    net_shape, loss_cfg = like["net"], like["loss"]
    epochs = o.epochs or t["epochs"]
    lr, lr_final, warmup, batch = t["lr"], t.get("lr_final"), t.get("beta_warmup", 0), t["batch"]

    data = toast_rt.Dataset(o.data)
    problem = data.problem()
    if problem.name != like["problem"]:
        sys.exit(f"{o.data} holds {problem.name} instances, {o.like} is a {like['problem']} model")
    # The model's settings and layout are the dataset's (the trainer's rule): the
    # reference gives the recipe only.
    meta = data.meta
    like_settings = like.get("problem_settings") or ({"r_dist": like["r_dist"]} if "r_dist" in like else {})
    if meta["settings"]["problem_settings"] != like_settings or meta["layout"] != like["layout"]:
        sys.exit(f"{o.data} was made with settings {meta['settings']['problem_settings']}, {o.like} with "
                 f"{like_settings} (or another layout): give a reference model of the dataset's settings")
    train_rows, _ = data.solved_split()
    rng = np.random.default_rng(o.seed)
    rows = rng.permutation(train_rows)
    n_val = max(1, round(len(rows) * o.val_fraction))
    train = toast_rt.TrainingSet(data, problem, rows[:-n_val], frame=like["frame"], dual_clip=like["dual_clip"])
    val = toast_rt.TrainingSet(data, problem, rows[-n_val:], frame=like["frame"], dual_clip=like["dual_clip"],
                               normalization=train.normalization)
    print(f"train {len(train)}, validation {len(val)} samples of {problem.name}", file=sys.stderr)

    steps, width = problem.output_shape
    layers, d = [], problem.n_theta
    for _ in range(net_shape["layers"]):
        layers += [torch.nn.Linear(d, net_shape["hidden"]), torch.nn.ReLU()]
        d = net_shape["hidden"]
    layers.append(torch.nn.Linear(d, steps * width))
    net = torch.nn.Sequential(*layers)
    opt = torch.optim.Adam(net.parameters(), lr=lr)

    def criterion(scale):
        beta_l = loss_cfg["beta_l"] * scale
        beta_grad = loss_cfg.get("beta_grad", 0.01) * scale
        return ToastLoss(toast_rt.BatchLoss(problem, train.normalization, loss_cfg["kind"], beta_l=beta_l,
                                            beta_grad=beta_grad, l_unit=loss_cfg.get("l_unit", 1.0)))

    def predict(ts, idx):
        y = net(torch.from_numpy(ts.theta_norm[idx]))
        return prediction_from_outputs(y.double(), problem, train.normalization, like["dual_feasible"])

    best = (math.inf, 0, None)
    for epoch in range(1, epochs + 1):
        if lr_final is not None:
            progress = (epoch - 1) / (epochs - 1) if epochs > 1 else 1.0
            for g in opt.param_groups:
                g["lr"] = lr_final + 0.5 * (lr - lr_final) * (1 + math.cos(math.pi * progress))
        ramp = min((epoch - 1) / warmup, 1.0) if warmup > 0 else 1.0
        crit, t0, total = criterion(ramp), time.time(), 0.0
        net.train()
        order = rng.permutation(len(train))
        for start in range(0, len(train), batch):
            idx = order[start:start + batch]
            l = crit(predict(train, idx), *train.batch(idx))
            opt.zero_grad()
            l.backward()
            opt.step()
            total += l.item() * len(idx)
        net.eval()
        # Validation with the full weights, as the trainer measures it (no ramp).
        full, v = criterion(1.0), 0.0
        with torch.no_grad():
            for k in range(0, len(val), batch):
                idx = np.arange(k, min(k + batch, len(val)))
                v += full(predict(val, idx), *val.batch(idx)).item() * len(idx)
        v /= len(val)
        if v < best[0]:
            best = (v, epoch, {k: x.clone() for k, x in net.state_dict().items()})
        print(f"epoch {epoch}: train {total / len(train):.6g}, validation {v:.6g} ({time.time() - t0:.1f} s)",
              file=sys.stderr)
    if best[2] is None:
        sys.exit("no epoch had a finite validation loss: nothing to export")
    net.load_state_dict(best[2])
    export(net, problem, train, like, o, loss_cfg, best[1])


def export(net, problem, train, like, o, loss_cfg, best_epoch):
    out = pathlib.Path(o.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    onnx_file = out.with_suffix(".onnx")
    x = torch.zeros(1, problem.n_theta)
    torch.onnx.export(net, (x,), str(onnx_file), input_names=["theta"], output_names=["y"],
                      dynamic_axes={"theta": {0: "batch"}, "y": {0: "batch"}}, opset_version=17, dynamo=False)
    steps, width = problem.output_shape
    model = {k: like[k] for k in ("format", "problem", "dual_clip", "frame", "dual_feasible", "output_map",
                                   "layout", "repair", "floor_duals")}
    model.update({k: v for k, v in like.items() if k in ("problem_settings", "r_dist")})
    model["name"] = out.name
    model["net"] = {"arch": "onnx", "inputs": problem.n_theta, "steps": steps, "width": width}
    model["onnx"] = onnx_file.name
    model["loss"] = loss_cfg
    model["normalization"] = json.loads(train.normalization.to_json())
    out.with_suffix(".json").write_text(json.dumps(model))
    print(f"wrote {onnx_file} and {out.with_suffix('.json')} (best epoch {best_epoch})", file=sys.stderr)


if __name__ == "__main__":
    main()
