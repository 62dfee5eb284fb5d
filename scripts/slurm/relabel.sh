#!/usr/bin/env bash
# Submits one relabel pass of a dataset to Slurm: an array of N tasks (`toast-lab relabel
# --shard $SLURM_ARRAY_TASK_ID/N`: each re-solves one shard's records from MODEL's warm
# starts), then a merge job that depends on the array (afterok) and joins the relabeled
# shards into one dataset, the pass's counts summed (`dataset merge`), then checks it
# (`dataset info --check`).
#
#   scripts/slurm/relabel.sh --workdir DIR --data DIR --model STEM [--name NAME] [--tasks N]
#                            [--only LIST] [--after JOB] [--sbatch "SBATCH OPTIONS"]...
#
#   --workdir DIR  where everything goes, on storage every node sees: DIR/NAME-shard-<i>/
#                  (each task's relabeled shard), DIR/NAME/ (merged), DIR/NAME.info.txt
#                  (its check), DIR/logs/, DIR/jobs.log
#   --data DIR     the dataset to relabel (a merged or single-machine one); it may not
#                  exist yet with --after
#   --model STEM   the model whose warm starts re-solve the records (STEM.json)
#   --name NAME    the relabeled dataset's folder name (default: DATA's name + -relabel)
#   --tasks N      array tasks = shards of the pass (default 4; one CPU each)
#   --only LIST    submit only these array indices (2 or 1,3 or 0-2), with a new merge
#   --after JOB    the array waits for job JOB (afterok), e.g. dataset.sh's merge
#   --sbatch OPTS  passed to every sbatch call (see scripts/slurm/dataset.sh)
#
# The merged set holds the labels of one `toast-lab relabel` pass over DATA (tested:
# scripts/slurm/test-single-node.sh). Resubmission: the same command (or --only LIST);
# finished shards exit at once, killed ones continue from their chunks. TOAST_BIN: the
# binaries (default TOAST_ROOT/target/release).
set -euo pipefail
USAGE="scripts/slurm/relabel.sh --workdir DIR --data DIR --model STEM [--name NAME] [--tasks N] [--only LIST] [--after JOB] [--sbatch OPTS]..."
source "$(dirname "${BASH_SOURCE[0]}")/lib-slurm.sh"

DATA="" MODEL="" NAME="" TASKS=4 ONLY="" AFTER=""
while (($#)); do
  parse_submit_option "$@"
  if ((TAKEN)); then shift "$TAKEN"; continue; fi
  case "$1" in
    --data) need "$@"; DATA=$2; shift 2 ;;
    --model) need "$@"; MODEL=$2; shift 2 ;;
    --name) need "$@"; NAME=$2; shift 2 ;;
    --tasks) need "$@"; TASKS=$2; shift 2 ;;
    --only) need "$@"; ONLY=$2; shift 2 ;;
    --after) need "$@"; AFTER=$2; shift 2 ;;
    -h | --help) sed -n '2,27p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) usage_error "unknown argument $1 (see --help)" ;;
  esac
done
[[ -n $DATA && -n $MODEL ]] || usage_error "--data and --model are required"
[[ -n $AFTER || -f $DATA/dataset.json ]] || usage_error "--data $DATA holds no dataset (no dataset.json)"
[[ -f $MODEL.json ]] || usage_error "--model $MODEL: no $MODEL.json"
DATA=$(realpath -m -- "$DATA") MODEL=$(realpath -- "$MODEL")
NAME=${NAME:-$(basename "$DATA")-relabel}
[[ $TASKS =~ ^[1-9][0-9]*$ ]] || usage_error "--tasks $TASKS: a positive whole number"
[[ $NAME =~ ^[A-Za-z0-9._-]+$ ]] || usage_error "--name $NAME: letters, digits, . _ - only"
[[ -z $ONLY || $ONLY =~ ^[0-9]+(-[0-9]+)?(,[0-9]+(-[0-9]+)?)*$ ]] || usage_error "--only $ONLY: indices like 2 or 1,3 or 0-2"
[[ -z $AFTER || $AFTER =~ ^[0-9]+(_[0-9]+)?$ ]] || usage_error "--after $AFTER: a job id"
for i in $(expand_list "$ONLY"); do
  ((i < TASKS)) || usage_error "--only $ONLY: index $i is not one of the $TASKS tasks"
done
need_bin toast-lab toast-solver
setup_workdir
[[ $DATA != "$WORKDIR/$NAME" ]] || usage_error "--name $NAME: that is the dataset relabeled"

# shellcheck disable=SC2046 # the indices are words
check_resubmission "$NAME-shard" $(expand_list "${ONLY:-0-$((TASKS - 1))}")
DEP=()
[[ -n $AFTER ]] && DEP=(--dependency="afterok:$AFTER" --kill-on-invalid-dep=yes)
array=$(submit "$NAME-shard" --array="${ONLY:-0-$((TASKS - 1))}" --cpus-per-task=1 --requeue "${DEP[@]}" \
  "$TOAST_ROOT/scripts/slurm/relabel-shard.sbatch" "$DATA" "$MODEL" "$NAME" "$TASKS")
merge=$(submit "$NAME-merge" --cpus-per-task=1 --dependency="afterok:$array$WAIT_TOO" --kill-on-invalid-dep=yes \
  "$TOAST_ROOT/scripts/slurm/dataset-merge.sbatch" "$NAME" "$TASKS")
echo "relabel.sh: relabel of $DATA from $MODEL: job $array (tasks ${ONLY:-0-$((TASKS - 1))} of $TASKS) -> merge + check: job $merge${WAIT_TOO:+ (it also waits for the earlier tasks$(echo "$WAIT_TOO" | tr : " "))}"
echo "relabel.sh: logs in $WORKDIR/logs; the relabeled dataset will be $WORKDIR/$NAME"
