#!/usr/bin/env bash
# Runs one A/B (scripts/ab.sh) on several scenario seeds and sets the seeds side by
# side: per phase, its mean IPOPT time, mean and median cycle, iterations and its steady
# and event cycles' IPOPT time as ratios to a baseline phase of the same seed, per seed
# and their mean [min, max] (toast-simulator seeds). Why: a result on one seed says
# little about the next, and a seed that chose settings says nothing about them.
#
#   scripts/ab-seeds.sh (--seeds "S1 S2 ..." | --fresh K) [--baseline shift] [--out DIR]
#                       [ab.sh options] A B [C ...]
#
# --fresh K draws K seeds at random (from /dev/urandom) for a report and records them in
# DIR/seeds.txt before running; --seeds names them (validation seeds: choose settings
# there, report on fresh ones). Every other option and A B ... go to ab.sh unchanged
# (its --seed and --out are this script's). Outputs: DIR/seed-S/ (each seed's ab.sh
# folder), DIR/seeds.txt, DIR/across.txt and DIR/across.json (default out/ab-seeds).
set -euo pipefail
USAGE="scripts/ab-seeds.sh (--seeds \"S1 S2 ...\" | --fresh K) [--baseline shift] [--out DIR] [ab.sh options] A B [C ...]"
source "$(dirname "${BASH_SOURCE[0]}")/lib-cli.sh"
ROOT=$CLI_ROOT
BIN="${TOAST_BIN:-$ROOT/target/release}"
SEEDS=""
FRESH=""
BASELINE=shift
OUT=$ROOT/out/ab-seeds
PASS=()
while (($#)); do
  case "$1" in
    -h | --help) sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    --seeds) need "$@"; SEEDS=$2; shift 2 ;;
    --fresh) need "$@"; FRESH=$2; shift 2 ;;
    --baseline) need "$@"; BASELINE=$2; shift 2 ;;
    --out) need "$@"; OUT=$2; shift 2 ;;
    --seed) usage_error "--seed is this script's: give --seeds or --fresh" ;;
    *) PASS+=("$1"); shift ;;
  esac
done
if [[ -n $SEEDS && -n $FRESH ]] || [[ -z $SEEDS && -z $FRESH ]]; then
  usage_error "give either --seeds or --fresh"
fi
if [[ -n $FRESH ]]; then
  [[ $FRESH =~ ^[1-9][0-9]?$ ]] || usage_error "--fresh $FRESH: a number of seeds, 1 to 99"
  SEEDS=""
  for _ in $(seq "$FRESH"); do SEEDS+="$(od -An -N6 -tu8 /dev/urandom | tr -d ' ') "; done
fi
for s in $SEEDS; do
  [[ $s =~ ^[0-9]{1,18}$ ]] || usage_error "--seeds: $s is not a seed (a non-negative integer)"
done
fresh_out "$OUT"
OUT=$(realpath -m -- "$OUT")
echo "$SEEDS" | tr ' ' '\n' | sed '/^$/d' >"$OUT/seeds.txt"
echo "ab-seeds: seeds $(tr '\n' ' ' <"$OUT/seeds.txt")(${FRESH:+drawn fresh at }$(date -u +%FT%TZ)), $(nproc) cores online; outputs in $OUT"
DIRS=()
for s in $SEEDS; do
  echo "== seed $s"
  "$ROOT/scripts/ab.sh" --seed "$s" --out "$OUT/seed-$s" "${PASS[@]}" >"$OUT/seed-$s.txt" 2>&1 ||
    { echo "ab-seeds: seed $s failed (see $OUT/seed-$s.txt):" >&2; tail -5 "$OUT/seed-$s.txt" >&2; exit 1; }
  echo "   done: its tables in $OUT/seed-$s.txt"
  DIRS+=(--dir "$OUT/seed-$s")
done
echo
"$BIN/toast-simulator" seeds "${DIRS[@]}" --baseline "$BASELINE" --json "$OUT/across.json" | tee "$OUT/across.txt"
