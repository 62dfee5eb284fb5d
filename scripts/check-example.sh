#!/usr/bin/env bash
# Builds the template of a user's own problem as a user does: copied outside this
# checkout by scripts/new-problem.sh (examples/car/ with the toast-rt crates by absolute
# path and the IPOPT of scripts/setup.sh by its .cargo/config.toml), built there with
# --locked (examples/car/Cargo.lock), its tests run (the derivative check), and its
# problem taken through the whole lifecycle at small sizes: the registry listing,
# toast-lab check, sample, solve cold and warm, a dataset and its KKT check, a 2-epoch
# training, predict, eval against IPOPT, and a short pipeline run of the three processes
# through scripts/run.sh. Prints each step; exits non-zero at the first that fails. CI
# runs it (.ci/run). The copy's build cache is target/example-car of this checkout, so a
# second run builds only what changed.
#
#   scripts/check-example.sh [--keep DIR]     # --keep: work in DIR (outside the checkout) and leave it
set -euo pipefail
USAGE="scripts/check-example.sh [--keep DIR]"
source "$(dirname "${BASH_SOURCE[0]}")/lib-cli.sh"
ROOT=$CLI_ROOT
KEEP=""
while (($#)); do
  case "$1" in
    --keep) need "$@"; KEEP=$2; shift 2 ;;
    -h | --help) sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) usage_error "unknown argument $1 (see --help)" ;;
  esac
done
if [[ -n $KEEP ]]; then
  T=$(realpath -m -- "$KEEP")
  if [[ $T/ == "$(cd "$ROOT" && pwd -P)"/* ]]; then
    echo "check-example.sh: --keep $KEEP is inside the checkout $ROOT: the copy must build outside it" >&2
    exit 2
  fi
  mkdir -p -- "$T"
else
  T=$(mktemp -d); trap 'rm -rf "$T"' EXIT
  [[ $T/ != "$(cd "$ROOT" && pwd -P)"/* ]] || { echo "check-example.sh: TMPDIR is inside the checkout: $T" >&2; exit 2; }
fi
step() { echo "check-example: $*"; }
step "scripts/new-problem.sh $T/car (the template outside the checkout)"
[[ ! -e $T/car ]] || rm -rf -- "$T/car"
"$ROOT/scripts/new-problem.sh" "$T/car"
cd "$T/car"
export CARGO_TARGET_DIR=$ROOT/target/example-car
step "cargo build --release --locked (in $T/car)"
cargo build --release --locked
B=$CARGO_TARGET_DIR/release
step "cargo test --release --locked --test derivatives (toast_planner::check::derivatives)"
cargo test --release --locked --test derivatives
step "toast-solver problems"
"$B/toast-solver" problems | tee "$T/problems.txt"
grep -q '^car: ' "$T/problems.txt"
grep -q '^  nx 4, nu 2, N 31; theta 6, w 184, g 157$' "$T/problems.txt"
step "toast-lab check (the checklist of docs/your-problem.md)"
"$B/toast-lab" check --problem car --count 20 | tee "$T/check.txt"
step "sample (the obstacle radius as a setting)"
"$B/toast-solver" sample --problem car --count 3 --seed 1 --out "$T/inst" --set radius=0.6
grep -q '"radius":0.6' "$T/inst/car-s1-00000.json"
I=$T/inst/car-s1-00000.json
step "solve cold, then warm from its own solution"
"$B/toast-solver" solve --instance "$I" --out "$T/sol.json" >/dev/null
grep -q '"status":"Solve_Succeeded"' "$T/sol.json"
"$B/toast-solver" solve --instance "$I" --warm "$T/sol.json" --out "$T/warm.json" >/dev/null
python3 -c "import json,sys; s=json.load(open(sys.argv[1])); assert s['iterations'] <= 1, s['iterations']" "$T/warm.json"
step "dataset of 200 samples, and its KKT check"
"$B/toast-solver" dataset --problem car --samples 200 --seed 0 --out "$T/data" --jobs 2 2>"$T/dataset.log"
"$B/toast-solver" dataset info "$T/data" --check | tail -3
step "train a feedforward lagrangian-mse network for 2 epochs"
"$B/toast-predictor" train --data "$T/data" --arch ff --loss lagrangian-mse --epochs 2 --out "$T/car-ff" 2>"$T/train.log"
tail -1 "$T/train.log"
step "predict, and solve warm from the prediction"
"$B/toast-predictor" predict --model "$T/car-ff" --instance "$I" --out "$T/pred.json" >/dev/null
"$B/toast-solver" solve --instance "$I" --warm "$T/pred.json" >/dev/null
step "eval on 10 test samples with IPOPT"
"$B/toast-lab" eval --model "$T/car-ff" --data "$T/data" --solve --max-samples 10 --out "$T/eval" >/dev/null
test -s "$T/eval/eval.json"
step "a pipeline run: 2 scenarios x 8 cycles, the three processes over iceoryx2"
TOAST_BIN=$B "$ROOT/scripts/run.sh" --problem car --predictor "$T/car-ff" --scenarios 2 --cycles 8 --out "$T/run" >"$T/run.txt"
python3 - "$T/run/records.jsonl" <<'PY'
import json, sys
recs = [json.loads(l) for l in open(sys.argv[1])]
assert len(recs) == 16 and all(r["answered"] for r in recs), [(r["seq"], r["answered"]) for r in recs]
print(f"check-example: {len(recs)} cycles answered, {sum(r['solved'] for r in recs)} solved")
PY
step "done: the template's problem ran through every command without an edit of toast-rt"
