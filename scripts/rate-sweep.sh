#!/usr/bin/env bash
# The MPC rate each warm start sustains on this machine: the main job's A/B run
# (scripts/ab.sh, phases interleaved scenario by scenario) repeated at rising loop rates,
# each solve's budget following the period, and per phase the highest rate at which at
# most --max-miss percent of its cycles went without a new answer (the plant moved on
# the rest of its last plan or stopped), every lower rate of the grid passing too.
#
#   scripts/rate-sweep.sh [--rates 20,28,40,...] [--max-miss 0.1] [--min-cycles 1000]
#                         [--problem rover] [--scenarios N] [--cycles 40] [--events goal=10]
#                         [--seed S] [--out DIR] [--cores 0,1] [--spin | --spin-us US] [A B ...]
#
# Phases: A B ... as in ab.sh (default the main job's: shift, the shipped model, select
# and race over it; a cold phase is always run). --scenarios defaults to enough for
# --min-cycles cycles a phase (a 0.1% bar needs at least 1000). A phase that failed the
# bar at two rates of the grid in a row is left out of the higher ones (its rate is
# found); the cold phase always runs. Outputs in DIR (default out/rate-sweep-<problem>):
# rate-<HZ>/ (each ab.sh run), sweep.json (per rate and phase: cycles, without a new
# answer, ran out of budget, late), sweep.md (the table, with each phase's rate against
# the shift's and the cold start's), sweep.txt (commit, load, arguments, times). One run
# of the default grid on the rover takes about 20 minutes; run it on a quiet machine.
set -euo pipefail
USAGE="scripts/rate-sweep.sh [--rates LIST] [--max-miss PERCENT] [--min-cycles N] [--problem NAME] [--scenarios N] [--cycles N] [--events LIST] [--seed S] [--out DIR] [--cores 0,1] [--spin | --spin-us US] [A B ...]"
source "$(dirname "${BASH_SOURCE[0]}")/lib-pipeline.sh"
RATES=20,28,40,56,80,113,160,226,320
MAX_MISS=0.1 MIN_CYCLES=1000 PHASES=() CYCLES=40 EVENTS=goal=10 SCENARIOS=""
while (($#)); do
  common_option "$@"
  if ((TAKEN)); then shift "$TAKEN"; continue; fi
  case "$1" in
    --rates) need "$@"; RATES=$2; shift 2 ;;
    --max-miss) need "$@"; MAX_MISS=$2; shift 2 ;;
    --min-cycles) need "$@"; MIN_CYCLES=$2; shift 2 ;;
    -h | --help) sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) usage_error "unknown option $1 (see --help)" ;;
    *) PHASES+=("$1"); shift ;;
  esac
done
[[ $RATES =~ ^[0-9]+([.][0-9]+)?(,[0-9]+([.][0-9]+)?)*$ ]] || usage_error "--rates takes rates in Hz separated by commas ($RATES)"
[[ $MAX_MISS =~ ^[0-9]+([.][0-9]+)?$ ]] || usage_error "--max-miss takes a percentage ($MAX_MISS)"
[[ $MIN_CYCLES =~ ^[1-9][0-9]*$ ]] || usage_error "--min-cycles takes a positive count ($MIN_CYCLES)"
[[ $CYCLES =~ ^[1-9][0-9]*$ ]] || usage_error "--cycles takes a positive count ($CYCLES)"
if ((${#PHASES[@]} == 0)); then
  MODEL=models/rover-ff-lagrangian-mse-dagger2
  PHASES=(shift "$MODEL" "select:$MODEL" "race:$MODEL")
fi
# Enough scenarios for MIN_CYCLES cycles a phase (a scenario may end early at its goal:
# the counts are reported as run).
[[ -n $SCENARIOS ]] || SCENARIOS=$(((MIN_CYCLES + CYCLES - 1) / CYCLES))
if [[ -n $OUT ]]; then fresh_out "$OUT"; else fresh_out "$ROOT/out/rate-sweep-$PROBLEM" --or-next; fi
OUT=$FRESH_OUT
echo "rate sweep: $PROBLEM, rates $RATES Hz, phases cold ${PHASES[*]}, $SCENARIOS scenarios x <= $CYCLES cycles, events $EVENTS, bar $MAX_MISS% of cycles without a new answer; $(date -u '+%F %T UTC'), cores $CORES of $(nproc) ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)); outputs in $OUT"
{
  echo "started $(date -u '+%F %T UTC')"
  echo "commit $(git -C "$ROOT" rev-parse HEAD 2>/dev/null || echo unknown)"
  echo "cores $CORES of $(nproc); load $(cut -d' ' -f1-3 /proc/loadavg)"
  echo "args --rates $RATES --max-miss $MAX_MISS --problem $PROBLEM --scenarios $SCENARIOS --cycles $CYCLES --events $EVENTS --seed $SEED ${PHASES[*]}"
} > "$OUT/sweep.txt"

declare -A FAILS=()
IFS=, read -r -a GRID <<< "$RATES"
for rate in "${GRID[@]}"; do
  run=()
  for p in "${PHASES[@]}"; do
    ((${FAILS[$p]:-0} >= 2)) || run+=("$p")
  done
  ((${#run[@]})) || { echo "every phase has its rate: stopping at $rate Hz"; break; }
  echo "== $rate Hz: cold ${run[*]}"
  # ab.sh's own tables go to its log; the sweep's summary is the table below.
  if ! "$ROOT/scripts/ab.sh" --problem "$PROBLEM" --scenarios "$SCENARIOS" --cycles "$CYCLES" --seed "$SEED" \
    --events "$EVENTS" --cores "$CORES" --warm-deadline-ms "$DEADLINE" $SPIN "${SETS[@]}" --rate "$rate" --interleave \
    --out "$OUT/rate-$rate" "${run[@]}" > "$OUT/rate-$rate.log" 2>&1; then
    echo "ab.sh failed at $rate Hz: $OUT/rate-$rate.log" >&2
    tail -5 "$OUT/rate-$rate.log" >&2
    exit 1
  fi
  # Which phases failed the bar at this rate (for leaving them out two failures on).
  printf '%s\n' cold "${run[@]}" > "$OUT/rate-$rate/phases.txt"
  # Phase 0 is ab.sh's cold phase, phase k the k-th of this rate's list.
  while read -r k verdict; do
    ((k >= 1)) || continue
    p=${run[$((k - 1))]}
    if [[ $verdict == fail ]]; then FAILS[$p]=$((${FAILS[$p]:-0} + 1)); else FAILS[$p]=0; fi
  done < <(python3 "$ROOT/scripts/rate-sweep.py" verdicts "$OUT/rate-$rate/phases.json" "$MAX_MISS")
done
echo "finished $(date -u '+%F %T UTC')" >> "$OUT/sweep.txt"
python3 "$ROOT/scripts/rate-sweep.py" summary "$OUT" "$MAX_MISS"
