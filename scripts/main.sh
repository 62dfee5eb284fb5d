#!/usr/bin/env bash
# The main job on a fresh machine: set up (scripts/setup.sh), then benchmark IPOPT on
# 40 sampled instances of each problem, cold and warm-started from the optimum.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
scripts/setup.sh
for problem in rover pdg; do
  target/release/toast-solver bench --problem "$problem" --count 40 --seed 0 --warm-from-optimum
  echo
done
