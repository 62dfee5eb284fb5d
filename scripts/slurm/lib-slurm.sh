# shellcheck shell=bash
# Shared by the Slurm scripts (sourced): where the repository and the binaries are, what
# the task's allocation holds, and how the submitters call sbatch.
#
# Slurm runs a batch script from its own spool copy, not from the repository, so the
# submitters (dataset.sh, visits.sh, sweep.sh) export TOAST_ROOT (this checkout, on
# storage every node sees) and TOAST_BIN (the binaries; default $TOAST_ROOT/target/release)
# and submit with --export=ALL; every job script sources this file from $TOAST_ROOT.
# Nothing here assumes a shared /tmp: every path is under the --workdir given.

source "$(dirname "${BASH_SOURCE[0]}")/../lib-cli.sh"
# Absolute: the jobs run in --workdir.
TOAST_ROOT=$(realpath -m -- "${TOAST_ROOT:-$CLI_ROOT}")
TOAST_BIN=$(realpath -m -- "${TOAST_BIN:-$TOAST_ROOT/target/release}")
export TOAST_ROOT TOAST_BIN

# Fails unless the binaries named exist: need_bin NAME...
need_bin() {
  local b
  for b in "$@"; do
    [[ -x $TOAST_BIN/$b ]] || { echo "$(basename "$0"): $TOAST_BIN/$b is missing (set TOAST_BIN to the directory of the release binaries)" >&2; exit 2; }
  done
}

# The CPUs this task may use: Slurm's --cpus-per-task, else those the process may run on.
alloc_cpus() {
  if [[ -n ${SLURM_CPUS_PER_TASK:-} ]]; then echo "$SLURM_CPUS_PER_TASK"; else nproc; fi
}

# The cores this task is bound to, as a taskset list (`0,1`, `4-7`): the CPU affinity
# Slurm gave the batch step (TaskPlugin=task/affinity or task/cgroup bind it to its
# allocation). A task that may run on more CPUs than it was allocated is not bound
# (TaskPlugin=task/none): it still pins to what it may use, and says so.
alloc_cores() {
  local list count
  list=$(taskset -pc $$ | sed 's/.*: *//')
  count=$(taskset -c "$list" nproc)
  if ((count > $(alloc_cpus))); then
    echo "$(basename "$0"): warning: this task may run on $count CPUs ($list) but was allocated $(alloc_cpus): Slurm does not bind tasks here (TaskPlugin=task/none?); pinning to all $count" >&2
  fi
  echo "$list"
}

# The indices of an sbatch --array list (`2`, `1,3`, `0-2`), one a line.
expand_list() {
  local part
  for part in ${1//,/ }; do
    if [[ $part == *-* ]]; then seq "${part%-*}" "${part#*-}"; else echo "$part"; fi
  done
}

# Seconds since a `date +%s.%N` mark, to a tenth: since MARK
since() { awk -v a="$1" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }'; }

# For the tests' timings: the processes busy on this machine right now (over half a
# second, top's second frame; 20% of a core or more), as "busy processes: rustc x2".
others() {
  local busy
  busy=$(top -b -n 2 -d 0.5 | awk '/^top -/ { frame++ } frame == 2 && $1 ~ /^[0-9]+$/ && $9 + 0 >= 20 && $12 != "top" { print $12 }' |
    sort | uniq -c | awk '{ printf "%s%s x%s", sep, $2, $1; sep = ", " }')
  echo "busy processes: ${busy:-none}"
}

# One line that says where and when a task runs (the first line of each task's log).
job_banner() {
  echo "slurm: job ${SLURM_JOB_ID:-none}${SLURM_ARRAY_TASK_ID:+ (array ${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID})}${SLURM_RESTART_COUNT:+, restart $SLURM_RESTART_COUNT}" \
    "on $(hostname -s), $(alloc_cpus) CPUs, cores $(taskset -pc $$ | sed 's/.*: *//'), started $(date -u +%FT%TZ)"
}

# The submitters' common options. parse_submit_option reads one from "$@" and sets TAKEN
# to the words it used (0: not one of them).
WORKDIR="" SBATCH_ARGS=()
parse_submit_option() {
  local -a more
  TAKEN=2
  case "$1" in
    --workdir) need "$@"; WORKDIR=$2 ;;
    # Options for every sbatch call, split at blanks: --sbatch "--partition=short --account=abc".
    --sbatch) (($# >= 2)) || usage_error "--sbatch needs a value"; read -r -a more <<<"$2"; SBATCH_ARGS+=("${more[@]}") ;;
    *) TAKEN=0 ;;
  esac
}

# After parsing: the work directory made absolute, its logs folder made, sbatch found.
setup_workdir() {
  [[ -n $WORKDIR ]] || usage_error "--workdir is required (a folder on storage every node sees)"
  command -v sbatch >/dev/null || { echo "$(basename "$0"): sbatch not found: run this on a Slurm login node" >&2; exit 2; }
  mkdir -p -- "$WORKDIR/logs"
  WORKDIR=$(realpath -- "$WORKDIR")
}

# The array tasks of the jobs named NAME submitted from WORKDIR (WORKDIR/jobs.log) that
# are still queued or running, one squeue id (JOB_TASK) a line: active_tasks NAME
active_tasks() {
  local ids
  ids=$(awk -v n="$1" '$3 == n { print $2 }' "$WORKDIR/jobs.log" 2>/dev/null | paste -sd, -)
  [[ -n $ids ]] || return 0
  squeue -h -r -j "$ids" -o %i 2>/dev/null || true
}

# Before resubmitting tasks of the array named NAME: refuses indices whose earlier task
# is still queued or running (two runs of one task would do the same work twice), and
# sets WAIT_TOO to the earlier tasks still active (":id:id", for the final job's afterok:
# it must wait for them as well). check_resubmission NAME INDEX...
check_resubmission() {
  local name=$1 id i
  shift
  WAIT_TOO=""
  for id in $(active_tasks "$name"); do
    for i in "$@"; do
      [[ $id != *_"$i" ]] || { echo "$(basename "$0"): task $i of $name is still queued or running (job $id): not submitted again; wait for it or scancel it" >&2; exit 2; }
    done
    WAIT_TOO+=":$id"
  done
}

# Submits a job and prints its id: submit NAME SBATCH-OPTIONS... SCRIPT ARGS... Logs go to
# WORKDIR/logs/NAME-JOB[_TASK].out, appended to (a requeued or resubmitted task keeps
# its earlier lines). The job is recorded in WORKDIR/jobs.log.
submit() {
  local name=$1 id
  shift
  local log="$WORKDIR/logs/$name-%j.out"
  [[ " $* " == *" --array="* ]] && log="$WORKDIR/logs/$name-%A_%a.out"
  id=$(sbatch --parsable --export=ALL --job-name="$name" --chdir="$WORKDIR" --output="$log" --open-mode=append \
    "${SBATCH_ARGS[@]}" "$@") || { echo "$(basename "$0"): sbatch failed for $name" >&2; exit 1; }
  id=${id%%;*}
  echo "$(date -u +%FT%TZ) $id $name" >>"$WORKDIR/jobs.log"
  echo "$id"
}
