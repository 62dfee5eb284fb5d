#!/usr/bin/env bash
# A soak of the pipeline: the three processes at a fixed rate for N minutes, every
# process's resident memory sampled from /proc/PID/status (VmRSS) every few seconds, and
# every cycle's record kept. Verifies no unexplained missed cycle (a miss is explained
# when IPOPT ran out of the cycle's time budget, or answered after the deadline: the
# problem was harder than the rate allows; unexplained is a cycle that got no answer at
# all) and every process's resident memory within 1 MB of its value after the first
# minute (--settle: the reference sample's time, for short runs in CI or tests).
#
#   scripts/soak.sh [--minutes 30] [--rate 10] [--predictor select:models/rover-ff-lagrangian-mse-dagger2]
#                   [--events goal=10] [--every 5] [--settle 60] [--problem rover] [--seed 0] [--out DIR]
#
# A short soak: scripts/soak.sh --minutes 1 --every 2 --settle 20 (about 70 s).
#
# The simulator runs scenario after scenario (each one horizon or to its goal) until the
# time is up, then is stopped with SIGTERM (so the run is marked INCOMPLETE: the soak
# ends it, not a fault). Outputs in DIR (default out/soak): rss.tsv (seconds, cycles, the
# three processes' VmRSS in kB), solver-memory.tsv (every cycle over which the solver's
# memory changed, with its seq and how it was answered: join with records.jsonl to name
# the solve that raised it), records.jsonl, the logs, summary.txt.
set -euo pipefail
USAGE="scripts/soak.sh [--minutes N] [--rate HZ] [--predictor P] [--events LIST] [--every S] [--settle S] [--problem NAME] [--seed S] [--out DIR]"
source "$(dirname "${BASH_SOURCE[0]}")/lib-pipeline.sh"
MINUTES=30 RATE=10 PREDICTOR=select:models/rover-ff-lagrangian-mse-dagger2 EVERY=5 SETTLE=60 EVENTS=goal=10
while (($#)); do
  common_option "$@"
  if ((TAKEN)); then shift "$TAKEN"; continue; fi
  case "$1" in
    --minutes) need "$@"; MINUTES=$2; shift 2 ;;
    --rate) need "$@"; RATE=$2; shift 2 ;;
    --predictor) need "$@"; PREDICTOR=$2; shift 2 ;;
    --every) need "$@"; EVERY=$2; shift 2 ;;
    --settle) need "$@"; SETTLE=$2; shift 2 ;;
    -h | --help) sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) usage_error "unknown argument $1 (see --help)" ;;
  esac
done
for v in "$MINUTES" "$EVERY" "$SETTLE" "$RATE"; do
  [[ $v =~ ^[0-9]+([.][0-9]+)?$ ]] || usage_error "--minutes, --every, --settle and --rate take a number ($v)"
done
[[ -x $BIN/toast-records ]] || { echo "$BIN/toast-records is missing: cargo build --release -p toast-faults" >&2; exit 2; }
if [[ -n $OUT ]]; then fresh_out "$OUT"; else fresh_out "$ROOT/out/soak" --or-next; fi
OUT=$FRESH_OUT
PREFIX="toast-soak-$$"
echo "soak: $PROBLEM at $RATE Hz for $MINUTES min, predictor $PREDICTOR, events $EVENTS, VmRSS every $EVERY s (reference at $SETTLE s), cores $CORES; $(date -u '+%F %T UTC'), $(nproc) cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)); outputs in $OUT"

MEMORY_TRACE=$OUT/solver-memory.tsv start_solver
start_predictor "$PREDICTOR" "$OUT" "$OUT/predictor.log"
taskset -c "$CORES" "$BIN/toast-simulator" run --problem "$PROBLEM" --prefix "$PREFIX" --run "$RUN" --exit-with-parent \
  --scenarios 1000000 --seed "$SEED" --rate "$RATE" --events "$EVENTS" --out "$OUT" "${SETS[@]}" $SPIN \
  2>"$OUT/simulator.log" >/dev/null 9>&- &
SIM=$!
PIDS+=("$SIM")

rss() { awk '/^VmRSS:/ { print $2 }' "/proc/$1/status" 2>/dev/null || echo 0; }
printf 'seconds\tcycles\tsimulator_kB\tpredictor_kB\tsolver_kB\n' >"$OUT/rss.tsv"
START=$(date +%s.%N)
END=$(awk -v s="$START" -v m="$MINUTES" 'BEGIN { printf "%.3f", s + 60 * m }')
while kill -0 "$SIM" 2>/dev/null; do
  NOW=$(date +%s.%N)
  awk -v n="$NOW" -v e="$END" 'BEGIN { exit !(n >= e) }' && break
  T=$(awk -v n="$NOW" -v s="$START" 'BEGIN { printf "%.1f", n - s }')
  C=0
  [[ -f $OUT/records.jsonl ]] && C=$(wc -l <"$OUT/records.jsonl")
  printf '%s\t%s\t%s\t%s\t%s\n' "$T" "$C" "$(rss "$SIM")" "$(rss "$PRED")" "$(rss "$SOLVER")" >>"$OUT/rss.tsv"
  sleep "$EVERY"
done
RAN=0
if kill -0 "$SIM" 2>/dev/null; then
  kill -TERM "$SIM"
  RAN=1
fi
wait "$SIM" || true
stop "$PRED" "$SOLVER"

{
  echo "soak: $PROBLEM at $RATE Hz, predictor $PREDICTOR, events $EVENTS; $(date -u '+%F %T UTC'), $(nproc) cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs))"
  if ((RAN)); then echo "ran the full $MINUTES min, then stopped the simulator (SIGTERM)"; else echo "FAIL: the simulator ended before $MINUTES min"; fi
  # Resident memory: the value of the first sample at or after 60 s, the last, and the
  # largest distance from it over every later sample.
  awk -F'\t' -v settle="$SETTLE" 'NR == 1 { next }
    { t[NR] = $1; for (k = 3; k <= 5; k++) v[NR, k] = $k; n = NR }
    END {
      split("simulator predictor solver", name, " ")
      for (r = 2; r <= n; r++) if (t[r] >= settle) { base = r; break }
      if (!base) { printf "FAIL: no sample after the first %s s\n", settle; exit }
      printf "resident memory (VmRSS), %d samples over %.0f s; reference: the sample at %.0f s\n", n - 1, t[n], t[base]
      bad = 0
      for (k = 3; k <= 5; k++) {
        d = 0
        for (r = base; r <= n; r++) { x = v[r, k] - v[base, k]; if (x < 0) x = -x; if (x > d) d = x }
        lo = v[2, k]
        printf "  %-10s first %7d kB, at 1 min %7d kB, last %7d kB: drift %+d kB, largest distance from the 1-min value %d kB (limit 1024) %s\n",
          name[k - 2], lo, v[base, k], v[n, k], v[n, k] - v[base, k], d, (d <= 1024 ? "ok" : "FAIL")
        if (d > 1024) bad = 1
      }
      if (bad) print "FAIL: resident memory moved by more than 1 MB"
    }' "$OUT/rss.tsv"
  echo "cycles:"
  "$BIN/toast-records" check "$OUT" --unexplained-at-most 0 || echo "FAIL: the records' check (exit $?)"
} | tee "$OUT/summary.txt"
echo
"$BIN/toast-simulator" report --dir "$OUT" --problem "$PROBLEM" | tee -a "$OUT/report.txt" | tail -25
if grep -q "FAIL" "$OUT/summary.txt"; then
  echo "soak: FAILED (see $OUT/summary.txt)"
  exit 1
fi
echo "soak: passed"
