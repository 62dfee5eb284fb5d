#!/usr/bin/env python3
"""The tables of scripts/rate-sweep.sh (standard library only).

    rate-sweep.py verdicts PHASES_JSON MAX_MISS   # one line a phase: index, pass|fail
    rate-sweep.py summary OUT MAX_MISS            # OUT/sweep.json, OUT/sweep.md, printed

A cycle "without a new answer" is one whose plant moved on the rest of its last plan or
stopped (the report's `missed`): the solver's answer did not converge within the cycle,
or came after the deadline, or there was none.
"""
import json
import os
import re
import sys


def fail(msg):
    print(f"rate-sweep.py: {msg}", file=sys.stderr)
    sys.exit(2)


def load_phases(path, names=None):
    """A report's phases; named by `names` (the sweep's phase list) where given, else
    by the predictors that answered (none, where nothing answered)."""
    try:
        with open(path) as f:
            phases = json.load(f)
        return [
            {
                "name": names[k] if names and k < len(names) else "+".join(p["predictors"]) or "(none)",
                "cycles": int(p["cycles"]),
                "missed": int(p["missed"]),
                "timed_out": int(p["timed_out"]),
                "late": int(p["late"]),
                "cycle_ms_p50": float(p["cycle_ms"]["p50"]),
                "ipopt_ms_mean": float(p["ipopt_ms"]["mean"]),
            }
            for k, p in enumerate(phases)
        ]
    except (OSError, ValueError, KeyError, TypeError) as e:
        fail(f"{path}: not a report's phases.json ({e})")


def share(p):
    return 100.0 * p["missed"] / p["cycles"] if p["cycles"] else 100.0


def passes(p, max_miss):
    return p["cycles"] > 0 and share(p) <= max_miss


def verdicts(path, max_miss):
    for k, p in enumerate(load_phases(path)):
        print(k, "pass" if passes(p, max_miss) else "fail")


def fmt_rate(r):
    return f"{r:g}"


def summary(out, max_miss):
    runs = []
    for entry in os.listdir(out):
        m = re.fullmatch(r"rate-([0-9]+(?:\.[0-9]+)?)", entry)
        path = os.path.join(out, entry, "phases.json")
        if m and os.path.isfile(path):
            listed = os.path.join(out, entry, "phases.txt")
            try:
                with open(listed) as f:
                    names = [line.strip() for line in f if line.strip()]
            except OSError:
                names = None
            runs.append((float(m.group(1)), load_phases(path, names)))
    if not runs:
        fail(f"{out}: no rate-*/phases.json (did the sweep run?)")
    runs.sort(key=lambda r: r[0])
    rates = [r for r, _ in runs]
    names = []
    for _, phases in runs:
        for p in phases:
            if p["name"] not in names:
                names.append(p["name"])
    # The sustained rate: the highest of the grid at which the phase passed, every lower
    # rate passing too (a phase left out of a rate had failed below it).
    sustained = {}
    for name in names:
        best = None
        for rate, phases in runs:
            p = next((q for q in phases if q["name"] == name), None)
            if p is None or not passes(p, max_miss):
                break
            best = rate
        sustained[name] = best
    doc = {
        "max_miss_percent": max_miss,
        "rates_hz": rates,
        "runs": [{"rate_hz": r, "phases": ph} for r, ph in runs],
        "sustained_hz": sustained,
    }
    with open(os.path.join(out, "sweep.json"), "w") as f:
        json.dump(doc, f, indent=1)
    lines = [
        f"Cycles without a new answer (% of the phase's cycles; bar {max_miss:g}%), by loop rate:",
        "",
        "| phase | " + " | ".join(f"{fmt_rate(r)} Hz" for r in rates) + " | sustained |",
        "|---|" + "---|" * (len(rates) + 1),
    ]
    for name in names:
        cells = []
        for _, phases in runs:
            p = next((q for q in phases if q["name"] == name), None)
            cells.append("-" if p is None else f"{share(p):.2f} ({p['missed']}/{p['cycles']})")
        s = sustained[name]
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {'below ' + fmt_rate(rates[0]) if s is None else fmt_rate(s)} Hz |")
    lines.append("")
    lines.append(
        "sustained: the highest rate of the grid at which the phase stayed within the bar, every lower rate "
        "too; '-': left out after failing at two rates in a row"
    )
    base = {n: sustained[n] for n in ("cold", "shift")}
    for name in names:
        if name in base or sustained[name] is None:
            continue
        for b, r in base.items():
            if r:
                lines.append(f"{name} / {b}: {sustained[name] / r:.2f}x the rate")
    text = "\n".join(lines) + "\n"
    with open(os.path.join(out, "sweep.md"), "w") as f:
        f.write(text)
    print(text, end="")


def main(argv):
    if len(argv) != 4 or argv[1] not in ("verdicts", "summary"):
        fail("usage: rate-sweep.py verdicts PHASES_JSON MAX_MISS | summary OUT MAX_MISS")
    try:
        max_miss = float(argv[3])
    except ValueError:
        fail(f"MAX_MISS is a percentage ({argv[3]})")
    (verdicts if argv[1] == "verdicts" else summary)(argv[2], max_miss)


if __name__ == "__main__":
    main(sys.argv)
