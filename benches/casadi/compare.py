#!/usr/bin/env python3
"""toast-solver against an independent CasADi + IPOPT implementation of SPEC.md.

For each instance file: `toast-solver solve` (a fresh process, as a user runs it) and
the CasADi reference (reference.py, its solver built once), interleaved instance by
instance and repeated --repeats times so that both see the same machine load. Reports
status agreement, optimal-cost agreement (relative 1e-4, where both converged), equal
iteration counts, and the median IPOPT wall time of each (per instance the median over
the repeats, then the median over instances), with the ratio.

    python3 benches/casadi/compare.py --problem rover --count 40 --seed 100
    python3 benches/casadi/compare.py --instances DIR [--json report.json]

Needs `pip install casadi` and a release build (target/release/toast-solver).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import reference  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(HERE))
BIN = os.path.join(ROOT, "target", "release", "toast-solver")


def ours(path, linear_solver):
    cmd = [BIN, "solve", "--instance", path] + (["--linear-solver", linear_solver] if linear_solver else [])
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    s = json.loads(out.stdout)
    return {"status": s["status"], "cost": s["cost"], "iterations": s["iterations"], "solve_time_s": s["solve_time_s"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--instances", help="directory of instance files (default: sample with toast-solver)")
    ap.add_argument("--problem", choices=["rover", "pdg"], default="rover")
    ap.add_argument("--count", type=int, default=40)
    ap.add_argument("--seed", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", help="write the per-instance records and the summary here")
    ap.add_argument("--linear-solver", help="toast-solver's --linear-solver (default: its own default)")
    args = ap.parse_args()
    if not os.path.exists(BIN):
        sys.exit(f"{BIN} is missing: run scripts/setup.sh first")

    tmp = None
    if args.instances:
        inst_dir = args.instances
    else:
        tmp = tempfile.TemporaryDirectory()
        inst_dir = tmp.name
        subprocess.run([BIN, "sample", "--problem", args.problem, "--seed", str(args.seed), "--count", str(args.count),
                        "--out", inst_dir], check=True, capture_output=True)
    files = reference.files_of([inst_dir])

    problems, solvers, records = {}, {}, []
    for path in files:
        inst = json.load(open(path))
        key = (inst["problem"], inst.get("r_dist", 0.075), inst.get("u_max", 1e-4))
        if key not in problems:
            problems[key] = reference.make(inst["problem"], inst)
            solvers[key] = reference.build_solver(problems[key], warm=False)
        prob, solver = problems[key], solvers[key]
        runs_o, runs_c = [], []
        for _ in range(args.repeats):
            runs_o.append(ours(path, args.linear_solver))
            sol = solver(p=inst["theta"], x0=prob["cold"](inst["theta"]), lbx=prob["lbx"], ubx=prob["ubx"],
                         lbg=prob["lbg"], ubg=prob["ubg"])
            st = solver.stats()
            runs_c.append({"status": st["return_status"], "cost": float(sol["f"]), "iterations": st["iter_count"],
                           "solve_time_s": st["t_wall_total"]})
        o, c = runs_o[0], runs_c[0]
        o["median_time_s"] = statistics.median(r["solve_time_s"] for r in runs_o)
        c["median_time_s"] = statistics.median(r["solve_time_s"] for r in runs_c)
        records.append({"file": os.path.basename(path), "problem": key[0], "toast": o, "casadi": c})
        print(f"{os.path.basename(path)}: toast {o['status']} {o['iterations']} it {o['median_time_s']*1e3:.1f} ms | "
              f"casadi {c['status']} {c['iterations']} it {c['median_time_s']*1e3:.1f} ms", file=sys.stderr)

    n = len(records)
    same_status = sum(r["toast"]["status"] == r["casadi"]["status"] for r in records)
    both = [r for r in records if r["toast"]["status"] == "Solve_Succeeded" and r["casadi"]["status"] == "Solve_Succeeded"]
    same_cost = sum(abs(r["toast"]["cost"] - r["casadi"]["cost"]) <= 1e-4 * max(abs(r["casadi"]["cost"]), 1e-12) for r in both)
    same_iters = sum(r["toast"]["iterations"] == r["casadi"]["iterations"] for r in records)
    # The criterion: iterations within 10%, on the draws both solved.
    near_iters = sum(abs(r["toast"]["iterations"] - r["casadi"]["iterations"]) <= 0.1 * r["casadi"]["iterations"] for r in both)
    med_o = statistics.median(r["toast"]["median_time_s"] for r in records)
    med_c = statistics.median(r["casadi"]["median_time_s"] for r in records)
    summary = {
        "instances": n, "repeats": args.repeats, "linear_solver": args.linear_solver or "default", "cores_available": len(os.sched_getaffinity(0)),
        "same_status": same_status, "both_converged": len(both), "same_cost": same_cost, "same_iterations": same_iters,
        "iterations_within_10pct_converged": near_iters,
        "median_time_s": {"toast": med_o, "casadi": med_c}, "time_ratio_toast_over_casadi": med_o / med_c,
    }
    if both:
        summary["median_time_s_converged"] = {
            "toast": statistics.median(r["toast"]["median_time_s"] for r in both),
            "casadi": statistics.median(r["casadi"]["median_time_s"] for r in both),
        }
    print(f"instances {n} ({args.repeats} repeats, {summary['cores_available']} cores available)")
    print(f"same status      {same_status}/{n}")
    print(f"same cost (1e-4) {same_cost}/{len(both)} converged by both")
    print(f"same iterations  {same_iters}/{n} (within 10%: {near_iters}/{len(both)} converged by both)")
    print(f"median IPOPT time: toast-solver {med_o*1e3:.2f} ms, CasADi {med_c*1e3:.2f} ms "
          f"(ratio {med_o/med_c:.2f})")
    if args.json:
        json.dump({"summary": summary, "records": records}, open(args.json, "w"), indent=1)


if __name__ == "__main__":
    main()
