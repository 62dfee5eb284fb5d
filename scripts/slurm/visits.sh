#!/usr/bin/env bash
# Submits the closed-loop visits of scripts/dagger.sh to Slurm: one array task per
# visited seed (one pipeline run, its three processes pinned inside the task's
# allocation), a collect job writing their instance list, and with --data the solving of
# that list as a sharded dataset (scripts/slurm/dataset.sh --instances) with one relabel
# pass from --model's warm starts.
#
#   scripts/slurm/visits.sh --workdir DIR --model STEM --visit SEEDS@EVENTS... [--predictor P]
#                           [--scenarios 12] [--cycles N] [--deadline-ms MS] [--cpus 2]
#                           [--data DIR [--tasks N] [--solve-cpus C]] [--only LIST]
#                           [--sbatch "SBATCH OPTIONS"]...
#
#   --workdir DIR    where everything goes, on shared storage, in scripts/dagger.sh's
#                    layout: DIR/visit-<seed>/ and .log, DIR/instances.jsonl, and with
#                    --data DIR/visited-shard-<i>/, DIR/visited/ (merged), DIR/visited-relabel/
#   --model STEM     the model that relabels the visited instances and by default the
#                    predictor the loops run (select:STEM); its problem is the loops'
#   --visit SEEDS@EVENTS  as scripts/dagger.sh: a task per seed with those scenario
#                    events, repeatable (dagger.sh's defaults, rover:
#                    --visit 2,3,4,5,6@goal=10,obstacle=15,slip=25 --visit 7,8@none)
#   --predictor P    the loops' predictor (default select:STEM)
#   --scenarios N, --cycles N, --deadline-ms MS   as scripts/dagger.sh
#   --cpus C         CPUs per visit task (default 2: the three processes share them)
#   --data DIR       the open-loop dataset: its dataset.json's max_iter solves the visited
#                    list, as dagger.sh does; without --data only the visits are submitted
#   --tasks N, --solve-cpus C   shards and CPUs per shard of the solving (default 4, 1)
#   --only LIST      submit only these visit tasks (indices into DIR/visits.tsv)
#   --sbatch OPTS    passed to every sbatch call (see scripts/slurm/dataset.sh)
#
# Then train on --data plus DIR/visited-relabel (toast-predictor train --extra-data, or
# scripts/slurm/sweep.sh --extra-data), or let scripts/dagger.sh finish the round here:
# `scripts/dagger.sh --data DATA --model STEM --out DIR` takes the visits of
# DIR/visits.tsv, keeps the visited, solved and relabeled sets these jobs wrote and
# trains. Resubmission: the same command; complete visits are skipped, solving and
# relabeling resume. TOAST_BIN: the binaries (default TOAST_ROOT/target/release).
set -euo pipefail
USAGE="scripts/slurm/visits.sh --workdir DIR --model STEM --visit SEEDS@EVENTS... [--predictor P] [--scenarios N] [--cycles N] [--deadline-ms MS] [--cpus C] [--data DIR [--tasks N] [--solve-cpus C]] [--only LIST] [--sbatch OPTS]..."
source "$(dirname "${BASH_SOURCE[0]}")/lib-slurm.sh"

MODEL="" PREDICTOR="" SCENARIOS=12 CYCLES=- DEADLINE=- CPUS=2 DATA="" TASKS=4 SOLVE_CPUS=1 ONLY="" VISITS=()
while (($#)); do
  parse_submit_option "$@"
  if ((TAKEN)); then shift "$TAKEN"; continue; fi
  case "$1" in
    --model) need "$@"; MODEL=$2; shift 2 ;;
    --visit) need "$@"; VISITS+=("$2"); shift 2 ;;
    --predictor) need "$@"; PREDICTOR=$2; shift 2 ;;
    --scenarios) need "$@"; SCENARIOS=$2; shift 2 ;;
    --cycles) need "$@"; CYCLES=$2; shift 2 ;;
    --deadline-ms) need "$@"; DEADLINE=$2; shift 2 ;;
    --cpus) need "$@"; CPUS=$2; shift 2 ;;
    --data) need "$@"; DATA=$2; shift 2 ;;
    --tasks) need "$@"; TASKS=$2; shift 2 ;;
    --solve-cpus) need "$@"; SOLVE_CPUS=$2; shift 2 ;;
    --only) need "$@"; ONLY=$2; shift 2 ;;
    -h | --help) sed -n '2,34p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) usage_error "unknown argument $1 (see --help)" ;;
  esac
done
[[ -n $MODEL ]] || usage_error "--model is required"
[[ -f $MODEL.json ]] || usage_error "--model $MODEL: no $MODEL.json"
MODEL=$(realpath -- "$MODEL")
((${#VISITS[@]})) || usage_error "give the visits: --visit SEEDS@EVENTS (e.g. --visit 2,3@goal=10 --visit 7@none)"
for v in "$SCENARIOS" "$CPUS" "$TASKS" "$SOLVE_CPUS"; do
  [[ $v =~ ^[1-9][0-9]*$ ]] || usage_error "$v: --scenarios, --cpus, --tasks and --solve-cpus take positive whole numbers"
done
[[ $CYCLES == - || $CYCLES =~ ^[1-9][0-9]*$ ]] || usage_error "--cycles $CYCLES: a positive whole number"
[[ $DEADLINE == - || $DEADLINE =~ ^[1-9][0-9]*$ ]] || usage_error "--deadline-ms $DEADLINE: a positive whole number of ms"
[[ -z $ONLY || $ONLY =~ ^[0-9]+(-[0-9]+)?(,[0-9]+(-[0-9]+)?)*$ ]] || usage_error "--only $ONLY: indices like 2 or 1,3 or 0-2"
PROBLEM=$(sed -n 's/.*"problem":"\([a-z]*\)".*/\1/p' "$MODEL.json" | head -1)
[[ $PROBLEM == rover || $PROBLEM == pdg ]] || usage_error "--model $MODEL: cannot read its problem"
PREDICTOR=${PREDICTOR:-select:$MODEL}
[[ $PREDICTOR == cold || $PREDICTOR == shift ]] || { p=${PREDICTOR#select:}; PREDICTOR=${PREDICTOR%"$p"}$(realpath -m -- "$p"); }
SEEDS=() LINES=()
for v in "${VISITS[@]}"; do
  [[ $v =~ ^[0-9]+(,[0-9]+)*@[a-z0-9=,]+$ ]] || usage_error "--visit $v: write SEEDS@EVENTS, like 2,3@goal=10 or 7@none"
  for s in $(echo "${v%@*}" | tr , ' '); do
    ((s > 1)) || echo "visits.sh: warning: seed $s is one the evaluations use (0: A/B, 1: merit validation)" >&2
    SEEDS+=("$s")
    LINES+=("$s ${v#*@}")
  done
done
[[ $(printf '%s\n' "${SEEDS[@]}" | sort | uniq -d) == "" ]] || usage_error "a seed is visited twice"
for i in $(expand_list "$ONLY"); do
  ((i < ${#SEEDS[@]})) || usage_error "--only $ONLY: index $i is not one of the ${#SEEDS[@]} visits"
done
MAX_ITER=""
if [[ -n $DATA ]]; then
  [[ -f $DATA/dataset.json ]] || usage_error "--data $DATA holds no dataset (no dataset.json)"
  MAX_ITER=$(sed -n 's/.*"max_iter":\([0-9]*\).*/\1/p' "$DATA/dataset.json" | head -1)
  [[ -n $MAX_ITER ]] || usage_error "--data $DATA: its dataset.json records no max_iter"
fi
need_bin toast-simulator toast-predictor toast-solver
setup_workdir
# scripts/dagger.sh --out WORKDIR continues from what these jobs leave (it takes only
# folders with this mark).
[[ -e $WORKDIR/$OUT_MARK ]] || echo "written by scripts/slurm/visits.sh; scripts/dagger.sh --out here continues from it" >"$WORKDIR/$OUT_MARK"
if [[ -f $WORKDIR/visits.tsv ]] && ! printf '%s\n' "${LINES[@]}" | cmp -s - "$WORKDIR/visits.tsv"; then
  [[ ! -e $WORKDIR/instances.jsonl && -z $(active_tasks visit) ]] ||
    { echo "visits.sh: $WORKDIR was visited with other --visit lists ($WORKDIR/visits.tsv), or its visits are still queued: give a new --workdir" >&2; exit 2; }
fi
printf '%s\n' "${LINES[@]}" >"$WORKDIR/visits.tsv"

# shellcheck disable=SC2046 # the indices are words
check_resubmission visit $(expand_list "${ONLY:-0-$((${#SEEDS[@]} - 1))}")
visits=$(submit visit --array="${ONLY:-0-$((${#SEEDS[@]} - 1))}" --cpus-per-task="$CPUS" --requeue \
  "$TOAST_ROOT/scripts/slurm/visit.sbatch" "$PROBLEM" "$PREDICTOR" "$SCENARIOS" "$CYCLES" "$DEADLINE")
collect=$(submit collect-visits --cpus-per-task=1 --dependency="afterok:$visits$WAIT_TOO" --kill-on-invalid-dep=yes \
  "$TOAST_ROOT/scripts/slurm/collect-visits.sbatch")
echo "visits.sh: visits of seeds ${SEEDS[*]} ($PROBLEM, predictor $PREDICTOR): job $visits ($CPUS CPUs a task) -> instance list: job $collect"
if [[ -n $DATA ]]; then
  sbatch_opts=()
  ((${#SBATCH_ARGS[@]})) && sbatch_opts=(--sbatch "${SBATCH_ARGS[*]}")
  "$TOAST_ROOT/scripts/slurm/dataset.sh" --workdir "$WORKDIR" --name visited --tasks "$TASKS" --cpus "$SOLVE_CPUS" \
    --after "$collect" --relabel "$MODEL" "${sbatch_opts[@]}" -- --instances "$WORKDIR/instances.jsonl" --max-iter "$MAX_ITER"
fi
