#!/usr/bin/env bash
# The main job on a fresh machine: set up (scripts/setup.sh), then run the online
# pipeline (simulator, predictor, solver over iceoryx2, two cores) on the rover with the
# cold start, the shift baseline and the shipped TOAST model, swapping only the
# predictor, and print the per-stage latency and A/B tables.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
scripts/setup.sh
scripts/ab.sh --problem rover shift models/rover-ff-lagrangian-mse
