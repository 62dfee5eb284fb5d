#!/usr/bin/env bash
#SBATCH --open-mode=append
# After the training array (afterok): evaluates any model of WORKDIR/sweep.tsv that has
# no evaluation yet, then writes the comparison: `toast-lab compare` of every loss and
# architecture, once per seed (WORKDIR/compare/seed-<s>/compare.md and its figures), and
# scripts/compare-cv.py's paired CV comparison of each loss against the first, per
# architecture over all seeds; all of it in WORKDIR/report.txt. Submitted by
# scripts/slurm/sweep.sh:
#
#   sbatch --dependency=afterok:ARRAY sweep-report.sbatch DATA EVAL_SAMPLES EVAL_SOLVE
set -euo pipefail
USAGE="sbatch sweep-report.sbatch DATA EVAL_SAMPLES EVAL_SOLVE"
source "${TOAST_ROOT:?submit with scripts/slurm/sweep.sh, which sets TOAST_ROOT}/scripts/slurm/lib-slurm.sh"
(($# == 3)) || usage_error "expected DATA EVAL_SAMPLES EVAL_SOLVE"
data=$1 eval_samples=$2 eval_solve=$3
job_banner
problem=$(sed -n 's/.*"problem": *"\([a-z]*\)".*/\1/p' "$data/dataset.json" | head -1)
ev=()
[[ $eval_samples != - ]] && ev+=(--max-samples "$eval_samples")
[[ $eval_solve == solve ]] && ev+=(--solve)
stem_of() { echo "$PWD/models/$problem-$1-$2-s$3"; }

ARCHS=() LOSSES=() SEEDS=()
while read -r arch loss seed; do
  stem=$(stem_of "$arch" "$loss" "$seed")
  [[ -f $stem.json ]] || { echo "sweep-report: $stem.json is missing: resubmit its task (scripts/slurm/sweep.sh ... --only)" >&2; exit 1; }
  if [[ ! -f $stem.eval/eval.json ]]; then
    "$TOAST_BIN/toast-lab" eval --model "$stem" --data "$data" "${ev[@]}" --out "$stem.eval" >"$stem.eval.md"
  fi
  [[ " ${ARCHS[*]} " == *" $arch "* ]] || ARCHS+=("$arch")
  [[ " ${LOSSES[*]} " == *" $loss "* ]] || LOSSES+=("$loss")
  [[ " ${SEEDS[*]} " == *" $seed "* ]] || SEEDS+=("$seed")
done <sweep.tsv

{
  echo "# Training sweep: ${#ARCHS[@]} architecture(s) (${ARCHS[*]}) x ${#LOSSES[@]} losses (${LOSSES[*]}) x ${#SEEDS[@]} seeds (${SEEDS[*]}), $problem, data $data"
  echo
  for seed in "${SEEDS[@]}"; do
    evals=()
    for arch in "${ARCHS[@]}"; do
      for loss in "${LOSSES[@]}"; do evals+=("$(stem_of "$arch" "$loss" "$seed").eval"); done
    done
    echo "## seed $seed: toast-lab compare"
    echo
    "$TOAST_BIN/toast-lab" compare "${evals[@]}" --out "$PWD/compare/seed-$seed"
  done
  for arch in "${ARCHS[@]}"; do
    a=()
    for seed in "${SEEDS[@]}"; do a+=("$(stem_of "$arch" "${LOSSES[0]}" "$seed").eval"); done
    for loss in "${LOSSES[@]:1}"; do
      b=()
      for seed in "${SEEDS[@]}"; do b+=("$(stem_of "$arch" "$loss" "$seed").eval"); done
      echo "## $arch: CV of $loss against ${LOSSES[0]} over seeds ${SEEDS[*]} (scripts/compare-cv.py)"
      echo
      if ((${#SEEDS[@]} > 1)); then
        python3 "$TOAST_ROOT/scripts/compare-cv.py" --a "${a[@]}" --b "${b[@]}"
      else
        python3 "$TOAST_ROOT/scripts/compare-cv.py" "${a[0]}" "${b[0]}"
      fi
      echo
    done
  done
} >report.txt.tmp
mv report.txt.tmp report.txt
cat report.txt
echo "slurm: $PWD/report.txt written, $(date -u +%FT%TZ)"
