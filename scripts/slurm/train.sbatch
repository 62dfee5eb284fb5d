#!/usr/bin/env bash
#SBATCH --requeue
#SBATCH --open-mode=append
# One array task of a training sweep: line $SLURM_ARRAY_TASK_ID of WORKDIR/sweep.tsv
# ("ARCH LOSS SEED") trained with `toast-predictor train --threads <the task's CPUs>`
# into WORKDIR/models/PROBLEM-ARCH-LOSS-sSEED.{json,safetensors}, then evaluated on the
# test split with `toast-lab eval` into STEM.eval/. Submitted by scripts/slurm/sweep.sh:
#
#   sbatch --array=0-<K-1> --cpus-per-task=C train.sbatch DATA EPOCHS EVAL_SAMPLES EVAL_SOLVE -- TRAIN FLAGS
#
# EVAL_SAMPLES: eval --max-samples, or "-" for the whole test split; EVAL_SOLVE: "solve"
# for eval --solve, or "-". The TRAIN FLAGS are the recipe's (the loss weights of
# scripts/lib-recipe.sh are added per loss here).
#
# Resumable: a task whose STEM.json and STEM.eval/eval.json exist is skipped; one whose
# model exists is only evaluated; otherwise training runs with --resume: it continues
# from the checkpoint STEM.ckpt/ of its last finished epoch if there is one (and ends
# with the model an uninterrupted run gives), and STEM.json is written last.
set -euo pipefail
USAGE="sbatch --array=0-<K-1> train.sbatch DATA EPOCHS EVAL_SAMPLES EVAL_SOLVE -- TRAIN FLAGS"
source "${TOAST_ROOT:?submit with scripts/slurm/sweep.sh, which sets TOAST_ROOT}/scripts/slurm/lib-slurm.sh"
source "$TOAST_ROOT/scripts/lib-recipe.sh"
(($# >= 5)) && [[ $5 == -- ]] || usage_error "expected DATA EPOCHS EVAL_SAMPLES EVAL_SOLVE -- TRAIN FLAGS"
data=$1 epochs=$2 eval_samples=$3 eval_solve=$4
shift 5
i=${SLURM_ARRAY_TASK_ID:?not a Slurm array task (submit with --array)}
read -r arch loss seed < <(sed -n "$((i + 1))p" sweep.tsv)
[[ -n ${seed:-} ]] || { echo "train.sbatch: sweep.tsv has no line $((i + 1))" >&2; exit 2; }
problem=$(sed -n 's/.*"problem": *"\([a-z]*\)".*/\1/p' "$data/dataset.json" | head -1)
stem=$PWD/models/$problem-$arch-$loss-s$seed
job_banner
if [[ -f $stem.json && -f $stem.eval/eval.json ]]; then
  echo "slurm: $stem is trained and evaluated already"
  exit 0
fi
mkdir -p models
start=$(date +%s.%N)
if [[ -f $stem.json ]]; then
  echo "slurm: $stem.json exists: evaluating it"
else
  # shellcheck disable=SC2046 # the loss flags are words
  "$TOAST_BIN/toast-predictor" train --data "$data" --arch "$arch" --loss "$loss" --seed "$seed" --epochs "$epochs" \
    --threads "$(alloc_cpus)" $(loss_flags "$problem" "$loss" "$epochs") "$@" --resume --out "$stem"
  echo "slurm: trained $stem in $(since "$start") s"
fi
ev=()
[[ $eval_samples != - ]] && ev+=(--max-samples "$eval_samples")
[[ $eval_solve == solve ]] && ev+=(--solve)
"$TOAST_BIN/toast-lab" eval --model "$stem" --data "$data" "${ev[@]}" --out "$stem.eval" >"$stem.eval.md"
echo "slurm: $arch $loss seed $seed done in $(since "$start") s, $(date -u +%FT%TZ)"
