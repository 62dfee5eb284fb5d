#!/usr/bin/env bash
# The rover feedforward's learning curve (docs/several-plans.md): a dataset made in
# shards and merged, one relabel pass with a model, then one-plan networks (the shipped
# recipe) on growing subsets, and a two-plan network on the largest, all compared on the
# same instances and cold solves by `toast-lab heldout`. Resumable: datasets continue,
# a model whose .json exists is not trained again.
#
#   scripts/learning-curve.sh --seed 5101 --seed 5102 --seed 5103   # validation seeds
#   scripts/learning-curve.sh --samples 28000 --points "1000 2000 5000 10000 20000"
#
# Options:
#   --samples N     dataset size (default 28000; seed 28, 80% trains)
#   --shards N      shards the dataset and the relabel pass are made in (default 2)
#   --points "..."  training sizes of the one-plan networks (default 1000 2000 5000 10000 20000)
#   --model M       the model whose warm starts relabel (default models/rover-ff-lagrangian-mse-k2)
#   --data DIR      where the datasets go (default data/)
#   --out DIR       where the models and the comparison go (default out/curve/)
#   --seed S        heldout seed (repeatable); default 3 fresh seeds, drawn and recorded
# About 75 minutes on 2 cores at the defaults (the two-plan network 27 of them).
set -euo pipefail
USAGE="scripts/learning-curve.sh [--samples N] [--shards N] [--points \"N ...\"] [--model M] [--data DIR] [--out DIR] [--seed S ...]"
source "$(dirname "${BASH_SOURCE[0]}")/lib-cli.sh"
source "$(dirname "${BASH_SOURCE[0]}")/lib-recipe.sh"
cd "$CLI_ROOT"

SAMPLES=28000
SHARDS=2
POINTS="1000 2000 5000 10000 20000"
MODEL=models/rover-ff-lagrangian-mse-k2
DATA=data
OUT=out/curve
SEEDS=()
while [ $# -gt 0 ]; do
  case "$1" in
    --samples) need "$@"; SAMPLES=$2; shift 2 ;;
    --shards) need "$@"; SHARDS=$2; shift 2 ;;
    --points) need "$@"; POINTS=$2; shift 2 ;;
    --model) need "$@"; MODEL=$2; shift 2 ;;
    --data) need "$@"; DATA=$2; shift 2 ;;
    --out) need "$@"; OUT=$2; shift 2 ;;
    --seed) need "$@"; SEEDS+=(--seed "$2"); shift 2 ;;
    *) usage_error "unknown option $1 (see --help)" ;;
  esac
done
[[ $SAMPLES =~ ^[0-9]+$ && $SHARDS =~ ^[1-9][0-9]*$ ]] || usage_error "--samples and --shards take whole numbers"
for n in $POINTS; do [[ $n =~ ^[1-9][0-9]*$ ]] || usage_error "--points takes whole numbers, not $n"; done
[ -f "$MODEL.json" ] || usage_error "--model $MODEL: no $MODEL.json"

cargo build --release --locked -p toast-solver -p toast-predictor -p toast-lab
S=target/release/toast-solver
P=target/release/toast-predictor
L=target/release/toast-lab
SET=$DATA/rover-$SAMPLES
mkdir -p "$OUT"

shards=()
relabeled=()
for i in $(seq 0 $((SHARDS - 1))); do
  $S dataset --problem rover --samples "$SAMPLES" --seed 28 --shard "$i/$SHARDS" --out "$SET-shard-$i"
  shards+=("$SET-shard-$i")
done
[ -f "$SET/dataset.json" ] || $S dataset merge --out "$SET" "${shards[@]}"
for i in $(seq 0 $((SHARDS - 1))); do
  $L relabel --model "$MODEL" --data "$SET" --shard "$i/$SHARDS" --out "$SET-relabel-shard-$i"
  relabeled+=("$SET-relabel-shard-$i")
done
[ -f "$SET-relabel-1/dataset.json" ] || $S dataset merge --out "$SET-relabel-1" "${relabeled[@]}"

against=()
largest=0
for n in $POINTS; do
  # shellcheck disable=SC2046 # the flags are words
  [ -f "$OUT/k1-$n.json" ] || $P train --data "$SET-relabel-1" --arch ff --loss lagrangian-mse --epochs 150 \
    --lr-final 1e-4 --floor-duals --repair 0 $(loss_flags rover lagrangian-mse 150) --max-samples "$n" --out "$OUT/k1-$n"
  against+=(--against "$OUT/k1-$n")
  [ "$n" -gt "$largest" ] && largest=$n
done
# shellcheck disable=SC2046
[ -f "$OUT/k2-$largest.json" ] || $P train --data "$SET-relabel-1" --extra-data "$SET" --arch ff --loss lagrangian-mse \
  --epochs 150 --lr-final 1e-4 --floor-duals $(loss_flags rover lagrangian-mse 150) --plans 2 --max-samples "$largest" \
  --out "$OUT/k2-$largest"
against+=(--against "$OUT/k2-$largest")
[ ${#SEEDS[@]} -gt 0 ] || SEEDS=(--seeds 3)
$L heldout --model models/rover-ff-lagrangian-mse "${against[@]}" "${SEEDS[@]}" --out "$OUT/heldout"
echo "learning-curve: the comparison in $OUT/heldout/side-by-side.md"
