#!/usr/bin/env bash
# Tests the closed-loop visits on a real Slurm (the single node of
# scripts/slurm/single-node-setup.sh, started here if it is not running). Not in CI.
#
#   scripts/slurm/test-visits.sh [--model models/rover-ff-lagrangian-mse] [--cycles 15] [--out DIR]
#
# 1. a small open-loop rover dataset (its dataset.json gives the visited set's max_iter);
# 2. scripts/slurm/visits.sh: two visit tasks (seeds 2 and 3, a new goal at cycle 10, one
#    scenario of --cycles cycles; 2 CPUs a task, the pipeline's three processes pinned to
#    them), the collect job, the visited list solved as a 2-shard array, merged and
#    checked, and one relabel pass from --model as a 2-task array with its merge;
# 3. checks the chain: every job completed, each visit pinned to its task's cores, the
#    list holds every visited cycle, the merged visited set equals a single-machine
#    `toast-solver dataset --instances` of the same list (scripts/slurm/compare-datasets.py);
# 4. the relabeled visited set (relabeled shard by shard, merged) against one
#    single-machine `toast-lab relabel` of the merged visited set: every tensor but
#    solve_time_s equal, and the same relabel record (scripts/slurm/compare-datasets.py);
# 5. trains a network on the open-loop set plus the relabeled visited set
#    (scripts/slurm/sweep.sh --extra-data), as scripts/dagger.sh's last step does;
# 6. scripts/dagger.sh --out <the visits' workdir>, without --visit: it must take the
#    visits of visits.tsv, keep the visits, the solved and the relabeled sets of the
#    Slurm jobs, and train.
# Exit 1 on a failed check. Outputs in --out (default out/slurm-visits). TOAST_BIN: the
# binaries (toast-solver, toast-predictor with training, toast-simulator, toast-lab).
set -euo pipefail
USAGE="scripts/slurm/test-visits.sh [--model STEM] [--cycles N] [--out DIR]"
source "$(dirname "${BASH_SOURCE[0]}")/lib-slurm.sh"

MODEL=$TOAST_ROOT/models/rover-ff-lagrangian-mse CYCLES=15 OUT=$TOAST_ROOT/out/slurm-visits
while (($#)); do
  case "$1" in
    --model) need "$@"; MODEL=$2; shift 2 ;;
    --cycles) need "$@"; CYCLES=$2; shift 2 ;;
    --out) need "$@"; OUT=$2; shift 2 ;;
    -h | --help) sed -n '2,22p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) usage_error "unknown argument $1 (see --help)" ;;
  esac
done
[[ $CYCLES =~ ^[1-9][0-9]*$ ]] || usage_error "--cycles $CYCLES: a positive whole number"
[[ -f $MODEL.json ]] || usage_error "--model $MODEL: no $MODEL.json"
MODEL=$(realpath -- "$MODEL")  # as visits.sh records it in the relabel pass
need_bin toast-solver toast-predictor toast-simulator toast-lab

"$TOAST_ROOT/scripts/slurm/single-node-setup.sh"
fresh_out "$OUT"
W=$(realpath -- "$OUT")
FAILED=0
fail() { echo "test: FAILED: $*"; FAILED=1; }
state() { scontrol -o show job "$1" 2>/dev/null | sed -nE 's/.*JobState=([A-Z_]+).*/\1/p' | sort | uniq -c | awk '{ printf "%s %s ", $1, $2 }'; }
wait_idle() {
  local t=0
  while squeue -h -o %i | grep -q .; do
    sleep 0.5
    ((++t < 3600)) || { echo "test: FAILED: jobs still queued after 30 minutes:"; squeue; exit 1; }
  done
}
echo "test: $(uname -n), $(nproc) CPUs, load average $(cut -d' ' -f1-3 /proc/loadavg), $(others) at $(date -u +%FT%TZ); binaries $TOAST_BIN; model $MODEL"

echo
echo "== 1. an open-loop rover dataset (40 samples)"
"$TOAST_BIN/toast-solver" dataset --problem rover --samples 40 --seed 0 --jobs 2 --out "$W/open" 2>&1 | grep "solves/s" | sed 's/^/  | /'

echo
echo "== 2. visits.sh: seeds 2 and 3 (goal=10), 1 scenario of $CYCLES cycles; the list solved in 2 shards, merged, relabeled"
D=$W/dagger
start=$(date +%s)
"$TOAST_ROOT/scripts/slurm/visits.sh" --workdir "$D" --model "$MODEL" --visit 2,3@goal=10 --scenarios 1 --cycles "$CYCLES" --cpus 2 \
  --data "$W/open" --tasks 2
wait_idle
echo "test: the chain took $(($(date +%s) - start)) s from submission"
while read -r _ id name; do
  s=$(state "$id")
  echo "test: job $id $name: $s"
  [[ $s =~ ^[0-9]+\ COMPLETED\ $ ]] || fail "job $id ($name) did not complete: $s"
done <"$D/jobs.log"

echo
echo "== 3. checks"
for f in "$D"/logs/visit-*.out; do
  echo "  $(basename "$f"): $(grep -h '^slurm: seed' "$f")"
done
grep -q "cores 0,1" "$D"/logs/visit-*.out || grep -q "cores 0-1" "$D"/logs/visit-*.out || fail "a visit task was not given both cores"
cycles=0
for s in 2 3; do cycles=$((cycles + $(wc -l <"$D/visit-$s/instances.jsonl"))); done
listed=$(wc -l <"$D/instances.jsonl")
echo "test: instances.jsonl holds $listed instances; the two visits posed $cycles"
((listed == cycles)) || fail "the list does not hold every visited cycle"
grep -E "^(records|solved|KKT)" "$D/visited.info.txt" | sed 's/^/  | /'
grep -E "^(records|solved|KKT|relabeled)" "$D/visited-relabel.info.txt" | sed 's/^/  | /'
max_iter=$(sed -n 's/.*"max_iter":\([0-9]*\).*/\1/p' "$W/open/dataset.json" | head -1)
"$TOAST_BIN/toast-solver" dataset --instances "$D/instances.jsonl" --max-iter "$max_iter" --jobs 2 --out "$W/single-visited" 2>&1 |
  grep "solves/s" | sed 's/^/  | /'
python3 "$TOAST_ROOT/scripts/slurm/compare-datasets.py" "$D/visited" "$W/single-visited" || fail "the merged visited set differs from the single-machine run"

echo
echo "== 4. the relabel array's merged set against one relabel pass on this machine"
relabel_record() { python3 -c 'import json, sys; r = json.load(open(sys.argv[1] + "/dataset.json"))["relabeled"]; print("; ".join("%d of %d improved, shards %s" % (p["improved"], p["tried"], p.get("shards") or "all") for p in r))' "$1"; }
for i in 0 1; do echo "test: relabeled shard $i: $(relabel_record "$D/visited-relabel-shard-$i")"; done
"$TOAST_BIN/toast-lab" relabel --model "$MODEL" --data "$D/visited" --out "$W/single-relabel" 2>&1 | sed 's/^/  | /'
echo "test: relabel records: the merged array's $(relabel_record "$D/visited-relabel"); the single pass's $(relabel_record "$W/single-relabel")"
python3 "$TOAST_ROOT/scripts/slurm/compare-datasets.py" "$D/visited-relabel" "$W/single-relabel" ||
  fail "the relabel array's merged set differs from one relabel pass"

echo
echo "== 5. train on the open-loop set plus the relabeled visited set (scripts/slurm/sweep.sh --extra-data)"
"$TOAST_ROOT/scripts/slurm/sweep.sh" --workdir "$D/train" --data "$W/open" --extra-data "$D/visited-relabel" --archs ff \
  --losses lagrangian-mse --seeds 0 --epochs 2 --eval-samples 8 --cpus 2
wait_idle
grep -h "kept epoch" "$D"/train/logs/train-*.out | sed 's/^/  | /'
[[ -f $D/train/report.txt ]] || fail "no report of the training on the visited set"
grep -A4 "^| loss" "$D/train/report.txt" | sed 's/^/  | /'

echo
echo "== 6. scripts/dagger.sh continues from the visits' workdir (no --visit: visits.tsv's)"
"$TOAST_ROOT/scripts/dagger.sh" --data "$W/open" --model "$MODEL" --out "$D" -- --arch ff --loss mse --epochs 2 --max-dual 100 \
  >"$W/dagger.log" 2>&1 || { tail -20 "$W/dagger.log"; fail "dagger.sh failed on the visits' workdir"; }
grep -E "^dagger" "$W/dagger.log" | sed 's/^/  | /'
for s in 2 3; do grep -q "seed $s visited already" "$W/dagger.log" || fail "dagger.sh visited seed $s again"; done
grep -q "visited is complete" "$W/dagger.log" || fail "dagger.sh solved the visited set again"
grep -q "^relabel:" "$W/dagger.log" && fail "dagger.sh relabeled again"
name=$(basename "$MODEL")-dagger
[[ -f $D/$name.json ]] || fail "dagger.sh trained no $D/$name.json"
echo "test: dagger.sh wrote $D/$name.json, trained on the extra data $(grep -o '"extra_datasets":\[[^]]*\]' "$D/$name.json" | grep -o '"path":"[^"]*"' | tr '\n' ' ')"
"$TOAST_ROOT/scripts/dagger.sh" --data "$W/open" --model "$MODEL" --out "$D" --visit 2@goal=10 -- --arch ff --loss mse --epochs 2 \
  >"$W/dagger-other.log" 2>&1 && fail "dagger.sh took other --visit lists than the workdir's"
echo "test: dagger.sh with another --visit list: $(tail -1 "$W/dagger-other.log")"

echo
if ((FAILED)); then
  echo "test: FAILED (see above)"
  exit 1
fi
echo "test: passed: visits, list, sharded solve, merge, check, sharded relabel and its merge ran as a chain of Slurm jobs; the merged visited set equals the single-machine run and the merged relabel equals one relabel pass; dagger.sh continued from the workdir"
