#!/usr/bin/env bash
# A/B-compare predictors on the same seeded scenarios, swapping only the predictor
# process while the simulator and the solver keep running.
#
#   scripts/ab.sh [--problem NAME] [--scenarios N] [--cycles N] [--seed S]
#                 [--out DIR] [--cores 0,1] [--spin | --spin-us US] [--warm-deadline-ms MS] [--set NAME=VALUE]
#                 [--events goal=10,obstacle=0,...] [--rate HZ] [--interleave] A B [C ...]
#
# Each of A, B, ... is `cold`, `shift`, a model stem (models/rover-lstm-lagrangian-mse;
# an ONNX model's stem, NAME.json or NAME.onnx alike: docs/onnx.md),
# `select:STEM`, the selecting predictor over that model (the best by merit of the
# model's prediction, the shift, the shifted controls' rollout and, for pdg, the re-timed
# plan), or `race:STEM`, the portfolio (the solver races the model's prediction against
# its own shift on the two cores; the first to converge answers), or `race-select:STEM`
# (the race's warm start is the selection's best but the shift). --cycles: per scenario at most (default one horizon, N-1 cycles: rover 60, pdg
# 20). --events: scenario events every K cycles, the same in every phase
# (toast-simulator run --help). The
# scenarios start from the first N draws of the seed whose SPEC cold solve converges
# (OUT/starts, written by toast-solver sample --feasible).
# A `cold` phase runs first unless listed: the speedups are against it. Phase k runs the
# whole scenario set with predictor k; between phases the predictor is stopped and the
# next one started, and the simulator waits for it. --interleave runs the phases scenario
# by scenario instead (scenario 0 with every predictor, then scenario 1, ...), so that the
# machine's drift during the run falls on every phase alike. Prints the per-stage latency table,
# the A/B table and its split into steady, event and start cycles; outputs in DIR
# (default out/ab-<problem>). --rate paces the loop at HZ cycles a second, each solve's
# budget then following the period, but for a scenario's first cycle, which may take 5 s
# (a controller computes its first plan before it engages; default: as fast as the loop
# goes, a 5 s budget; scripts/rate-sweep.sh sweeps the rate). LINEAR_SOLVER=mumps in the environment runs the solver
# with IPOPT's MUMPS instead of the default faer.
set -euo pipefail
USAGE="scripts/ab.sh [--problem NAME] [--scenarios N] [--cycles N] [--seed S] [--out DIR] [--cores 0,1] [--spin | --spin-us US] [--warm-deadline-ms MS] [--set NAME=VALUE] [--events LIST] [--rate HZ] [--interleave] A B [C ...]"
source "$(dirname "${BASH_SOURCE[0]}")/lib-pipeline.sh"

PREDICTORS=()
INTERLEAVE=""
RATE=""
while (($#)); do
  common_option "$@"
  if ((TAKEN)); then shift "$TAKEN"; continue; fi
  case "$1" in
    -h | --help) sed -n '2,28p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    --interleave) INTERLEAVE=--interleave; shift ;;
    --rate)
      need "$@"
      [[ $2 =~ ^[0-9]+([.][0-9]+)?$ ]] || usage_error "--rate takes cycles a second ($2)"
      RATE=$2; shift 2 ;;
    -*) usage_error "unknown option $1 (see --help)" ;;
    *) PREDICTORS+=("$1"); shift ;;
  esac
done
if ((${#PREDICTORS[@]} < 1)); then
  usage_error "give the predictors to compare (cold, shift or model stems)"
fi
for p in "${PREDICTORS[@]}"; do
  stem=${p#select:}
  stem=${stem#race-select:}
  stem=${stem#race:}
  stem=${stem%.onnx}
  stem=${stem%.json}
  if [[ $p != cold && $p != shift && ! -e "$stem.json" ]]; then
    echo "$p: neither a baseline (cold, shift) nor a model ($stem.json is missing)" >&2
    exit 2
  fi
done
[[ " ${PREDICTORS[*]} " == *" cold "* ]] || PREDICTORS=(cold "${PREDICTORS[@]}")
if [[ -n $OUT ]]; then fresh_out "$OUT"; else fresh_out "$ROOT/out/ab-$PROBLEM" --or-next; fi
OUT=$FRESH_OUT
PREFIX="toast-ab-$$"
N=${#PREDICTORS[@]}
echo "toast-rt A/B: $PROBLEM, phases: ${PREDICTORS[*]}; $SCENARIOS scenarios x <= ${CYCLES:-one horizon of} cycles each, events $EVENTS, ${RATE:+at $RATE Hz, }cores $CORES ($(nproc) online), outputs in $OUT"

make_starts
start_solver

# Rounds: each phase over all scenarios in turn, or (--interleave) scenario by scenario,
# each in every phase: the simulator's own order and marker names (`toast-simulator rounds`).
ROUNDS=$("$BIN/toast-simulator" rounds --phases "$N" --scenarios "$SCENARIOS" $INTERLEAVE)
while read -r R k first _ stem; do
  p=${PREDICTORS[$k]}
  TAG=$k
  [ -n "$INTERLEAVE" ] && TAG=$k-s$first
  start_predictor "$p" "$OUT/predictor-$TAG" "$OUT/predictor-$TAG.log"
  if ((R == 0)); then
    taskset -c "$CORES" "$BIN/toast-simulator" run --problem "$PROBLEM" --prefix "$PREFIX" --run "$RUN" --exit-with-parent \
      --scenarios "$SCENARIOS" ${CYCLES:+--cycles "$CYCLES"} --seed "$SEED" --out "$OUT" --phases "$N" $SPIN \
      --events "$EVENTS" --starts "$OUT/starts" "${SETS[@]}" $INTERLEAVE ${RATE:+--rate "$RATE" --start-deadline-ms 5000} \
      2>"$OUT/simulator.log" >/dev/null </dev/null 9>&- &
    SIM=$!
    PIDS+=("$SIM")
  else
    touch "$OUT/$stem.go"
  fi
  echo "phase $k: $p${INTERLEAVE:+ (scenario $first)}"
  wait_for_file "$OUT/$stem.done" "$SIM" 3600
  stop "$PRED"
done <<< "$ROUNDS"
wait "$SIM"
stop "$SOLVER"
# The predictor's summary of the last phase stands for the predictor row of the stage table.
cp "$OUT/predictor-$TAG/predictor-summary.json" "$OUT/predictor-summary.json"
echo
"$BIN/toast-simulator" report --dir "$OUT" --problem "$PROBLEM" --json "$OUT/phases.json" --plot "$OUT/latency.png"
