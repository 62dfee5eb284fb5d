#!/usr/bin/env bash
# Regenerates everything of the evaluation from nothing: the datasets, the shipped
# models in models/, their evaluations (models/NAME.eval/), the comparison tables and
# figures (docs/results/) and the loss-sensitivity study.
#
#   scripts/reproduce-models.sh                 # paper sizes (7200 rover / 7168 PDG samples)
#   scripts/reproduce-models.sh --quick         # a few minutes: small datasets, 2 epochs
#   scripts/reproduce-models.sh --rover-samples N --pdg-samples N --lstm-epochs E ...
#
# Every step resumes: datasets continue where they stopped, and a model whose .json
# exists is not trained again (delete it to retrain). Training runs on the CPU cores the
# process may use (the trainer prints them); pin with `taskset -c 0,1` to reproduce the
# 2-core numbers of docs/results.md. Options:
#   --data DIR           where the datasets go (default data/)
#   --rover-samples N    rover dataset size (default 7200, the paper's)
#   --pdg-samples N      PDG dataset size (default 7168, the paper's; about 48% solve)
#   --lstm-epochs E      epochs of the rover LSTMs (default 100: 6-20 s an epoch on 2 cores,
#                        by machine load; 17-18 min for 100 epochs on a loaded day)
#   --lstm-patience P    stop an LSTM once P epochs after its Lagrangian ramp have not
#                        lowered its validation loss (default 8; 0: run all epochs)
#   --lstm-samples N     training samples of the rover LSTMs (default: all)
#   --ff-epochs E        epochs of the rover feedforward networks (default 150)
#   --tf-epochs E        epochs of the PDG transformers (default 60)
#   --relabel K          relabel passes of the rover labels before its models train
#                        (default 3; 0: the cold-start labels, as the paper)
#   --eval-samples N     test samples solved per evaluation (default: the whole test split)
#   --models DIR         where the models go (default models/)
#   --quick              small sizes for a smoke run (into target/quick/, not models/)
set -euo pipefail
USAGE="scripts/reproduce-models.sh [--quick] [--data DIR] [--models DIR] [--rover-samples N] [--pdg-samples N] [--lstm-epochs E] [--lstm-patience P] [--lstm-samples N] [--ff-epochs E] [--tf-epochs E] [--relabel K] [--eval-samples N]"
source "$(dirname "${BASH_SOURCE[0]}")/lib-cli.sh"
# loss_flags: the shipped loss weights and their ramp.
source "$(dirname "${BASH_SOURCE[0]}")/lib-recipe.sh"
ROOT=$CLI_ROOT
cd "$ROOT"

DATA=data
MODELS=models
RESULTS=docs/results
ROVER_SAMPLES=7200
PDG_SAMPLES=7168
LSTM_EPOCHS=100
LSTM_PATIENCE=8
LSTM_SAMPLES=
FF_EPOCHS=150
TF_EPOCHS=60
RELABEL=3
EVAL_SAMPLES=
while [ $# -gt 0 ]; do
  case "$1" in
    --data) need "$@"; DATA=$2; shift 2 ;;
    --models) need "$@"; MODELS=$2; shift 2 ;;
    --rover-samples) need "$@"; ROVER_SAMPLES=$2; shift 2 ;;
    --pdg-samples) need "$@"; PDG_SAMPLES=$2; shift 2 ;;
    --lstm-epochs) need "$@"; LSTM_EPOCHS=$2; shift 2 ;;
    --lstm-patience) need "$@"; LSTM_PATIENCE=$2; shift 2 ;;
    --lstm-samples) need "$@"; LSTM_SAMPLES=$2; shift 2 ;;
    --ff-epochs) need "$@"; FF_EPOCHS=$2; shift 2 ;;
    --tf-epochs) need "$@"; TF_EPOCHS=$2; shift 2 ;;
    --relabel) need "$@"; RELABEL=$2; shift 2 ;;
    --eval-samples) need "$@"; EVAL_SAMPLES=$2; shift 2 ;;
    --quick)
      DATA=target/quick/data; MODELS=target/quick/models; RESULTS=target/quick/results
      ROVER_SAMPLES=60; PDG_SAMPLES=60; LSTM_EPOCHS=2; FF_EPOCHS=2; TF_EPOCHS=2; RELABEL=1; EVAL_SAMPLES=5
      shift ;;
    -h|--help) sed -n '2,27p' "$0"; exit 0 ;;
    *) usage_error "unknown option $1 (see --help)" ;;
  esac
done

cargo build --release --locked -p toast-solver -p toast-predictor -p toast-lab
SOLVER=target/release/toast-solver
PREDICTOR=target/release/toast-predictor
LAB=target/release/toast-lab
mkdir -p "$DATA/relabel" "$MODELS" "$RESULTS"

# Datasets (resumable). PDG: infeasible draws are detected in well under 300 IPOPT
# iterations and every solved one needs fewer than 100, so max_iter 300 only saves the
# 5 s that each hopeless draw would spend reaching the SPEC's 3000.
$SOLVER dataset --problem rover --samples "$ROVER_SAMPLES" --out "$DATA/rover"
$SOLVER dataset --problem pdg --samples "$PDG_SAMPLES" --max-iter 300 --out "$DATA/pdg"

# train NAME DATA ARCH LOSS EPOCHS [extra train options]. Every run decays its learning
# rate by a cosine schedule; the PDG transformer needs 1e-4 to start (at 1e-3 its thrusts
# saturate in the first batches and the loss stalls). Each model records how its
# predictor conditions the warm start (docs/results.md has the measurements): the PDG
# models 3 repair steps (Gauss-Newton shooting of the rollout onto the landing
# conditions and the state bounds), the rover models the dual floor (the multipliers of
# the obstacle rows their rollout touches raised to 1e-2); each setting helps the
# problem it is on and not the other.
train() {
  local name=$1 data=$2 arch=$3 loss=$4 epochs=$5; shift 5
  if [ -f "$MODELS/$name.json" ]; then
    echo "reproduce: $MODELS/$name.json exists, not retrained"
    return
  fi
  $PREDICTOR train --data "$data" --arch "$arch" --loss "$loss" --epochs "$epochs" --out "$MODELS/$name" "$@"
}
lstm_cap=()
[ -n "$LSTM_SAMPLES" ] && lstm_cap=(--max-samples "$LSTM_SAMPLES")
[ "$LSTM_PATIENCE" != 0 ] && lstm_cap+=(--patience "$LSTM_PATIENCE")
for loss in primal-mse lagrangian-mse; do
  # shellcheck disable=SC2046 # the flags are words
  train "pdg-transformer-$loss" "$DATA/pdg" transformer "$loss" "$TF_EPOCHS" --lr 1e-4 --lr-final 1e-5 --repair 3 \
    $(loss_flags pdg "$loss" "$TF_EPOCHS")
done
# Rover labels. The SPEC cold start (straight line, zero multipliers) ends in a poor
# local optimum on most rover instances: warm starts from a trained network reach a
# lower cost on about 70% of them, and labels that jump between local optima are noise
# that no network fits. Each relabel pass trains a feedforward lagrangian-mse on the
# current labels, re-solves every record from its warm start and keeps the lower-cost
# optimum (`toast-lab relabel`); the shipped rover models train on the last
# pass's labels. The pass models stay in $DATA/relabel/ (not shipped).
ROVER_DATA="$DATA/rover"
for pass in $(seq 1 "$RELABEL"); do
  next="$DATA/rover-relabel-$pass"
  if [ ! -f "$next/dataset.json" ]; then
    stem="$DATA/relabel/rover-ff-lagrangian-mse-pass-$pass"
    if [ ! -f "$stem.json" ]; then
      # shellcheck disable=SC2046
      $PREDICTOR train --data "$ROVER_DATA" --arch ff --loss lagrangian-mse --epochs "$FF_EPOCHS" --lr-final 1e-4 \
        --floor-duals --repair 0 $(loss_flags rover lagrangian-mse "$FF_EPOCHS") --out "$stem"
    fi
    $LAB relabel --model "$stem" --data "$ROVER_DATA" --out "$next"
  fi
  ROVER_DATA=$next
done
for loss in primal-mse lagrangian-mse; do
  # shellcheck disable=SC2046
  train "rover-ff-$loss" "$ROVER_DATA" ff "$loss" "$FF_EPOCHS" --lr-final 1e-4 --floor-duals --repair 0 \
    $(loss_flags rover "$loss" "$FF_EPOCHS")
done
# Two plans, trained winner takes all over every optimum the cold start and the relabel
# passes found for an instance (docs/several-plans.md).
plans_data=()
if [ "$RELABEL" -gt 0 ]; then
  plans_data=(--extra-data "$DATA/rover")
  for pass in $(seq 1 $((RELABEL - 1))); do plans_data+=(--extra-data "$DATA/rover-relabel-$pass"); done
fi
# shellcheck disable=SC2046
train rover-ff-lagrangian-mse-k2 "$ROVER_DATA" ff lagrangian-mse "$FF_EPOCHS" --lr-final 1e-4 --floor-duals --plans 2 \
  "${plans_data[@]}" $(loss_flags rover lagrangian-mse "$FF_EPOCHS")
for loss in lagrangian-mse mse primal-mse lagrangian lagrangian-grad; do
  # shellcheck disable=SC2046
  train "rover-lstm-$loss" "$ROVER_DATA" lstm "$loss" "$LSTM_EPOCHS" --lr-final 1e-4 --floor-duals --repair 0 "${lstm_cap[@]}" \
    $(loss_flags rover "$loss" "$LSTM_EPOCHS")
done

# Evaluations: prediction metrics and cold/warm IPOPT solves of the test split.
cap=()
[ -n "$EVAL_SAMPLES" ] && cap=(--max-samples "$EVAL_SAMPLES")
evals=()
for json in "$MODELS"/*.json; do
  name=$(basename "$json" .json)
  case "$name" in rover-*) data="$ROVER_DATA" ;; pdg-*) data="$DATA/pdg" ;; *) continue ;; esac
  $LAB eval --model "$MODELS/$name" --data "$data" --solve "${cap[@]}" --out "$MODELS/$name.eval" > /dev/null
  evals+=("$MODELS/$name.eval")
done
$LAB compare "${evals[@]}" --out "$RESULTS"
$LAB sensitivity --out "$RESULTS"
echo "reproduce: models in $MODELS, tables and figures in $RESULTS"
