#!/usr/bin/env bash
# Submits a training sweep to Slurm: architectures x losses x seeds as one array (a task
# trains one network and evaluates it), then a report job that depends on the array
# (afterok) and writes the comparison tables (toast-lab compare, scripts/compare-cv.py).
#
#   scripts/slurm/sweep.sh --workdir DIR --data DIR [--extra-data DIR]... [--archs "ff"]
#                          [--losses "mse lagrangian-mse"] [--seeds "0 1 2"] [--epochs E]
#                          [--max-samples N] [--eval-samples N] [--eval-solve] [--cpus C]
#                          [--only LIST] [--sbatch "SBATCH OPTIONS"]... [-- TRAIN FLAGS]
#
#   --workdir DIR    where everything goes, on shared storage: DIR/sweep.tsv (one task a
#                    line: ARCH LOSS SEED), DIR/models/PROBLEM-ARCH-LOSS-sSEED.{json,
#                    safetensors} and .eval/, DIR/compare/seed-<s>/, DIR/report.txt,
#                    DIR/logs/ (one log per task)
#   --data DIR       the dataset (its test split is every evaluation's)
#   --extra-data DIR joins the training set (toast-predictor train --extra-data), e.g. the
#                    relabeled visited set of scripts/slurm/visits.sh; repeatable
#   --archs, --losses, --seeds   blank-separated lists (defaults "ff", "mse
#                    lagrangian-mse", "0 1 2"); the first loss is the CV comparison's A
#   --epochs E       epochs (default 100); lagrangian losses ramp their weight over E/2
#                    (scripts/lib-recipe.sh, the shipped recipe)
#   --max-samples N  training samples (default all; a quick sweep)
#   --eval-samples N test samples per evaluation (default the whole test split)
#   --eval-solve     evaluations also solve cold and warm with IPOPT (toast-lab eval --solve)
#   --cpus C         CPUs per task (the trainer's --threads; default 2)
#   --only LIST      submit only these tasks (indices into DIR/sweep.tsv), with a new report
#   after --         the training flags of the recipe (default, rover: --lr-final 1e-4
#                    --floor-duals; PDG: --lr 1e-4 --lr-final 1e-5 --repair 3: those of
#                    scripts/reproduce-models.sh)
#
# Resubmission: the same command. A task whose model and evaluation exist is skipped, one
# whose model exists is only evaluated, and an interrupted training (killed, preempted,
# requeued) continues from its checkpoint of the last finished epoch: each task trains
# with `toast-predictor train --resume` (STEM.ckpt/ beside each model).
# TOAST_BIN: the binaries, toast-predictor built with training (its default features).
set -euo pipefail
USAGE="scripts/slurm/sweep.sh --workdir DIR --data DIR [--extra-data DIR]... [--archs LIST] [--losses LIST] [--seeds LIST] [--epochs E] [--max-samples N] [--eval-samples N] [--eval-solve] [--cpus C] [--only LIST] [--sbatch OPTS]... [-- TRAIN FLAGS]"
source "$(dirname "${BASH_SOURCE[0]}")/lib-slurm.sh"

DATA="" ARCHS="ff" LOSSES="mse lagrangian-mse" SEEDS="0 1 2" EPOCHS=100 MAX_SAMPLES="" EVAL_SAMPLES=- EVAL_SOLVE=-
CPUS=2 ONLY="" EXTRA=() TRAIN=()
while (($#)); do
  parse_submit_option "$@"
  if ((TAKEN)); then shift "$TAKEN"; continue; fi
  case "$1" in
    --data) need "$@"; DATA=$2; shift 2 ;;
    --extra-data) need "$@"; EXTRA+=("$2"); shift 2 ;;
    --archs) need "$@"; ARCHS=$2; shift 2 ;;
    --losses) need "$@"; LOSSES=$2; shift 2 ;;
    --seeds) need "$@"; SEEDS=$2; shift 2 ;;
    --epochs) need "$@"; EPOCHS=$2; shift 2 ;;
    --max-samples) need "$@"; MAX_SAMPLES=$2; shift 2 ;;
    --eval-samples) need "$@"; EVAL_SAMPLES=$2; shift 2 ;;
    --eval-solve) EVAL_SOLVE=solve; shift ;;
    --cpus) need "$@"; CPUS=$2; shift 2 ;;
    --only) need "$@"; ONLY=$2; shift 2 ;;
    --) shift; TRAIN=("$@"); break ;;
    -h | --help) sed -n '2,35p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) usage_error "unknown argument $1 (see --help)" ;;
  esac
done
[[ -n $DATA ]] || usage_error "--data is required"
[[ -f $DATA/dataset.json ]] || usage_error "--data $DATA holds no dataset (no dataset.json)"
DATA=$(realpath -- "$DATA")
read -r -a ARCH_LIST <<<"$ARCHS"
read -r -a LOSS_LIST <<<"$LOSSES"
read -r -a SEED_LIST <<<"$SEEDS"
((${#ARCH_LIST[@]})) || usage_error "--archs: give at least one architecture"
((${#LOSS_LIST[@]})) || usage_error "--losses: give at least one loss"
((${#SEED_LIST[@]})) || usage_error "--seeds: give at least one seed"
for a in "${ARCH_LIST[@]}"; do [[ $a =~ ^(ff|lstm|transformer)$ ]] || usage_error "--archs: '$a' is not ff, lstm or transformer"; done
for l in "${LOSS_LIST[@]}"; do
  [[ $l =~ ^(mse|primal-mse|lagrangian|lagrangian-grad|lagrangian-mse)$ ]] || usage_error "--losses: '$l' is not mse, primal-mse, lagrangian, lagrangian-grad or lagrangian-mse"
done
[[ $(printf '%s\n' "${LOSS_LIST[@]}" | sort | uniq -d) == "" ]] || usage_error "--losses: a loss is named twice"
for s in "${SEED_LIST[@]}"; do [[ $s =~ ^[0-9]+$ ]] || usage_error "--seeds: '$s' is not a seed (a non-negative integer)"; done
[[ $(printf '%s\n' "${SEED_LIST[@]}" | sort | uniq -d) == "" ]] || usage_error "--seeds: a seed is named twice"
[[ $EPOCHS =~ ^[1-9][0-9]*$ ]] || usage_error "--epochs $EPOCHS: a positive whole number"
[[ $CPUS =~ ^[1-9][0-9]*$ ]] || usage_error "--cpus $CPUS: a positive whole number"
[[ -z $MAX_SAMPLES || $MAX_SAMPLES =~ ^[1-9][0-9]*$ ]] || usage_error "--max-samples $MAX_SAMPLES: a positive whole number"
[[ $EVAL_SAMPLES == - || $EVAL_SAMPLES =~ ^[1-9][0-9]*$ ]] || usage_error "--eval-samples $EVAL_SAMPLES: a positive whole number"
[[ -z $ONLY || $ONLY =~ ^[0-9]+(-[0-9]+)?(,[0-9]+(-[0-9]+)?)*$ ]] || usage_error "--only $ONLY: indices like 2 or 1,3 or 0-2"
PROBLEM=$(sed -n 's/.*"problem": *"\([a-z]*\)".*/\1/p' "$DATA/dataset.json" | head -1)
[[ $PROBLEM == rover || $PROBLEM == pdg ]] || usage_error "--data $DATA: cannot read its problem"
if ((${#TRAIN[@]} == 0)); then
  if [[ $PROBLEM == pdg ]]; then TRAIN=(--lr 1e-4 --lr-final 1e-5 --repair 3); else TRAIN=(--lr-final 1e-4 --floor-duals); fi
fi
for d in "${EXTRA[@]}"; do
  [[ -f $d/dataset.json ]] || usage_error "--extra-data $d holds no dataset (no dataset.json)"
  TRAIN=(--extra-data "$(realpath -- "$d")" "${TRAIN[@]}")
done
for f in "${TRAIN[@]}"; do
  case "$f" in
    --data | --data=* | --arch | --arch=* | --loss | --loss=* | --seed | --seed=* | --epochs | --epochs=* | --threads | --threads=* | --out | --out=* | --resume)
      usage_error "$f: the tasks set --data, --arch, --loss, --seed, --epochs, --threads, --out and --resume themselves" ;;
  esac
done
[[ -n $MAX_SAMPLES ]] && TRAIN+=(--max-samples "$MAX_SAMPLES")
need_bin toast-predictor toast-lab
"$TOAST_BIN/toast-predictor" train --help >/dev/null 2>&1 ||
  { echo "sweep.sh: $TOAST_BIN/toast-predictor has no train command: build it with its default features (cargo build --release -p toast-predictor)" >&2; exit 2; }
lines=()
for arch in "${ARCH_LIST[@]}"; do
  for loss in "${LOSS_LIST[@]}"; do
    for seed in "${SEED_LIST[@]}"; do lines+=("$arch $loss $seed"); done
  done
done
for i in $(expand_list "$ONLY"); do
  ((i < ${#lines[@]})) || usage_error "--only $ONLY: index $i is not one of the ${#lines[@]} tasks"
done
setup_workdir
# A task reads its line of sweep.tsv when it starts: the list may change only while no
# task of an earlier sweep here is queued or running.
if [[ -f $WORKDIR/sweep.tsv ]] && ! printf '%s\n' "${lines[@]}" | cmp -s - "$WORKDIR/sweep.tsv" && [[ -n $(active_tasks train) ]]; then
  echo "sweep.sh: tasks of another sweep in $WORKDIR are still queued or running: wait for them, or give another --workdir" >&2
  exit 2
fi
printf '%s\n' "${lines[@]}" >"$WORKDIR/sweep.tsv"
# shellcheck disable=SC2046 # the indices are words
check_resubmission train $(expand_list "${ONLY:-0-$((${#lines[@]} - 1))}")

array=$(submit train --array="${ONLY:-0-$((${#lines[@]} - 1))}" --cpus-per-task="$CPUS" --requeue \
  "$TOAST_ROOT/scripts/slurm/train.sbatch" "$DATA" "$EPOCHS" "$EVAL_SAMPLES" "$EVAL_SOLVE" -- "${TRAIN[@]}")
report=$(submit sweep-report --cpus-per-task=1 --dependency="afterok:$array$WAIT_TOO" --kill-on-invalid-dep=yes \
  "$TOAST_ROOT/scripts/slurm/sweep-report.sbatch" "$DATA" "$EVAL_SAMPLES" "$EVAL_SOLVE")
echo "sweep.sh: ${#lines[@]} tasks (${ARCH_LIST[*]} x ${LOSS_LIST[*]} x seeds ${SEED_LIST[*]}, $EPOCHS epochs, $CPUS CPUs each): job $array -> report: job $report"
echo "sweep.sh: logs in $WORKDIR/logs; the comparison will be $WORKDIR/report.txt"
