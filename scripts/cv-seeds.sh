#!/usr/bin/env bash
# Compares two losses' constraint violation (CV) over several training seeds: trains
# the rover LSTM with loss A and loss B once per seed (the shipped recipe of
# reproduce-models.sh, without its patience, so that every run has the same epochs),
# evaluates each on the whole test split (prediction only, no solve) and prints
# scripts/compare-cv.py's comparison per seed and over all seeds. Why: two single
# networks differ by their seeds as much as by their losses (docs/results.md).
#
#   scripts/cv-seeds.sh [--data DIR] [--seeds "0 1 2"] [--epochs E] [--max-samples N]
#                       [--clip-grad F] [--out DIR] [A B]
#
# A and B default to mse and lagrangian-mse; lagrangian-mse gets the shipped rover
# weight (--beta-l 1e-4, ramped over the first half). --data: the relabeled rover set
# (default data/rover-relabel-3). --max-samples: a quick run on fewer training samples.
# --clip-grad: train both losses with the trainer's relative gradient clip.
# Outputs (models, their .eval folders, compare.txt) in --out (default out/cv-seeds).
# Seed 0 at 100 epochs is the shipped models' recipe (both ran all 100 epochs under its
# patience). About 10 minutes a model on 2 cores.
set -euo pipefail
USAGE="scripts/cv-seeds.sh [--data DIR] [--seeds \"0 1 2\"] [--epochs E] [--max-samples N] [--clip-grad F] [--out DIR] [A B]"
source "$(dirname "${BASH_SOURCE[0]}")/lib-cli.sh"
source "$(dirname "${BASH_SOURCE[0]}")/lib-recipe.sh"
ROOT=$CLI_ROOT

DATA=$ROOT/data/rover-relabel-3
SEEDS="0 1 2"
EPOCHS=100
TRAIN_FLAGS=()
OUT=$ROOT/out/cv-seeds
LOSSES=()
while (($#)); do
  case "$1" in
    -h | --help) sed -n '2,18p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    --data) need "$@"; DATA=$2; shift 2 ;;
    --seeds) need "$@"; SEEDS=$2; shift 2 ;;
    --epochs) need "$@"; EPOCHS=$2; shift 2 ;;
    --max-samples) need "$@"; TRAIN_FLAGS+=(--max-samples "$2"); shift 2 ;;
    --clip-grad) need "$@"; TRAIN_FLAGS+=(--clip-grad "$2"); shift 2 ;;
    --out) need "$@"; OUT=$2; shift 2 ;;
    -*) usage_error "unknown option $1 (see --help)" ;;
    *) LOSSES+=("$1"); shift ;;
  esac
done
case ${#LOSSES[@]} in
  0) LOSSES=(mse lagrangian-mse) ;;
  2) ;;
  *) usage_error "give two losses, or none for mse and lagrangian-mse" ;;
esac
[[ ${LOSSES[0]} != "${LOSSES[1]}" ]] || usage_error "the two losses are the same"
[[ $EPOCHS =~ ^[1-9][0-9]*$ ]] || usage_error "--epochs must be a positive integer"
read -r -a SEED_LIST <<<"$SEEDS"
((${#SEED_LIST[@]} >= 1)) || usage_error "--seeds needs at least one seed"
for s in "${SEED_LIST[@]}"; do
  [[ $s =~ ^[0-9]+$ ]] || usage_error "--seeds: '$s' is not a seed (a non-negative integer)"
done
[[ -f $DATA/dataset.json ]] || { echo "cv-seeds: $DATA is no dataset (no dataset.json); build it with scripts/reproduce-models.sh" >&2; exit 2; }

PREDICTOR=$ROOT/target/release/toast-predictor
LAB=$ROOT/target/release/toast-lab
(cd "$ROOT" && cargo build --release --locked -q -p toast-predictor -p toast-lab)
fresh_out "$OUT"

# Each loss's reports, one per seed.
REPORTS_A=()
REPORTS_B=()
for seed in "${SEED_LIST[@]}"; do
  for loss in "${LOSSES[@]}"; do
    stem=$OUT/rover-lstm-$loss-s$seed
    echo "cv-seeds: training $loss, seed $seed ($EPOCHS epochs)" >&2
    # shellcheck disable=SC2046 # the flags are words
    "$PREDICTOR" train --data "$DATA" --arch lstm --loss "$loss" --epochs "$EPOCHS" --lr-final 1e-4 --floor-duals --repair 0 \
      --seed "$seed" "${TRAIN_FLAGS[@]}" $(loss_flags rover "$loss" "$EPOCHS") --out "$stem"
    "$LAB" eval --model "$stem" --data "$DATA" --out "$stem.eval" >/dev/null
    if [[ $loss == "${LOSSES[0]}" ]]; then REPORTS_A+=("$stem.eval"); else REPORTS_B+=("$stem.eval"); fi
  done
done
{
  for seed in "${SEED_LIST[@]}"; do
    echo "## seed $seed"
    python3 "$ROOT/scripts/compare-cv.py" "$OUT/rover-lstm-${LOSSES[0]}-s$seed.eval" "$OUT/rover-lstm-${LOSSES[1]}-s$seed.eval"
  done
  if ((${#SEED_LIST[@]} > 1)); then
    echo "## all seeds"
    python3 "$ROOT/scripts/compare-cv.py" --a "${REPORTS_A[@]}" --b "${REPORTS_B[@]}"
  fi
} | tee "$OUT/compare.txt"
