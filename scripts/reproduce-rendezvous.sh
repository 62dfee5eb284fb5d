#!/usr/bin/env bash
# The whole TOAST lifecycle on the rendezvous (SPEC section 9), the problem added as a
# user adds theirs: its dataset, two feedforward networks (mse and lagrangian-mse), their
# evaluation on the test split, the held-out measurement on fresh seeds, the shipped
# models in models/, and the closed-loop A/B (scripts/ab-seeds.sh) on fresh seeds with
# two mixes of its events.
#
#   scripts/reproduce-rendezvous.sh [--samples N] [--epochs E] [--data DIR] [--models DIR]
#                                   [--heldout-count N] [--quick]
#
# The settings were chosen on a validation dataset of seed 1 (1500 samples; its test
# split), never on the test split or a held-out seed (docs/results.md, "Rendezvous"):
# lagrangian-mse's Lagrangian term in spread units at 1e-6 (1e-7: 63.7%, 1e-6: 64.7%,
# mse: 64.1% less IPOPT time), one Gauss-Newton repair step of the rollout (67.0%
# against 64.7% without; three: 66.6%), no dual floor (61.8%), no relabeling (one pass
# gave 67.2%, the same). Every step resumes: a finished dataset or model is kept.
#   --samples N         dataset size (default 6000, seed 0)
#   --epochs E          training epochs (default 150)
#   --heldout-count N   instances per fresh seed (default 150, three seeds)
#   --quick             a smoke run into target/quick/ (300 samples, 2 epochs, 10 held out, a 1-seed A/B)
set -euo pipefail
USAGE="scripts/reproduce-rendezvous.sh [--samples N] [--epochs E] [--data DIR] [--models DIR] [--heldout-count N] [--quick]"
source "$(dirname "${BASH_SOURCE[0]}")/lib-cli.sh"
ROOT=$CLI_ROOT
cd "$ROOT"
DATA=data MODELS=models SAMPLES=6000 EPOCHS=150 HELDOUT=150 AB_SEEDS=3 AB_SCENARIOS=4 AB_CYCLES=40 AB_OUT=out
while (($#)); do
  case "$1" in
    --samples) need "$@"; SAMPLES=$2; shift 2 ;;
    --epochs) need "$@"; EPOCHS=$2; shift 2 ;;
    --data) need "$@"; DATA=$2; shift 2 ;;
    --models) need "$@"; MODELS=$2; shift 2 ;;
    --heldout-count) need "$@"; HELDOUT=$2; shift 2 ;;
    --quick) DATA=target/quick/data MODELS=target/quick/models SAMPLES=300 EPOCHS=2 HELDOUT=10 AB_SEEDS=1 AB_SCENARIOS=2 AB_CYCLES=6 AB_OUT=target/quick/out; shift ;;
    -h | --help) sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) usage_error "unknown argument $1 (see --help)" ;;
  esac
done
cargo build --release --locked -p toast-solver -p toast-predictor -p toast-lab -p toast-simulator
B=target/release
mkdir -p "$DATA" "$MODELS"
$B/toast-solver dataset --problem rendezvous --samples "$SAMPLES" --seed 0 --out "$DATA/rendezvous"
$B/toast-solver dataset info "$DATA/rendezvous" --check | tail -2
train() {
  local name=$1; shift
  if [ -f "$MODELS/$name.json" ]; then echo "reproduce-rendezvous: $MODELS/$name.json exists, not retrained"; return; fi
  $B/toast-predictor train --data "$DATA/rendezvous" --arch ff --epochs "$EPOCHS" --lr-final 1e-4 --repair 1 \
    --out "$MODELS/$name" "$@"
}
train rendezvous-ff-mse --loss mse
train rendezvous-ff-lagrangian-mse --loss lagrangian-mse --lagrangian-unit spread --beta-l 1e-6 --beta-warmup $((EPOCHS / 2))
for m in rendezvous-ff-mse rendezvous-ff-lagrangian-mse; do
  $B/toast-lab eval --model "$MODELS/$m" --data "$DATA/rendezvous" --solve | grep -E "Reduction|success"
  # Fresh seeds, drawn now and recorded in MODEL.heldout/heldout.json.
  $B/toast-lab heldout --model "$MODELS/$m" --seeds 3 --count "$HELDOUT"
done
# The closed loop: the selecting predictor and the portfolio against the shift, on fresh
# scenario seeds (drawn now, recorded in each out/ folder's seeds.txt), two event mixes.
M=$MODELS/rendezvous-ff-lagrangian-mse
for mix in hold=10,thruster=15,nav=7 nav=5,thruster=12; do
  scripts/ab-seeds.sh --fresh "$AB_SEEDS" --problem rendezvous --scenarios "$AB_SCENARIOS" --cycles "$AB_CYCLES" \
    --events "$mix" --interleave --out "$AB_OUT/rendezvous-ab-${mix//[=,]/-}" shift "select:$M" "race:$M" | grep -E "ratio|mean IPOPT|median cycle"
done
