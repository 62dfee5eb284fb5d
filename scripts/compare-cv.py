#!/usr/bin/env python3
"""Paired comparison of two models' constraint violation (CV) on the same test instances.

Reads the per-instance CV of two `toast-lab eval` reports (DIR/eval.json, or the JSON
file itself) made on the same dataset, and prints the mean CV of each, how many
instances each violates more rows on, and a paired bootstrap confidence interval of
the mean difference (B - A, in percentage points). Why: the CV means of two losses can
differ by a single violated row; the interval says whether a difference is one.

    python3 scripts/compare-cv.py models/rover-lstm-mse.eval models/rover-lstm-lagrangian-mse.eval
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("a", help="first eval report (directory or eval.json)")
    ap.add_argument("b", help="second eval report, compared as B - A")
    ap.add_argument("--resamples", type=int, default=10_000, help="bootstrap resamples (default 10000)")
    ap.add_argument("--level", type=float, default=0.95, help="confidence level (default 0.95)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the resampling (default 0)")
    args = ap.parse_args()
    if args.resamples < 1 or not 0.0 < args.level < 1.0:
        sys.exit("compare-cv: --resamples must be positive and --level in (0, 1)")
    a, b = load(args.a), load(args.b)
    if a["dataset"] != b["dataset"]:
        sys.exit(f"compare-cv: the reports are of different datasets ({a['dataset']} and {b['dataset']})")
    common = sorted(set(a["cv"]) & set(b["cv"]))
    if len(common) != len(a["cv"]) or len(common) != len(b["cv"]):
        sys.exit(f"compare-cv: the reports cover different instances ({len(a['cv'])} and {len(b['cv'])}, {len(common)} shared)")
    d = [b["cv"][k] - a["cv"][k] for k in common]
    n = len(d)
    rng = random.Random(args.seed)
    means = sorted(sum(d[rng.randrange(n)] for _ in range(n)) / n for _ in range(args.resamples))
    lo = means[int((1.0 - args.level) / 2.0 * (args.resamples - 1))]
    hi = means[int((1.0 + args.level) / 2.0 * (args.resamples - 1))]
    mean_a, mean_b = sum(a["cv"].values()) / n, sum(b["cv"].values()) / n
    print(f"{n} instances of {a['dataset']}")
    print(f"A {a['model']}: mean CV {mean_a:.4f}%")
    print(f"B {b['model']}: mean CV {mean_b:.4f}%")
    more = sum(1 for x in d if x > 1e-12)
    fewer = sum(1 for x in d if x < -1e-12)
    print(f"B violates more rows than A on {more} instances, fewer on {fewer}, as many on {n - more - fewer}")
    print(f"B - A: {mean_b - mean_a:+.4f} points, {args.level:.0%} paired bootstrap interval [{lo:+.4f}, {hi:+.4f}]")
    if lo > 0.0 or hi < 0.0:
        print("the interval excludes 0: " + ("B violates more" if lo > 0.0 else "B violates less"))
    else:
        print("the interval includes 0: no difference shown")


if __name__ == "__main__":
    main()
