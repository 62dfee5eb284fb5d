#!/usr/bin/env bash
# Submits a dataset to Slurm: an array of N shard tasks (`toast-solver dataset --shard
# $SLURM_ARRAY_TASK_ID/N`), then a merge job that depends on the array (afterok) and
# checks the merged set (`dataset info --check`), then optionally one relabel pass,
# sharded the same way (scripts/slurm/relabel.sh).
#
#   scripts/slurm/dataset.sh --workdir DIR [--name NAME] [--tasks N] [--cpus C]
#                            [--only LIST] [--after JOB] [--relabel MODEL]
#                            [--sbatch "SBATCH OPTIONS"]... -- DATASET FLAGS
#
#   --workdir DIR    where everything goes, on storage every node sees (not /tmp):
#                    DIR/NAME-shard-<i>/ (each task's shard), DIR/NAME/ (merged),
#                    DIR/NAME.info.txt (its check), DIR/logs/ (one log per task),
#                    DIR/jobs.log (the jobs submitted)
#   --name NAME      the dataset's folder name (default dataset)
#   --tasks N        array tasks = shards (default 4)
#   --cpus C         CPUs per task (sbatch --cpus-per-task; the task's --jobs; default 1)
#   --only LIST      submit only these array indices (sbatch --array syntax: 2 or 1,3 or
#                    0-2), with a new merge: for resubmitting killed tasks
#   --after JOB      the array waits for job JOB (afterok), e.g. visits.sh's collect job
#   --relabel MODEL  after the merge, one `toast-lab relabel` pass from MODEL's warm
#                    starts as an array of N tasks of one CPU (relabel --shard i/N) and
#                    its merge into DIR/NAME-relabel (scripts/slurm/relabel.sh)
#   --sbatch OPTS    passed to every sbatch call (split at blanks), e.g.
#                    --sbatch "--partition=short --account=abc --time=2:00:00"; the
#                    SBATCH_* environment variables (SBATCH_PARTITION, ...) work too
#   after --         the `toast-solver dataset` flags that decide the records: --problem,
#                    --samples, --seed, --chunk-size, --max-iter, --instances FILE, ...
#                    (not --shard, --out or --jobs: this script sets them)
#
# Resubmission: run the same command again (or with --only LIST). Finished shards exit at
# once, killed or preempted ones resume from their chunks, the merge runs once the array
# has succeeded (and the earlier tasks still queued, such as a requeued one; a task still
# queued or running is not submitted twice). A merge or relabel whose dependency failed is cancelled by Slurm
# (--kill-on-invalid-dep). TOAST_BIN: the binaries (default TOAST_ROOT/target/release).
set -euo pipefail
USAGE="scripts/slurm/dataset.sh --workdir DIR [--name NAME] [--tasks N] [--cpus C] [--only LIST] [--after JOB] [--relabel MODEL] [--sbatch OPTS]... -- DATASET FLAGS"
source "$(dirname "${BASH_SOURCE[0]}")/lib-slurm.sh"

NAME=dataset TASKS=4 CPUS=1 ONLY="" AFTER="" RELABEL="" FLAGS=()
while (($#)); do
  parse_submit_option "$@"
  if ((TAKEN)); then shift "$TAKEN"; continue; fi
  case "$1" in
    --name) need "$@"; NAME=$2; shift 2 ;;
    --tasks) need "$@"; TASKS=$2; shift 2 ;;
    --cpus) need "$@"; CPUS=$2; shift 2 ;;
    --only) need "$@"; ONLY=$2; shift 2 ;;
    --after) need "$@"; AFTER=$2; shift 2 ;;
    --relabel) need "$@"; RELABEL=$2; shift 2 ;;
    --) shift; FLAGS=("$@"); break ;;
    -h | --help) sed -n '2,34p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) usage_error "unknown argument $1 (see --help)" ;;
  esac
done
[[ $TASKS =~ ^[1-9][0-9]*$ ]] || usage_error "--tasks $TASKS: a positive whole number"
[[ $CPUS =~ ^[1-9][0-9]*$ ]] || usage_error "--cpus $CPUS: a positive whole number"
[[ $NAME =~ ^[A-Za-z0-9._-]+$ ]] || usage_error "--name $NAME: letters, digits, . _ - only"
[[ -z $ONLY || $ONLY =~ ^[0-9]+(-[0-9]+)?(,[0-9]+(-[0-9]+)?)*$ ]] || usage_error "--only $ONLY: indices like 2 or 1,3 or 0-2"
[[ -z $AFTER || $AFTER =~ ^[0-9]+(_[0-9]+)?$ ]] || usage_error "--after $AFTER: a job id"
((${#FLAGS[@]})) || usage_error "give the dataset flags after -- (e.g. -- --problem rover --samples 7200)"
for k in "${!FLAGS[@]}"; do
  case "${FLAGS[$k]}" in
    --shard | --shard=* | --out | --out=* | --jobs | --jobs=*) usage_error "${FLAGS[$k]}: this script sets --shard, --out and --jobs itself" ;;
    # The tasks run in --workdir: the list's path is made absolute here.
    --instances=*) FLAGS[k]=--instances=$(realpath -m -- "${FLAGS[$k]#--instances=}") ;;
    --instances) ((k + 1 < ${#FLAGS[@]})) && FLAGS[k + 1]=$(realpath -m -- "${FLAGS[$((k + 1))]}") ;;
  esac
done
need_bin toast-solver
if [[ -n $RELABEL ]]; then
  [[ -f $RELABEL.json ]] || usage_error "--relabel $RELABEL: no $RELABEL.json"
  RELABEL=$(realpath -- "$RELABEL")
  need_bin toast-lab
fi
for i in $(expand_list "$ONLY"); do
  ((i < TASKS)) || usage_error "--only $ONLY: index $i is not one of the $TASKS tasks"
done
setup_workdir
[[ -e $WORKDIR/$NAME/dataset.json ]] && echo "dataset.sh: $WORKDIR/$NAME is merged already: the tasks will find their shards complete" >&2

# shellcheck disable=SC2046 # the indices are words
check_resubmission "$NAME-shard" $(expand_list "${ONLY:-0-$((TASKS - 1))}")
DEP=()
[[ -n $AFTER ]] && DEP=(--dependency="afterok:$AFTER" --kill-on-invalid-dep=yes)
array=$(submit "$NAME-shard" --array="${ONLY:-0-$((TASKS - 1))}" --cpus-per-task="$CPUS" --requeue "${DEP[@]}" \
  "$TOAST_ROOT/scripts/slurm/dataset-shard.sbatch" "$NAME" "$TASKS" -- "${FLAGS[@]}")
merge=$(submit "$NAME-merge" --cpus-per-task=1 --dependency="afterok:$array$WAIT_TOO" --kill-on-invalid-dep=yes \
  "$TOAST_ROOT/scripts/slurm/dataset-merge.sbatch" "$NAME" "$TASKS")
echo "dataset.sh: shards: job $array (tasks ${ONLY:-0-$((TASKS - 1))} of $TASKS, $CPUS CPU(s) each) -> merge + check: job $merge${WAIT_TOO:+ (it also waits for the earlier tasks$(echo "$WAIT_TOO" | tr : " "))}"
if [[ -n $RELABEL ]]; then
  sbatch_opts=()
  ((${#SBATCH_ARGS[@]})) && sbatch_opts=(--sbatch "${SBATCH_ARGS[*]}")
  "$TOAST_ROOT/scripts/slurm/relabel.sh" --workdir "$WORKDIR" --data "$WORKDIR/$NAME" --model "$RELABEL" \
    --name "$NAME-relabel" --tasks "$TASKS" --after "$merge" "${sbatch_opts[@]}"
fi
echo "dataset.sh: logs in $WORKDIR/logs; the dataset will be $WORKDIR/$NAME"
