#!/usr/bin/env bash
#SBATCH --requeue
#SBATCH --open-mode=append
# One array task of the closed-loop visits (scripts/dagger.sh's step 1): the pipeline
# (simulator, predictor, solver as three processes, scripts/run.sh) on the seed of line
# $SLURM_ARRAY_TASK_ID of WORKDIR/visits.tsv ("SEED EVENTS"), the three processes pinned
# to the cores of this task's allocation (run.sh --cores), into WORKDIR/visit-<seed>/ and
# its log WORKDIR/visit-<seed>.log. Submitted by scripts/slurm/visits.sh:
#
#   sbatch --array=0-<K-1> --cpus-per-task=C visit.sbatch PROBLEM PREDICTOR SCENARIOS CYCLES DEADLINE_MS
#
# (CYCLES and DEADLINE_MS may be "-": one horizon, the simulator's own deadline.)
# Resumable by task: a complete visit is skipped; a killed one is run again from its start
# (run.sh empties its folder).
set -euo pipefail
USAGE="sbatch --array=0-<K-1> visit.sbatch PROBLEM PREDICTOR SCENARIOS CYCLES DEADLINE_MS"
source "${TOAST_ROOT:?submit with scripts/slurm/visits.sh, which sets TOAST_ROOT}/scripts/slurm/lib-slurm.sh"
(($# == 5)) || usage_error "expected PROBLEM PREDICTOR SCENARIOS CYCLES DEADLINE_MS"
problem=$1 predictor=$2 scenarios=$3 cycles=$4 deadline=$5
i=${SLURM_ARRAY_TASK_ID:?not a Slurm array task (submit with --array)}
read -r seed events < <(sed -n "$((i + 1))p" visits.tsv)
[[ -n ${seed:-} && -n ${events:-} ]] || { echo "visit.sbatch: visits.tsv has no line $((i + 1))" >&2; exit 2; }
job_banner
dir=$PWD/visit-$seed
if [[ -f $dir/phase-0.done && -f $dir/instances.jsonl ]]; then
  echo "slurm: seed $seed visited already ($(wc -l <"$dir/instances.jsonl") cycles)"
  exit 0
fi
cores=$(alloc_cores)
sim=()
[[ $deadline != - ]] && sim=(-- --solver-deadline-ms "$deadline")
cyc=()
[[ $cycles != - ]] && cyc=(--cycles "$cycles")
start=$(date +%s.%N)
"$TOAST_ROOT/scripts/run.sh" --problem "$problem" --predictor "$predictor" --scenarios "$scenarios" "${cyc[@]}" \
  --seed "$seed" --events "$events" --cores "$cores" --out "$dir" "${sim[@]}" >"$PWD/visit-$seed.log" 2>&1 ||
  { tail -20 "$PWD/visit-$seed.log" >&2; exit 1; }
echo "slurm: seed $seed, events $events, cores $cores: $(wc -l <"$dir/instances.jsonl") cycles visited in $(since "$start") s"
