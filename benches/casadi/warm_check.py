#!/usr/bin/env python3
"""Warm starts of a shipped model, solved by toast-solver and by the independent CasADi model.

Held-out instances (a sampling seed the datasets did not use) are drawn with
`toast-solver sample`; for each, `toast-predictor predict --model M` writes the warm
start, as a user runs it. Both IPOPTs then solve every instance from the SPEC cold start
and from the prediction (SPEC warm settings), interleaved instance by instance:
toast-solver as a fresh process per solve (`toast-solver solve`) and CasADi with one
solver object for all. Then toast-solver solves the same list again in one process
(`toast-solver solve --batch`, cold and warm interleaved, after one discarded solve), as
the pipeline's solver process runs and as CasADi's object is reused: a fresh process
pays the KKT analysis and its first-touch costs in its one solve. Prints, per solver,
the mean iterations and IPOPT wall time of cold and warm solves over the instances both
starts converge on, and the reductions 1 - mean(warm)/mean(cold), next to the paper's
claims (63% rover, 30% PDG).

    python3 benches/casadi/warm_check.py --model models/rover-lstm-lagrangian-mse --count 100
    python3 benches/casadi/warm_check.py --model models/pdg-transformer-lagrangian-mse --count 200

Needs `pip install casadi` and a release build (target/release/toast-solver, toast-predictor).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
import reference  # noqa: E402

SOLVER = os.path.join(ROOT, "target/release/toast-solver")
PREDICTOR = os.path.join(ROOT, "target/release/toast-predictor")
CLAIM = {"rover": 63.0, "pdg": 30.0}


def run_json(args):
    out = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def casadi_solve(prob, solvers, theta, warm):
    key = warm is not None
    if key not in solvers:
        solvers[key] = reference.build_solver(prob, key)
    kw = dict(p=theta, lbx=prob["lbx"], ubx=prob["ubx"], lbg=prob["lbg"], ubg=prob["ubg"])
    if warm is None:
        kw["x0"] = prob["cold"](theta)
    else:
        kw["x0"], kw["lam_g0"], kw["lam_x0"] = warm["w"], warm["lambda"], warm["nu"]
    solvers[key](**kw)
    st = solvers[key].stats()
    ok = st["return_status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    return {"ok": ok, "iterations": st["iter_count"], "time_s": st["t_wall_total"]}


def ours(instance, warm_file=None):
    args = [SOLVER, "solve", "--instance", instance] + (["--warm", warm_file] if warm_file else [])
    return parse_ours(run_json(args))


def parse_ours(s):
    ok = s["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    return {"ok": ok, "iterations": s["iterations"], "time_s": s["solve_time_s"]}


def ours_batch(pairs):
    """Cold and warm solves of (instance, warm file) pairs in one toast-solver process."""
    lines = [json.dumps({"instance": pairs[0][0]})]  # discarded: the process's first solve
    for inst, warm_file in pairs:
        lines += [json.dumps({"instance": inst}), json.dumps({"instance": inst, "warm": warm_file})]
    with tempfile.NamedTemporaryFile("w", suffix=".jsonl", delete=False) as f:
        f.write("\n".join(lines) + "\n")
    try:
        out = subprocess.run([SOLVER, "solve", "--batch", f.name], check=True, capture_output=True, text=True).stdout
    finally:
        os.unlink(f.name)
    sols = [json.loads(line) for line in out.splitlines()][1:]
    rows = []
    for k, (inst, _) in enumerate(pairs):
        cold, warm = sols[2 * k], sols[2 * k + 1]
        rows.append({"file": os.path.basename(inst), "cold": parse_ours(cold), "warm": parse_ours(warm)})
    return rows


def summary(name, rows, problem):
    both = [r for r in rows if r["cold"]["ok"] and r["warm"]["ok"]]
    if not both:
        return f"{name}: no instance converged from both starts"
    mean = lambda k, f: statistics.mean(r[k][f] for r in both)  # noqa: E731
    ci, wi = mean("cold", "iterations"), mean("warm", "iterations")
    ct, wt = mean("cold", "time_s") * 1e3, mean("warm", "time_s") * 1e3
    warm_ok = sum(r["warm"]["ok"] for r in rows)
    cold_ok = sum(r["cold"]["ok"] for r in rows)
    claim = f"; paper: {CLAIM[problem]:.0f}%" if problem in CLAIM else ""
    return (
        f"{name}: converged cold {cold_ok}/{len(rows)}, warm {warm_ok}/{len(rows)}; over the {len(both)} both "
        f"converged: iterations {ci:.1f} -> {wi:.1f} ({100 * (1 - wi / ci):.1f}% fewer), "
        f"time {ct:.1f} -> {wt:.1f} ms ({100 * (1 - wt / ct):.1f}% less){claim}"
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", required=True, help="model stem (models/NAME)")
    ap.add_argument("--count", type=int, default=100, help="held-out instances")
    ap.add_argument("--seed", type=int, default=100, help="sampling seed (the datasets use 0 and 1)")
    ap.add_argument("--json", help="also write every solve here")
    args = ap.parse_args()
    model = json.load(open(args.model + ".json"))
    problem = model["problem"]
    settings = dict(model.get("problem_settings", {}))
    if model.get("r_dist") is not None:  # older models
        settings["r_dist"] = model["r_dist"]
    prob = reference.make(problem, settings)
    solvers = {}
    rows_ours, rows_casadi, pairs = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        inst_dir, warm_dir = os.path.join(tmp, "inst"), os.path.join(tmp, "warm")
        os.makedirs(warm_dir)
        subprocess.run([SOLVER, "sample", "--problem", problem, "--seed", str(args.seed), "--count",
                        str(args.count), "--out", inst_dir], check=True, capture_output=True)
        for name in sorted(os.listdir(inst_dir)):
            path = os.path.join(inst_dir, name)
            warm_file = os.path.join(warm_dir, name)
            subprocess.run([PREDICTOR, "predict", "--model", args.model, "--instance", path, "--out", warm_file],
                           check=True, capture_output=True)
            theta = json.load(open(path))["theta"]
            warm = json.load(open(warm_file))
            rows_ours.append({"file": name, "cold": ours(path), "warm": ours(path, warm_file)})
            pairs.append((path, warm_file))
            rows_casadi.append({"file": name, "cold": casadi_solve(prob, solvers, theta, None),
                                "warm": casadi_solve(prob, solvers, theta, warm)})
        rows_batch = ours_batch(pairs)
    print(f"{args.model} on {args.count} held-out {problem} instances (seed {args.seed}), {os.cpu_count()} cores")
    print(summary("toast-solver, a process per solve", rows_ours, problem))
    print(summary("toast-solver, one process       ", rows_batch, problem))
    print(summary("CasADi                          ", rows_casadi, problem))
    if args.json:
        json.dump({"ours": rows_ours, "ours_one_process": rows_batch, "casadi": rows_casadi}, open(args.json, "w"),
                  indent=1)


if __name__ == "__main__":
    sys.exit(main())
