#!/usr/bin/env bash
#SBATCH --open-mode=append
# After the visit array (afterok): every visit's instances in the order of
# WORKDIR/visits.tsv, into WORKDIR/instances.jsonl (the list `toast-solver dataset
# --instances` solves; scripts/dagger.sh writes the same). Not rewritten once the solved
# set WORKDIR/visited exists. Submitted by scripts/slurm/visits.sh:
#
#   sbatch --dependency=afterok:VISITS collect-visits.sbatch
set -euo pipefail
USAGE="sbatch collect-visits.sbatch"
source "${TOAST_ROOT:?submit with scripts/slurm/visits.sh, which sets TOAST_ROOT}/scripts/slurm/lib-slurm.sh"
(($# == 0)) || usage_error "no arguments expected"
job_banner
if [[ -f visited/dataset.json ]]; then
  echo "slurm: $PWD/visited is solved already: instances.jsonl kept"
  exit 0
fi
while read -r seed _; do
  [[ -f visit-$seed/phase-0.done ]] || { echo "collect-visits: visit-$seed is not complete" >&2; exit 1; }
  cat "visit-$seed/instances.jsonl"
done <visits.tsv >instances.jsonl.tmp
mv instances.jsonl.tmp instances.jsonl
echo "slurm: $PWD/instances.jsonl: $(wc -l <instances.jsonl) instances of $(wc -l <visits.tsv) visits"
