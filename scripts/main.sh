#!/usr/bin/env bash
# The main job on a fresh machine: set up (scripts/setup.sh), then run the online
# pipeline (simulator, predictor, solver over iceoryx2, two cores) on the rover with a
# new goal every 10 cycles, the same in every phase: the cold start, the shift baseline,
# the shipped TOAST model trained with closed-loop data (scripts/dagger.sh), and the
# selecting predictor over it (the best of the model's prediction, the shift and the
# shifted controls' rollout by merit) and the portfolio over it (race: the solver races
# the model's prediction against its own shift on the two cores; the first to converge
# answers), swapping only the predictor, scenario by scenario
# (--interleave: every phase meets the same drift of the machine). Prints the per-stage
# latency table, the A/B table, and the same split into steady, event and start cycles;
# outputs in out/ab-rover (ab.sh's default: records, histograms, tables). About 4
# minutes after the set-up on 2 cores.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib-cli.sh"   # --help: the header above
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
scripts/setup.sh
MODEL=models/rover-ff-lagrangian-mse-dagger2
scripts/ab.sh --problem rover --cycles 40 --events goal=10 --interleave shift "$MODEL" "select:$MODEL" "race:$MODEL"
