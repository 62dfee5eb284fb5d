#!/usr/bin/env python3
"""Checks that two datasets hold the same records: every tensor of every record equal,
bit for bit (NaN where the other has NaN), but `solve_time_s`, which is a timing.

    python3 scripts/slurm/compare-datasets.py DATA_A DATA_B [--skip solve_time_s]

Made for a sharded run (a Slurm array and its merge) against a single-machine run of the
same settings: records are matched by sample index, whatever the shards and chunks; the
dataset.json settings, row layout, split and status names must agree too (the shard
count need not). Prints what it compared; exit 0 when everything is equal, 1 on any
difference, 2 when a dataset cannot be read. Needs `pip install safetensors numpy`.
"""

import argparse
import glob
import json
import sys
from pathlib import Path

import numpy as np
from safetensors.numpy import load_file


def load(d: Path):
    try:
        meta = json.loads((d / "dataset.json").read_text())
    except (OSError, json.JSONDecodeError) as e:
        sys.exit(f"compare-datasets: {d}: no readable dataset.json ({e})")
    files = sorted(glob.glob(str(d / "chunk-*.safetensors")))
    if not files:
        sys.exit(f"compare-datasets: {d}: no chunk files")
    chunks = [load_file(f) for f in files]
    names = set(chunks[0])
    if any(set(c) != names for c in chunks):
        sys.exit(f"compare-datasets: {d}: chunks with different tensors")
    data = {k: np.concatenate([c[k] for c in chunks]) for k in sorted(names)}
    order = np.argsort(data["index"], kind="stable")
    return meta, {k: v[order] for k, v in data.items()}, len(files)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--skip", action="append", metavar="TENSOR", help="a tensor not compared (repeatable; default solve_time_s)")
    args = ap.parse_args()
    args.skip = args.skip or ["solve_time_s"]
    (ma, a, fa), (mb, b, fb) = load(Path(args.a)), load(Path(args.b))
    ok = True

    def say(good: bool, line: str):
        nonlocal ok
        ok &= good
        print(f"  {'same' if good else 'DIFFERENT'}: {line}")

    print(f"compare-datasets: {args.a} ({fa} chunks, shards {ma['shards']} of {ma['shard_count']}) "
          f"against {args.b} ({fb} chunks, shards {mb['shards']} of {mb['shard_count']})")
    for key in ["settings", "layout", "split", "status_codes", "relabeled"]:
        say(ma.get(key) == mb.get(key), f"dataset.json {key}")
    say(set(a) == set(b), f"tensor names {sorted(a)}")
    n = len(a["index"])
    same_records = n == len(b["index"]) and np.array_equal(a["index"], b["index"])
    say(same_records, f"{n} records, the same sample indices")
    if not same_records or set(a) != set(b):
        print("compare-datasets: the datasets differ (records or tensors not comparable)")
        return 1
    for k in sorted(a):
        x, y = a[k], b[k]
        if k in args.skip:
            print(f"  skipped: {k} {list(x.shape)} {x.dtype}")
            continue
        if x.dtype != y.dtype or x.shape != y.shape:
            say(False, f"{k}: {x.dtype} {list(x.shape)} against {y.dtype} {list(y.shape)}")
            continue
        if np.issubdtype(x.dtype, np.floating):
            # Bit for bit: equal values, NaN in the same places.
            same = np.array_equal(x, y, equal_nan=True) and np.array_equal(np.signbit(x), np.signbit(y))
            finite = np.isfinite(x) & np.isfinite(y)
            worst = float(np.max(np.abs(x[finite] - y[finite]))) if finite.any() else 0.0
            say(same, f"{k} {list(x.shape)} {x.dtype}, {int(np.isnan(x).sum())} NaN, max |difference| {worst:.3g}")
        else:
            say(np.array_equal(x, y), f"{k} {list(x.shape)} {x.dtype}")
    print("compare-datasets: " + ("every compared tensor is equal" if ok else "the datasets differ"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
