#!/usr/bin/env bash
# Launch the toast-rt pipeline (solver, predictor, simulator as separate processes over
# iceoryx2), pinned to at most two cores, run seeded scenarios, print one summary.
#
#   scripts/run.sh [--problem NAME] [--predictor shift|cold|MODEL_STEM|select:STEM|race:STEM|race-select:STEM]
#                  [--scenarios N] [--cycles N] [--seed S] [--out DIR] [--cores 0,1]
#                  [--spin | --spin-us US] [--warm-deadline-ms MS] [--set NAME=VALUE] [--events goal=10,...]
#                  [-- more toast-simulator run flags]
#
# --cycles: per scenario at most (default one horizon, N-1 cycles: rover 60, pdg 20).
# --spin: every process polls for its messages (lowest latency, a core each); --spin-us US:
# each polls at most US microseconds before it blocks (default: block at once).
# Outputs in DIR (default out/run-<problem>-<predictor>): records.jsonl (one line per
# MPC cycle), *.hgrm (HdrHistogram percentile distributions per stage and process),
# *-summary.json, phases.json, and each process's log.
set -euo pipefail
USAGE="scripts/run.sh [--problem NAME] [--predictor shift|cold|MODEL_STEM|select:STEM|race:STEM|race-select:STEM] [--scenarios N] [--cycles N] [--seed S] [--out DIR] [--cores 0,1] [--spin | --spin-us US] [--warm-deadline-ms MS] [--set NAME=VALUE] [--events LIST] [-- toast-simulator run flags]"
source "$(dirname "${BASH_SOURCE[0]}")/lib-pipeline.sh"

PREDICTOR=shift
EXTRA=()
while (($#)); do
  common_option "$@"
  if ((TAKEN)); then shift "$TAKEN"; continue; fi
  case "$1" in
    --predictor) need "$@"; PREDICTOR=$2; shift 2 ;;
    --) shift; EXTRA=("$@"); break ;;
    -h | --help) sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) usage_error "unknown argument $1 (see --help)" ;;
  esac
done
NAME=$(basename "${PREDICTOR#*:}")
[[ $PREDICTOR == select:* ]] && NAME=select-$NAME
[[ $PREDICTOR == race:* ]] && NAME=race-$NAME
[[ $PREDICTOR == race-select:* ]] && NAME=race-select-$NAME
if [[ -n $OUT ]]; then fresh_out "$OUT"; else fresh_out "$ROOT/out/run-$PROBLEM-$NAME" --or-next; fi
OUT=$FRESH_OUT
PREFIX="toast-run-$$"
echo "toast-rt pipeline: $PROBLEM, predictor $PREDICTOR, $SCENARIOS scenarios x <= ${CYCLES:-one horizon of} cycles, cores $CORES ($(nproc) online), outputs in $OUT"

make_starts
start_solver
start_predictor "$PREDICTOR" "$OUT" "$OUT/predictor.log"

taskset -c "$CORES" "$BIN/toast-simulator" run --problem "$PROBLEM" --prefix "$PREFIX" --run "$RUN" --exit-with-parent --scenarios "$SCENARIOS" \
  ${CYCLES:+--cycles "$CYCLES"} --seed "$SEED" --out "$OUT" --events "$EVENTS" --starts "$OUT/starts" "${SETS[@]}" $SPIN "${EXTRA[@]}" 2>"$OUT/simulator.log" >/dev/null 9>&- &
SIM=$!
PIDS+=("$SIM")
wait "$SIM"
stop "$PRED" "$SOLVER"
echo
"$BIN/toast-simulator" report --dir "$OUT" --problem "$PROBLEM" --json "$OUT/phases.json" --plot "$OUT/latency.png"
echo
echo "records: $OUT/records.jsonl; histograms: $OUT/*.hgrm; summaries: $OUT/*-summary.json"
