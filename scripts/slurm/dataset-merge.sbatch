#!/usr/bin/env bash
#SBATCH --open-mode=append
# After the shard array (--dependency=afterok): joins WORKDIR/NAME-shard-0..N-1 into
# WORKDIR/NAME with `toast-solver dataset merge` (shards of a dataset, or the shards of
# one relabel pass, whose counts it sums), then checks it with `dataset info --check`
# (counts, statuses, split, the KKT check of every stored optimum; exit 1 if one fails).
# The report is also written to WORKDIR/NAME.info.txt. Submitted by
# scripts/slurm/dataset.sh and scripts/slurm/relabel.sh:
#
#   sbatch --dependency=afterok:ARRAY dataset-merge.sbatch NAME N
#
# Resubmittable: a merge that finished is not redone (the check runs again); one that was
# killed before its dataset.json was written is merged again over what it left.
set -euo pipefail
USAGE="sbatch dataset-merge.sbatch NAME N"
source "${TOAST_ROOT:?submit with scripts/slurm/dataset.sh, which sets TOAST_ROOT}/scripts/slurm/lib-slurm.sh"
(($# == 2)) || usage_error "expected NAME N"
name=$1 n=$2
job_banner
out=$PWD/$name
if [[ -f $out/dataset.json ]]; then
  echo "slurm: $out is merged already"
else
  dirs=()
  for ((i = 0; i < n; i++)); do dirs+=("$PWD/$name-shard-$i"); done
  "$TOAST_BIN/toast-solver" dataset merge --out "$out" "${dirs[@]}"
fi
"$TOAST_BIN/toast-solver" dataset info "$out" --check | tee "$PWD/$name.info.txt"
echo "slurm: $out merged and checked, $(date -u +%FT%TZ)"
