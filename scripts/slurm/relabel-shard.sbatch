#!/usr/bin/env bash
#SBATCH --requeue
#SBATCH --open-mode=append
# One array task of a sharded relabel pass: the records of shard $SLURM_ARRAY_TASK_ID of
# N of the dataset DATA, re-solved from MODEL's warm starts by `toast-lab relabel --shard
# i/N` (one process, one solve at a time: MUMPS is not thread-safe) into
# WORKDIR/NAME-shard-<i>. Submitted by scripts/slurm/relabel.sh (which exports TOAST_ROOT
# and TOAST_BIN and runs the job in WORKDIR):
#
#   sbatch --array=0-<N-1> relabel-shard.sbatch DATA MODEL NAME N
#
# Resumable: relabel writes each chunk when it is done and dataset.json last, so a
# killed, preempted (requeued) or resubmitted task runs the same command, which keeps the
# chunks written and solves the rest; a finished shard exits at once.
set -euo pipefail
USAGE="sbatch --array=0-<N-1> relabel-shard.sbatch DATA MODEL NAME N"
source "${TOAST_ROOT:?submit with scripts/slurm/relabel.sh, which sets TOAST_ROOT}/scripts/slurm/lib-slurm.sh"
(($# == 4)) || usage_error "expected DATA MODEL NAME N"
data=$1 model=$2 name=$3 n=$4
i=${SLURM_ARRAY_TASK_ID:?not a Slurm array task (submit with --array)}
job_banner
out=$PWD/$name-shard-$i
if [[ -f $out/dataset.json ]]; then
  echo "slurm: $out is relabeled already"
  exit 0
fi
start=$(date +%s.%N)
"$TOAST_BIN/toast-lab" relabel --model "$model" --data "$data" --shard "$i/$n" --out "$out"
echo "slurm: relabel of shard $i/$n of $data done in $(since "$start") s, $(date -u +%FT%TZ)"
