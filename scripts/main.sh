#!/usr/bin/env bash
# The main job on a fresh machine: set up (scripts/setup.sh), then run the online
# pipeline (simulator, predictor, solver over iceoryx2, two cores) on the rover with the
# shift baseline, printing the per-stage latency and IPOPT tables.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
scripts/setup.sh
scripts/run.sh --problem rover --predictor shift
