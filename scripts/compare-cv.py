#!/usr/bin/env python3
"""Paired comparison of two models' constraint violation (CV) on the same test instances.

Reads the per-instance CV of `toast-lab eval` reports (DIR/eval.json, or the JSON file
itself) made on the same dataset, and prints the mean CV of each, how many instances
each violates more rows on, and a bootstrap confidence interval of the mean difference
(B - A, in percentage points). Why: the CV means of two losses can differ by a single
violated row; the interval says whether a difference is one.

Two reports compare two trained networks (instances resampled, paired):

    python3 scripts/compare-cv.py models/rover-lstm-mse.eval models/rover-lstm-lagrangian-mse.eval

Two groups compare two training recipes, each group the same recipe trained with
different seeds (`toast-predictor train --seed`). The interval then resamples the seeds
of each group as well as the instances, so that it also holds the spread between
seeds, which a comparison of two single networks cannot see:

    python3 scripts/compare-cv.py --a mse-s0.eval mse-s1.eval mse-s2.eval \\
        --b lagrangian-mse-s0.eval lagrangian-mse-s1.eval lagrangian-mse-s2.eval
"""

import argparse
import json
import random
import sys
from pathlib import Path


def load(path: str) -> dict:
    p = Path(path)
    if p.is_dir():
        p = p / "eval.json"
    try:
        report = json.loads(p.read_text())
    except (OSError, json.JSONDecodeError) as e:
        sys.exit(f"compare-cv: cannot read {p}: {e}")
    samples = report.get("samples")
    if not isinstance(samples, list) or not samples:
        sys.exit(f"compare-cv: {p} has no per-instance samples (made by `toast-lab eval`?)")
    try:
        cv = {int(s["index"]): float(s["cv_percent"]) for s in samples}
    except (KeyError, TypeError, ValueError) as e:
        sys.exit(f"compare-cv: {p}: a sample lacks index or cv_percent ({e})")
    return {"path": str(p), "dataset": report.get("dataset"), "model": report.get("model", p.parent.name), "cv": cv}


def mean(xs) -> float:
    xs = list(xs)
    return sum(xs) / len(xs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("reports", nargs="*", help="two eval reports A and B (directory or eval.json), compared as B - A")
    ap.add_argument("--a", nargs="+", metavar="REPORT", help="group A: one recipe's reports, one per training seed")
    ap.add_argument("--b", nargs="+", metavar="REPORT", help="group B, compared as B - A")
    ap.add_argument("--resamples", type=int, default=10_000, help="bootstrap resamples (default 10000)")
    ap.add_argument("--level", type=float, default=0.95, help="confidence level (default 0.95)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the resampling (default 0)")
    args = ap.parse_args()
    if args.resamples < 1 or not 0.0 < args.level < 1.0:
        sys.exit("compare-cv: --resamples must be positive and --level in (0, 1)")
    if args.reports and (args.a or args.b):
        sys.exit("compare-cv: give either two reports or --a and --b, not both")
    if args.reports:
        if len(args.reports) != 2:
            sys.exit(f"compare-cv: two reports to compare, got {len(args.reports)}")
        paths_a, paths_b = [args.reports[0]], [args.reports[1]]
    elif args.a and args.b:
        paths_a, paths_b = args.a, args.b
    else:
        sys.exit("compare-cv: give two reports, or --a and --b (see --help)")
    group_a, group_b = [load(p) for p in paths_a], [load(p) for p in paths_b]
    every = group_a + group_b
    datasets = {r["dataset"] for r in every}
    if len(datasets) != 1:
        sys.exit(f"compare-cv: the reports are of different datasets ({', '.join(sorted(map(str, datasets)))})")
    keys = sorted(every[0]["cv"])
    for r in every[1:]:
        if sorted(r["cv"]) != keys:
            sys.exit(
                f"compare-cv: the reports cover different instances ({every[0]['path']}: {len(keys)}, "
                f"{r['path']}: {len(r['cv'])})"
            )
    n = len(keys)
    # Per report, its CV per instance in one order.
    cv_a = [[r["cv"][k] for k in keys] for r in group_a]
    cv_b = [[r["cv"][k] for k in keys] for r in group_b]
    rng = random.Random(args.seed)
    diffs = []
    for _ in range(args.resamples):
        rows = [rng.randrange(n) for _ in range(n)]
        # One seed per draw within each group (the seeds too are a sample of the recipe).
        pick_a = [cv_a[rng.randrange(len(cv_a))] for _ in cv_a] if len(cv_a) > 1 else cv_a
        pick_b = [cv_b[rng.randrange(len(cv_b))] for _ in cv_b] if len(cv_b) > 1 else cv_b
        diffs.append(mean(mean(c[i] for i in rows) for c in pick_b) - mean(mean(c[i] for i in rows) for c in pick_a))
    diffs.sort()
    lo = diffs[int((1.0 - args.level) / 2.0 * (args.resamples - 1))]
    hi = diffs[int((1.0 + args.level) / 2.0 * (args.resamples - 1))]
    mean_a, mean_b = mean(mean(c) for c in cv_a), mean(mean(c) for c in cv_b)
    print(f"{n} instances of {every[0]['dataset']}")
    for label, group, cvs in (("A", group_a, cv_a), ("B", group_b, cv_b)):
        for r, c in zip(group, cvs):
            print(f"{label} {r['model']}: mean CV {mean(c):.4f}%")
    if len(cv_a) == 1 and len(cv_b) == 1:
        d = [b - a for a, b in zip(cv_a[0], cv_b[0])]
        more = sum(1 for x in d if x > 1e-12)
        fewer = sum(1 for x in d if x < -1e-12)
        print(f"B violates more rows than A on {more} instances, fewer on {fewer}, as many on {n - more - fewer}")
        kind = "paired bootstrap interval"
    else:
        print(f"group means: A {mean_a:.4f}% ({len(cv_a)} seeds), B {mean_b:.4f}% ({len(cv_b)} seeds)")
        kind = "bootstrap interval over seeds and instances"
    print(f"B - A: {mean_b - mean_a:+.4f} points, {args.level:.0%} {kind} [{lo:+.4f}, {hi:+.4f}]")
    if lo > 0.0 or hi < 0.0:
        print("the interval excludes 0: " + ("B violates more" if lo > 0.0 else "B violates less"))
    else:
        print("the interval includes 0: no difference shown")


if __name__ == "__main__":
    main()
