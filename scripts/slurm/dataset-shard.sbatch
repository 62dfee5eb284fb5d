#!/usr/bin/env bash
#SBATCH --requeue
#SBATCH --open-mode=append
# One array task of a sharded dataset: shard $SLURM_ARRAY_TASK_ID of N, solved by
# `toast-solver dataset` with --jobs the task's CPUs into WORKDIR/NAME-shard-<i>.
# Submitted by scripts/slurm/dataset.sh (which exports TOAST_ROOT and TOAST_BIN and runs
# the job in WORKDIR):
#
#   sbatch --array=0-<N-1> --cpus-per-task=C dataset-shard.sbatch NAME N -- DATASET FLAGS
#
# Resumable: a killed, preempted (requeued) or resubmitted task runs the same command,
# which keeps the chunks already written and solves the rest; a finished shard exits at
# once ("is complete").
set -euo pipefail
USAGE="sbatch --array=0-<N-1> dataset-shard.sbatch NAME N -- DATASET FLAGS"
source "${TOAST_ROOT:?submit with scripts/slurm/dataset.sh, which sets TOAST_ROOT}/scripts/slurm/lib-slurm.sh"
(($# >= 3)) && [[ $3 == -- ]] || usage_error "expected NAME N -- DATASET FLAGS"
name=$1 n=$2
shift 3
i=${SLURM_ARRAY_TASK_ID:?not a Slurm array task (submit with --array)}
job_banner
start=$(date +%s.%N)
"$TOAST_BIN/toast-solver" dataset "$@" --shard "$i/$n" --jobs "$(alloc_cpus)" --out "$PWD/$name-shard-$i"
echo "slurm: shard $i/$n of $name done in $(since "$start") s, $(date -u +%FT%TZ)"
