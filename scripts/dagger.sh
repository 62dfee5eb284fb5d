#!/usr/bin/env bash
# Closed-loop training data (DAgger): the states a receding-horizon loop visits (near the
# goal, after a new goal, an obstacle or a slip) are not those the open-loop sampler
# draws. This runs the pipeline on fresh seeds with the deployed predictor, solves every
# instance its cycles posed with the open-loop set's rules (SPEC cold start, then one
# relabel pass from the model's warm start, keeping the lower-cost optimum), and trains
# a model on the open-loop set plus these.
#
#   scripts/dagger.sh --data DIR --model STEM [--visit SEEDS@EVENTS]... [--previous DIR]...
#                     [--scenarios 12] [--cycles N] [--predictor select:STEM] [--name NAME]
#                     [--deadline-ms MS] [--until visit|solve|relabel|train] [--out DIR]
#                     [-- toast-predictor train flags]
#
#   --data DIR       the open-loop dataset the model trained on (its test split stays the
#                    evaluation's; the visited set joins the training set as --extra-data)
#   --model STEM     the model that relabels the visited instances (and, by default, the
#                    predictor the loops run: select:STEM)
#   --visit SEEDS@EVENTS  visiting runs: one pipeline run per seed with those scenario
#                    events; repeatable (default: 2,3,4,5,6@goal=10,obstacle=15,slip=25 for
#                    the stale plans, and 7,8@none for whole approaches to the goal; PDG
#                    2,3,4,5,6@divert=10,kick=15 and 7,8@none for whole descents; any other
#                    problem, a user's through TOAST_BIN included, its own events every 10,
#                    15, 25, 35, ... cycles in the order `toast-solver problems` lists them,
#                    and 7,8@none). Never
#                    seed 0 (the A/B seed of scripts/ab.sh and main.sh) nor 1 (the merit
#                    validation's). An --out visited before holds its visits in
#                    visits.tsv: without --visit those are taken, and --visit must name
#                    the same.
#   --cycles N       cycles per scenario (default one horizon: rover 60, PDG 20)
#   --deadline-ms MS the simulator's solver deadline while visiting (default its own, 5000):
#                    a PDG lander that has hovered out of fuel poses landings no solve
#                    finds, and each such cycle runs to the deadline
#   --previous DIR   an earlier round's --out: its relabeled visited set joins the training
#                    set too (a second DAgger round visits with the first round's model);
#                    repeatable; its seeds may not be visited again
#   --until STEP     stop after this step (default train)
#   --name NAME      the trained model's name (default: the model's, with -dagger)
#   --out DIR        where everything goes (default out/dagger-<problem>); every step
#                    resumes: a finished step is skipped, the dataset and the relabel
#                    continue, the training continues from its checkpoint (--resume).
#                    The --workdir of scripts/slurm/visits.sh is such a folder: with it
#                    as --out, the visits, the solved (merged) set and its relabel done
#                    on Slurm are kept, and what is missing runs here
#   after --         the training flags (default for a problem other than the two below:
#                    the --model's own recorded settings, its architecture, sizes, loss,
#                    epochs, rates, repair and frames; PDG: the shipped transformer's,
#                    --arch transformer --loss lagrangian-mse --epochs 60 --lr 1e-4
#                    --lr-final 1e-5 --repair 3 --beta-l 1e-11 --beta-warmup 30; rover:
#                    the shipped feedforward's,
#                    --arch ff --loss lagrangian-mse --epochs 150 --lr-final 1e-4
#                    --floor-duals --beta-l 1e-4 --beta-warmup 75, and --max-dual 100:
#                    about 5% of the visited rover optima pass an obstacle at the
#                    clearance radius right after the start, with multipliers up to 1e8
#                    (the open-loop set's 99.9th percentile: 185); kept, they swamp the
#                    loss, and clipped (--dual-clip 1e3) they widen the multipliers'
#                    normalization 30-fold, so they are left out)
#
# The visited instances are solved with the IPOPT iteration limit that --data's own
# dataset.json records (the open-loop PDG set's 300, scripts/reproduce-models.sh says
# why; the rover's 3000).
#
# Writes OUT/visit-<seed>/ (each pipeline run), OUT/instances.jsonl (every cycle's
# instance, grouped by scenario), OUT/visited (their dataset), OUT/visited-relabel and
# OUT/NAME.{json,safetensors}.
set -euo pipefail
USAGE="scripts/dagger.sh --data DIR --model STEM [--visit SEEDS@EVENTS]... [--previous DIR]... [--scenarios N] [--cycles N] [--predictor P] [--name NAME] [--deadline-ms MS] [--until STEP] [--out DIR] [-- train flags]"
source "$(dirname "${BASH_SOURCE[0]}")/lib-cli.sh"
ROOT=$CLI_ROOT
BIN="${TOAST_BIN:-$ROOT/target/release}"   # TOAST_BIN: another build

DATA="" MODEL="" SCENARIOS=12 CYCLES="" PREDICTOR="" NAME="" OUT="" UNTIL=train DEADLINE=""
VISITS=() TRAIN=() PREVIOUS=()
while (($#)); do
  case "$1" in
    --data) need "$@"; DATA=$2; shift 2 ;;
    --model) need "$@"; MODEL=$2; shift 2 ;;
    --visit) need "$@"; VISITS+=("$2"); shift 2 ;;
    --previous) need "$@"; PREVIOUS+=("$2"); shift 2 ;;
    --scenarios) need "$@"; SCENARIOS=$2; shift 2 ;;
    --cycles) need "$@"; CYCLES=$2; shift 2 ;;
    --until) need "$@"; UNTIL=$2; shift 2 ;;
    --predictor) need "$@"; PREDICTOR=$2; shift 2 ;;
    --name) need "$@"; NAME=$2; shift 2 ;;
    --deadline-ms) need "$@"; DEADLINE=$2; shift 2 ;;
    --out) need "$@"; OUT=$2; shift 2 ;;
    --) shift; TRAIN=("$@"); break ;;
    -h | --help) sed -n '2,50p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) usage_error "unknown argument $1 (see --help)" ;;
  esac
done
[[ -n $DATA && -n $MODEL ]] || usage_error "--data and --model are required"
[[ -f $DATA/dataset.json ]] || usage_error "--data $DATA holds no dataset (no dataset.json)"
[[ -f $MODEL.json ]] || usage_error "--model $MODEL: no $MODEL.json"
[[ -z $DEADLINE || $DEADLINE =~ ^[1-9][0-9]*$ ]] || usage_error "--deadline-ms $DEADLINE: a positive whole number of ms"
[[ -z $CYCLES || $CYCLES =~ ^[1-9][0-9]*$ ]] || usage_error "--cycles $CYCLES: a positive whole number"
PROBLEM=$(sed -n 's/.*"problem": *"\([A-Za-z0-9_-]*\)".*/\1/p' "$MODEL.json" | head -1)
[[ -n $PROBLEM ]] || usage_error "--model $MODEL: cannot read its problem"
[[ -x $BIN/toast-solver ]] || { echo "$BIN/toast-solver is missing: run scripts/setup.sh first" >&2; exit 2; }
# The problem's line of `toast-solver problems` and its closed-loop line: its events.
SERVED=$("$BIN/toast-solver" problems | awk -v p="$PROBLEM" '$1 == p":" { on = 1; next } /^[^ ]/ { on = 0 } on && /closed loop:/')
[[ -n $SERVED ]] || usage_error "--model $MODEL is of $PROBLEM, which $BIN/toast-solver does not serve (TOAST_BIN: a user's build)"
[[ $SERVED == *"mission part"* ]] || usage_error "$PROBLEM has no closed-loop part (Ocp::mission): nothing to visit"
OUT=${OUT:-$ROOT/out/dagger-$PROBLEM}
# An --out that was visited already (by an earlier run, or by scripts/slurm/visits.sh)
# holds its visits in visits.tsv, one "SEED EVENTS" a line: without --visit they are the
# visits; with --visit they must be the same.
TSV=$OUT/visits.tsv
if ((${#VISITS[@]} == 0)) && [[ -f $TSV ]]; then
  while read -r s events; do VISITS+=("$s@$events"); done <"$TSV"
  ((${#VISITS[@]})) || usage_error "$TSV lists no visits"
  echo "dagger: the visits of $TSV: ${VISITS[*]}"
fi
if ((${#VISITS[@]} == 0)); then
  case $PROBLEM in
    pdg) VISITS=(2,3,4,5,6@divert=10,kick=15 7,8@none) ;;
    rover) VISITS=(2,3,4,5,6@goal=10,obstacle=15,slip=25 7,8@none) ;;
    *)
      mix="" periods=(10 15 25 35 45 55 65 75)
      k=0
      for e in $(echo "${SERVED#*events }" | tr -d ,); do
        [[ $SERVED == *events* ]] || break
        mix+="${mix:+,}$e=${periods[$k]:-85}"
        k=$((k + 1))
      done
      if [[ -n $mix ]]; then VISITS=(2,3,4,5,6@"$mix" 7,8@none); else VISITS=(2,3,4,5,6,7,8@none); fi
      ;;
  esac
fi
SEEDS=() EVENTS_OF=()
for v in "${VISITS[@]}"; do
  [[ $v =~ ^[0-9]+(,[0-9]+)*@[a-z0-9=,]+$ ]] || usage_error "--visit $v: write SEEDS@EVENTS, like 2,3@goal=10 or 7@none"
  for s in $(echo "${v%@*}" | tr , ' '); do
    ((s > 1)) || echo "dagger.sh: warning: seed $s is one the evaluations use (0: A/B, 1: merit validation)" >&2
    SEEDS+=("$s")
    EVENTS_OF+=("${v#*@}")
  done
done
[[ $(printf '%s\n' "${SEEDS[@]}" | sort | uniq -d) == "" ]] || usage_error "a seed is visited twice"
LINES=()
for k in "${!SEEDS[@]}"; do LINES+=("${SEEDS[$k]} ${EVENTS_OF[$k]}"); done
if [[ -f $TSV ]] && ! printf '%s\n' "${LINES[@]}" | cmp -s - "$TSV"; then
  echo "dagger.sh: $OUT was visited with other visits ($TSV: $(awk '{ printf "%s%s@%s", sep, $1, $2; sep = " " }' "$TSV")): give the same --visit, or none to take them, or another --out" >&2
  exit 2
fi
EXTRA=()
for p in "${PREVIOUS[@]}"; do
  [[ -f $p/visited-relabel/dataset.json ]] || usage_error "--previous $p: no relabeled visited set ($p/visited-relabel)"
  for s in "${SEEDS[@]}"; do
    [[ ! -e $p/visit-$s ]] || usage_error "--previous $p visited seed $s already: visit other seeds (--visit)"
  done
  EXTRA+=(--extra-data "$p/visited-relabel")
done
case "$UNTIL" in visit | solve | relabel | train) ;; *) usage_error "--until $UNTIL: visit, solve, relabel or train" ;; esac
for b in toast-simulator toast-predictor toast-solver toast-lab; do
  [[ -x $BIN/$b ]] || { echo "$BIN/$b is missing: run scripts/setup.sh first" >&2; exit 2; }
done
PREDICTOR=${PREDICTOR:-select:$MODEL}
NAME=${NAME:-$(basename "$MODEL")-dagger}
MAX_ITER=$(sed -n 's/.*"max_iter":\([0-9]*\).*/\1/p' "$DATA/dataset.json" | head -1)
[[ -n $MAX_ITER ]] || usage_error "--data $DATA: its dataset.json records no max_iter"
if [[ $PROBLEM == pdg ]]; then
  ((${#TRAIN[@]})) || TRAIN=(--arch transformer --loss lagrangian-mse --epochs 60 --lr 1e-4 --lr-final 1e-5 --repair 3 --beta-l 1e-11 --beta-warmup 30)
fi
if [[ $PROBLEM == rover ]]; then
  ((${#TRAIN[@]})) || TRAIN=(--arch ff --loss lagrangian-mse --epochs 150 --lr-final 1e-4 --floor-duals --beta-l 1e-4 --beta-warmup 75 --max-dual 100)
fi
# Any other problem: the model's own recorded training settings.
if ((${#TRAIN[@]} == 0)); then
  read -r -a TRAIN < <(python3 - "$MODEL.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
net, loss, tr = m["net"], m["loss"], m["training"]
f = ["--arch", net["arch"], "--hidden", net["hidden"], "--layers", net["layers"]]
if net["arch"] == "transformer":
    f += ["--heads", net["heads"]]
f += ["--loss", loss["kind"], "--beta-l", loss["beta_l"], "--beta-grad", loss["beta_grad"]]
if loss["kind"] != "mse" and loss["kind"] != "primal-mse":
    f += ["--lagrangian-unit", "raw" if loss.get("l_unit", 1.0) == 1.0 else "spread"]
f += ["--epochs", tr["epochs"], "--batch", tr["batch"], "--lr", tr["lr"], "--beta-warmup", tr["beta_warmup"]]
if tr.get("lr_final") is not None:
    f += ["--lr-final", tr["lr_final"]]
f += ["--repair", m.get("repair", 1)]
if m.get("floor_duals"):
    f.append("--floor-duals")
if m.get("dual_clip") is not None:
    f += ["--dual-clip", m["dual_clip"]]
if not m.get("frame", True):
    f.append("--world-frame")
if not m.get("dual_feasible", True):
    f.append("--free-duals")
print(" ".join(str(x) for x in f))
PY
  ) || usage_error "--model $MODEL: its training settings are not readable (give the training flags after --)"
  echo "dagger: training with the model's own settings: ${TRAIN[*]}"
fi
SIM=()
[[ -n $DEADLINE ]] && SIM=(-- --solver-deadline-ms "$DEADLINE")

# OUT is kept between runs (the steps resume), but only if this script made it.
if [[ -e $OUT && -n $(ls -A -- "$OUT") && ! -e $OUT/$OUT_MARK ]]; then
  echo "dagger.sh: refusing --out $OUT: it holds files this script did not write (no $OUT_MARK)" >&2
  exit 2
fi
mkdir -p -- "$OUT"
[[ -e $OUT/$OUT_MARK ]] || echo "written by dagger.sh; its steps resume from what is here" >"$OUT/$OUT_MARK"
printf '%s\n' "${LINES[@]}" >"$TSV"
OUT=$(realpath -- "$OUT")
started=$(date +%s)

# 1. Visit: one pipeline run per seed (skipped where its run is complete).
for k in "${!SEEDS[@]}"; do
  s=${SEEDS[$k]} events=${EVENTS_OF[$k]}
  dir=$OUT/visit-$s
  if [[ -f $dir/phase-0.done && -f $dir/instances.jsonl ]]; then
    echo "dagger: seed $s visited already ($(wc -l <"$dir/instances.jsonl") cycles)"
    continue
  fi
  "$ROOT/scripts/run.sh" --problem "$PROBLEM" --predictor "$PREDICTOR" --scenarios "$SCENARIOS" ${CYCLES:+--cycles "$CYCLES"} \
    --seed "$s" --events "$events" --out "$dir" "${SIM[@]}" >"$OUT/visit-$s.log" 2>&1 ||
    { tail -20 "$OUT/visit-$s.log" >&2; exit 1; }
  echo "dagger: seed $s, events $events: $(wc -l <"$dir/instances.jsonl") cycles visited"
done
list=$OUT/instances.jsonl
if [[ ! -f $OUT/visited/dataset.json ]]; then
  for s in "${SEEDS[@]}"; do cat "$OUT/visit-$s/instances.jsonl"; done >"$list.tmp"
  mv "$list.tmp" "$list"
fi
[[ $UNTIL == visit ]] && exit 0

# 2. Solve them as the open-loop set was: SPEC cold start, the dataset's IPOPT settings.
# A complete visited set is kept: a merged one of scripts/slurm/visits.sh (N shards, which
# an unsharded `dataset` run would refuse to continue) or an earlier run's.
records_of() { "$BIN/toast-solver" dataset info --json "$1" 2>/dev/null | grep -o "\"$2\": *[0-9]*" | head -1 | grep -o '[0-9]*$'; }
if [[ -f $OUT/visited/dataset.json && -n $(records_of "$OUT/visited" records) &&
  $(records_of "$OUT/visited" records) == "$(records_of "$OUT/visited" samples_planned)" ]]; then
  echo "dagger: $OUT/visited is complete ($(records_of "$OUT/visited" records) records): not solved again"
else
  "$BIN/toast-solver" dataset --instances "$list" --max-iter "$MAX_ITER" --out "$OUT/visited"
fi

[[ $UNTIL == solve ]] && exit 0

# 3. One relabel pass from the model's warm start.
[[ -f $OUT/visited-relabel/dataset.json ]] ||
  "$BIN/toast-lab" relabel --model "$MODEL" --data "$OUT/visited" --out "$OUT/visited-relabel"

[[ $UNTIL == relabel ]] && exit 0

# 4. Train on both.
if [[ -f $OUT/$NAME.json ]]; then
  echo "dagger: $OUT/$NAME.json exists, not retrained"
else
  [[ " ${TRAIN[*]} " == *" --resume "* ]] || TRAIN+=(--resume)
  "$BIN/toast-predictor" train --data "$DATA" "${EXTRA[@]}" --extra-data "$OUT/visited-relabel" "${TRAIN[@]}" --out "$OUT/$NAME"
fi
echo "dagger: $OUT/$NAME (trained on $DATA + $(wc -l <"$list") visited instances${PREVIOUS[*]:+ + the visited sets of ${PREVIOUS[*]}}) in $(($(date +%s) - started)) s"
