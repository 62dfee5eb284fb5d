#!/usr/bin/env python3
"""Checks every stored optimum of a toast-rt dataset with the independent CasADi model.

For each solved record: stationarity grad f + J^T lambda + nu = 0 (max norm, scaled by
the largest term), primal feasibility of g and of the bounds, and the SPEC Lagrangian
identity L = f (SPEC section 1), all computed by CasADi from reference.py, which shares
no code with toast-rt. A wrong row order, stacking or multiplier sign shows up here.

    python3 benches/casadi/check_dataset.py data/rover [--limit 500]
"""
import argparse
import glob
import json

import casadi as ca
import numpy as np
from safetensors.numpy import load_file

import reference


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir")
    ap.add_argument("--limit", type=int, default=0, help="check only the first N solved records")
    args = ap.parse_args()
    meta = json.load(open(f"{args.dir}/dataset.json"))
    s = meta["settings"]
    settings = dict(s.get("problem_settings", {}))
    if "r_dist" in s:  # older datasets
        settings["r_dist"] = s["r_dist"]
    prob = reference.make(s["problem"], settings)
    w, p = prob["w"], prob["p"]
    funcs = ca.Function("f", [w, p], [prob["f"], ca.gradient(prob["f"], w), prob["g"], ca.jacobian(prob["g"], w)])
    lbg, ubg = np.array(prob["lbg"], float), np.array(prob["ubg"], float)
    lbx, ubx = np.array(prob["lbx"], float), np.array(prob["ubx"], float)
    chunks = [load_file(f) for f in sorted(glob.glob(f"{args.dir}/chunk-*.safetensors"))]
    data = {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}
    solved = np.flatnonzero(np.isin(data["status"], [0, 1]))
    if args.limit:
        solved = solved[: args.limit]
    worst = {"stationarity": 0.0, "primal": 0.0, "lagrangian_gap": 0.0}
    failed = []
    for k in solved:
        x, lam, nu, theta = data["w"][k], data["lambda"][k], data["nu"][k], data["theta"][k]
        f, grad, g, jac = (np.array(v) for v in funcs(x, theta))
        f, grad, g = float(f.ravel()[0]), grad.ravel(), g.ravel()
        jt_lam = jac.T @ lam
        scale = max(1.0, np.abs(grad).max(), np.abs(jt_lam).max(), np.abs(nu).max())
        stat = np.abs(grad + jt_lam + nu).max() / scale
        primal = max(np.maximum(lbg - g, 0).max(), np.maximum(g - ubg, 0).max(),
                     np.maximum(lbx - x, 0).max(), np.maximum(x - ubx, 0).max())
        b = np.where(lam >= 0, ubg, lbg)
        c = np.where(nu >= 0, ubx, lbx)
        fb, fc = np.isfinite(b), np.isfinite(c)
        terms = np.concatenate([lam[fb] * (g[fb] - b[fb]), nu[fc] * (x[fc] - c[fc])])
        weights = np.concatenate([np.abs(lam[fb]) * np.maximum(1, np.abs(b[fb])), np.abs(nu[fc]) * np.maximum(1, np.abs(c[fc]))])
        gap = abs(terms.sum()) / (max(1.0, abs(float(f))) + len(terms) + weights.sum())
        for key, v in (("stationarity", stat), ("primal", primal), ("lagrangian_gap", gap)):
            worst[key] = max(worst[key], float(v))
        if not (stat <= 1e-6 and primal <= 1e-6 and gap <= 2e-8):
            failed.append(int(data["index"][k]))
    print(f"checked {len(solved)} optima of {args.dir} with CasADi: {len(failed)} failed; worst {worst}")
    if failed:
        print("failed indices:", failed[:50])
        raise SystemExit(1)


if __name__ == "__main__":
    main()
