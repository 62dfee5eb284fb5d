#!/usr/bin/env python3
"""Runs the containers' commands of scripts/k8s/dataset-job.yaml on this machine, as the
Kubernetes Job controller would start them, without Kubernetes or a container: each index
of the indexed Job one after the other with JOB_COMPLETION_INDEX set, then the merge Job.

    python3 scripts/k8s/run-by-hand.py scripts/k8s/dataset-job.yaml \\
        --env TOAST_BIN=target/release --env WORKDIR=out/k8s --env SAMPLES=200

The command is the manifest's own (command + args, run by bash); its environment is the
manifest's `env`, a resourceFieldRef on limits.cpu resolved to the container's CPU limit
(divided by the divisor, rounded up, as the kubelet does), and --env NAME=VALUE overrides
(paths that exist only in the image, a smaller dataset). Checks on the way that the Job is
Indexed and that its SHARDS equals spec.completions. Exit 1 if a command fails.
"""

import argparse
import math
import os
import subprocess
import sys

import yaml


def cpu(quantity: str) -> float:
    q = str(quantity)
    return float(q[:-1]) / 1000 if q.endswith("m") else float(q)


def container_env(container: dict, overrides: dict) -> dict:
    env = {}
    for e in container.get("env", []):
        if "value" in e:
            env[e["name"]] = str(e["value"])
        elif "resourceFieldRef" in (e.get("valueFrom") or {}):
            ref = e["valueFrom"]["resourceFieldRef"]
            kind, what = ref["resource"].split(".")
            value = container["resources"][kind][what]
            env[e["name"]] = str(math.ceil(cpu(value) / cpu(ref.get("divisor", "1"))))
        else:
            sys.exit(f"run-by-hand: env {e['name']}: only value and resourceFieldRef are resolved here")
    env.update(overrides)
    return env


def run(container: dict, env: dict, label: str) -> None:
    argv = container["command"] + container.get("args", [])
    print(f"run-by-hand: {label}: {' '.join(argv[:2])} <the manifest's script>, "
          + ", ".join(f"{k}={v}" for k, v in sorted(env.items()) if k != "PATH"), flush=True)
    full = dict(os.environ)
    full.update(env)
    result = subprocess.run(argv, env=full)
    if result.returncode != 0:
        sys.exit(f"run-by-hand: {label} exited with {result.returncode}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("manifest")
    ap.add_argument("--env", action="append", default=[], metavar="NAME=VALUE", help="override a variable (repeatable)")
    args = ap.parse_args()
    overrides = {}
    for kv in args.env:
        name, sep, value = kv.partition("=")
        if not sep:
            sys.exit(f"run-by-hand: --env {kv}: write NAME=VALUE")
        overrides[name] = value
    with open(args.manifest) as f:
        docs = [d for d in yaml.safe_load_all(f) if d]
    jobs = [d for d in docs if d.get("kind") == "Job"]
    indexed = [j for j in jobs if j["spec"].get("completionMode") == "Indexed"]
    others = [j for j in jobs if j["spec"].get("completionMode") != "Indexed"]
    if len(indexed) != 1:
        sys.exit(f"run-by-hand: expected one indexed Job, found {len(indexed)}")
    job = indexed[0]
    spec = job["spec"]
    (container,) = spec["template"]["spec"]["containers"]
    env = container_env(container, overrides)
    completions = int(spec["completions"])
    if int(env.get("SHARDS", -1)) != completions:
        sys.exit(f"run-by-hand: SHARDS={env.get('SHARDS')} but spec.completions={completions}")
    print(f"run-by-hand: Job {job['metadata']['name']}: Indexed, {completions} completions, "
          f"parallelism {spec.get('parallelism')}, backoffLimitPerIndex {spec.get('backoffLimitPerIndex')}")
    for k in range(completions):
        run(container, {**env, "JOB_COMPLETION_INDEX": str(k)}, f"{job['metadata']['name']} index {k}")
    for other in others:
        (c,) = other["spec"]["template"]["spec"]["containers"]
        run(c, container_env(c, overrides), f"Job {other['metadata']['name']}")
    print("run-by-hand: every command of the manifest ran and exited 0")


if __name__ == "__main__":
    main()
