#!/usr/bin/env bash
# Tests the dataset array on a real Slurm, installed on this machine as a single node
# (scripts/slurm/single-node-setup.sh: Debian's slurm-wlm and munge; root). Not in CI.
#
#   scripts/slurm/test-single-node.sh [--samples 400] [--tasks 4] [--chunk-size 10]
#                                     [--model STEM] [--timed 1] [--timing-only] [--out DIR]
#
# 1. submits a rover dataset as an array of --tasks shard tasks (1 CPU each) with its
#    merge and check (scripts/slurm/dataset.sh);
# 2. requeues task 1 while it runs (scontrol requeue: what a preemption with
#    PreemptMode=REQUEUE does); Slurm runs it again later and it resumes;
# 3. cancels task 2 while it runs (scancel JOB_2, once it has written a chunk and before
#    it finished); Slurm is to cancel the merge that waited for the array;
# 4. resubmits task 2 with the same command (dataset.sh --only 2, with a new merge that
#    also waits for the requeued task 1): the shard resumes from its chunks; the merge
#    and `dataset info --check` run;
# 5. runs the same settings on this machine without Slurm and without shards
#    (toast-solver dataset --jobs 2) and checks with scripts/slurm/compare-datasets.py
#    that the merged dataset holds the same records (every tensor but solve_time_s);
# 6. relabels the merged dataset from --model's warm starts as an array of --tasks tasks
#    and its merge (scripts/slurm/relabel.sh), requeueing task 1 while it runs (it
#    continues from its chunks), and checks that the merged relabeled set equals one
#    `toast-lab relabel` pass on this machine (records and the pass's counts);
# 7. --timed K: K more uninterrupted array runs (dataset, then relabel), alternating with
#    K single-machine runs, for the wall times and solves/s (each also compared);
#    --timing-only: only these.
#
# Prints what it did and what it verified; exit 1 on any mismatch or failed job.
# Outputs in --out (default out/slurm-test). TOAST_BIN: the binaries (toast-solver).
set -euo pipefail
USAGE="scripts/slurm/test-single-node.sh [--samples N] [--tasks N] [--chunk-size N] [--model STEM] [--timed K] [--timing-only] [--out DIR]"
source "$(dirname "${BASH_SOURCE[0]}")/lib-slurm.sh"

SAMPLES=400 TASKS=4 CHUNK=10 TIMED=1 TIMING_ONLY=0 OUT=$TOAST_ROOT/out/slurm-test MODEL=$TOAST_ROOT/models/rover-ff-lagrangian-mse
while (($#)); do
  case "$1" in
    --samples) need "$@"; SAMPLES=$2; shift 2 ;;
    --tasks) need "$@"; TASKS=$2; shift 2 ;;
    --chunk-size) need "$@"; CHUNK=$2; shift 2 ;;
    --timed) need "$@"; TIMED=$2; shift 2 ;;
    --model) need "$@"; MODEL=$2; shift 2 ;;
    --timing-only) TIMING_ONLY=1; shift ;;
    --out) need "$@"; OUT=$2; shift 2 ;;
    -h | --help) sed -n '2,30p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) usage_error "unknown argument $1 (see --help)" ;;
  esac
done
for v in "$SAMPLES" "$TASKS" "$CHUNK"; do [[ $v =~ ^[1-9][0-9]*$ ]] || usage_error "$v: a positive whole number"; done
[[ $TIMED =~ ^[0-9]+$ ]] || usage_error "--timed $TIMED: a whole number"
((TASKS >= 3)) || usage_error "--tasks $TASKS: at least 3 (task 2 is the one cancelled)"
((SAMPLES / TASKS >= 3 * CHUNK)) || usage_error "--samples $SAMPLES: at least 3 chunks per shard are needed to cancel one mid-run"
[[ -f $MODEL.json ]] || usage_error "--model $MODEL: no $MODEL.json"
MODEL=$(realpath -- "$MODEL")
need_bin toast-solver toast-lab
python3 -c 'import numpy, safetensors' 2>/dev/null || { echo "test-single-node: needs python3 with numpy and safetensors (pip install safetensors numpy)" >&2; exit 2; }

"$TOAST_ROOT/scripts/slurm/single-node-setup.sh"
fresh_out "$OUT"
W=$(realpath -- "$OUT")
FLAGS=(--problem rover --samples "$SAMPLES" --seed 0 --chunk-size "$CHUNK")
echo "test: $(uname -n), $(nproc) CPUs, load average $(cut -d' ' -f1-3 /proc/loadavg), $(others) at $(date -u +%FT%TZ); binaries $TOAST_BIN"
echo "test: slurm.conf: $(grep -E '^(ProctrackType|TaskPlugin|SelectType|SelectTypeParameters)=' /etc/slurm/slurm.conf | tr '\n' ' ')"
echo "test: the dataset: ${FLAGS[*]}, $TASKS shards"
FAILED=0
fail() { echo "test: FAILED: $*"; FAILED=1; }

# A job's state, while slurmctld remembers it (MinJobAge, 300 s by default): state JOBID
state() {
  local s
  s=$(scontrol -o show job "$1" 2>/dev/null | sed -nE 's/.*JobState=([A-Z_]+).*/\1/p' | head -1)
  echo "${s:-UNKNOWN}"
}
# The job id of the last job of that name that dataset.sh submitted: last_job NAME
last_job() { awk -v n="$1" '$3 == n { id = $2 } END { print id }' "$W/jobs.log"; }
# Waits until no job of ours is pending or running.
wait_idle() {
  local t=0
  while squeue -h -o %i | grep -q .; do
    sleep 0.2
    ((++t < 9000)) || { echo "test: FAILED: jobs still queued after 30 minutes:"; squeue; exit 1; }
  done
}
now() { date +%s.%N; }
secs() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }
# The same settings on this machine without Slurm or shards, timed: single DIR
single() {
  local t
  t=$(now)
  "$TOAST_BIN/toast-solver" dataset "${FLAGS[@]}" --jobs 2 --out "$1" 2>&1 | grep -E "samples solved in|error" | sed 's/^/  | /'
  echo "test: single-machine run $1: $(secs "$t" "$(now)") s wall"
}

if ((TIMING_ONLY == 0)); then
# 1. The array, its merge and check.
echo
echo "== 1. submit $TASKS shard tasks and the merge"
t0=$(now)
"$TOAST_ROOT/scripts/slurm/dataset.sh" --workdir "$W" --name rover --tasks "$TASKS" --cpus 1 -- "${FLAGS[@]}"
ARRAY=$(last_job rover-shard) MERGE=$(last_job rover-merge)

# Chunks a shard has written: chunks SHARD
chunks() { find "$W/rover-shard-$1" -name 'chunk-*.safetensors' 2>/dev/null | wc -l; }
chunks_total=$((((SAMPLES - 2 + TASKS - 1) / TASKS + CHUNK - 1) / CHUNK))
# Waits until task $1 of ARRAY runs and has written a chunk (fails if it finished first).
wait_mid_run() {
  until [[ $(state "${ARRAY}_$1") == RUNNING ]] && (($(chunks "$1") >= 1)); do
    [[ $(state "${ARRAY}_$1") == COMPLETED ]] && { fail "task $1 finished before it could be stopped (make --samples larger)"; return; }
    sleep 0.05
  done
}

# 2. Requeue task 1 while it runs, as a preemption with PreemptMode=REQUEUE does.
echo
echo "== 2. requeue task ${ARRAY}_1 while it runs (what a preemption does)"
wait_mid_run 1
scontrol requeue "${ARRAY}_1"
n=$(chunks 1)
echo "test: scontrol requeue ${ARRAY}_1 with $n of its $chunks_total chunks written"
((n < chunks_total)) || fail "task 1 had written all its chunks when it was requeued"

# 3. Cancel task 2 while it runs: Slurm is to cancel the merge that waited for the array.
echo
echo "== 3. cancel task ${ARRAY}_2 while it runs"
wait_mid_run 2
scancel "${ARRAY}_2"
n=$(chunks 2)
echo "test: scancel ${ARRAY}_2 with $n of its $chunks_total chunks written"
((n < chunks_total)) || fail "task 2 had written all its chunks when it was cancelled"
until [[ $(state "${ARRAY}_0") == COMPLETED && $(state "${ARRAY}_3") == COMPLETED ]]; do sleep 0.2; done
for t in $(seq 0 $((TASKS - 1))); do echo "test: task ${ARRAY}_$t: $(state "${ARRAY}_$t")"; done
echo "test: merge $MERGE: $(state "$MERGE") (Slurm decides an afterok on an array once all its tasks have ended: task 1 is requeued)"
[[ $(state "${ARRAY}_2") == CANCELLED ]] || fail "task 2 is not CANCELLED"

# 4. Resubmit task 2 with the same command, while the requeued task 1 still waits.
echo
echo "== 4. resubmit task 2 (the same command, --only 2; task 1 is still requeued)"
"$TOAST_ROOT/scripts/slurm/dataset.sh" --workdir "$W" --name rover --tasks "$TASKS" --cpus 1 --only 2 -- "${FLAGS[@]}"
ARRAY2=$(last_job rover-shard) MERGE2=$(last_job rover-merge)
wait_idle
t1=$(now)
echo "test: task ${ARRAY}_1: $(state "${ARRAY}_1"), task ${ARRAY2}_2: $(state "${ARRAY2}_2"), merge $MERGE2: $(state "$MERGE2")"
[[ $(state "${ARRAY}_1") == COMPLETED ]] || fail "the requeued task 1 did not complete"
s=$(state "$MERGE")
echo "test: the first merge $MERGE, whose array had a cancelled task: $s"
[[ $s == CANCELLED ]] || fail "the first merge is $s, not CANCELLED (its dependency could not be met)"
[[ $(state "${ARRAY2}_2") == COMPLETED && $(state "$MERGE2") == COMPLETED ]] || fail "the resubmitted task or its merge did not complete"
for log in "rover-shard-${ARRAY}_1.out" "rover-shard-${ARRAY2}_2.out"; do
  resumed=$(grep -h "resuming" "$W/logs/$log" || true)
  echo "test: $log: ${resumed:-no 'resuming' line}"
  [[ -n $resumed ]] || fail "$log: the shard did not resume"
done
echo "test: logs per task:"
find "$W/logs" -type f -printf '  %f\n' | sort
for log in "rover-shard-${ARRAY}_1.out" "rover-shard-${ARRAY}_2.out" "rover-shard-${ARRAY2}_2.out" "rover-merge-$MERGE2.out"; do
  echo "test: $log:"
  sed 's/^/  | /' "$W/logs/$log"
done
echo "test: submission to merged and checked, requeue, cancel and resubmission included: $(secs "$t0" "$t1") s"

# 5. The same settings on this machine, no Slurm, no shards.
echo
echo "== 5. single-machine run (toast-solver dataset --jobs 2, no shards) and the comparison"
single "$W/single"
python3 "$TOAST_ROOT/scripts/slurm/compare-datasets.py" "$W/rover" "$W/single" || fail "the merged dataset differs from the single-machine run"

# 6. The relabel pass as an array, one task requeued mid-run, against one pass here.
echo
echo "== 6. relabel $W/rover from $(basename "$MODEL") as $TASKS tasks (relabel.sh); requeue task 1 while it runs"
"$TOAST_ROOT/scripts/slurm/relabel.sh" --workdir "$W" --data "$W/rover" --model "$MODEL" --name rover-relabel --tasks "$TASKS"
RARRAY=$(last_job rover-relabel-shard) RMERGE=$(last_job rover-relabel-merge)
until [[ $(state "${RARRAY}_1") == RUNNING ]] && (($(find "$W/rover-relabel-shard-1" -name 'chunk-*.safetensors' 2>/dev/null | wc -l) >= 1)); do
  [[ $(state "${RARRAY}_1") == COMPLETED ]] && { fail "relabel task 1 finished before it could be requeued"; break; }
  sleep 0.05
done
scontrol requeue "${RARRAY}_1"
echo "test: scontrol requeue ${RARRAY}_1 with $(find "$W/rover-relabel-shard-1" -name 'chunk-*.safetensors' | wc -l) of its $chunks_total chunks written"
wait_idle
echo "test: relabel tasks: $(for t in $(seq 0 $((TASKS - 1))); do printf '%s ' "$(state "${RARRAY}_$t")"; done); merge $RMERGE: $(state "$RMERGE")"
[[ $(state "$RMERGE") == COMPLETED ]] || fail "the relabel merge did not complete"
kept=$(grep -h "chunks kept from the earlier run" "$W/logs/rover-relabel-shard-${RARRAY}_1.out" || true)
echo "test: rover-relabel-shard-${RARRAY}_1.out: ${kept:-no 'chunks kept' line}"
[[ -n $kept ]] || fail "the requeued relabel task did not continue from its chunks"
grep -h "^relabel:" "$W"/logs/rover-relabel-shard-"$RARRAY"_*.out | sed 's/^/  | /'
t=$(now)
"$TOAST_BIN/toast-lab" relabel --model "$MODEL" --data "$W/rover" --out "$W/single-relabel" | sed 's/^/  | /'
echo "test: single-machine relabel: $(secs "$t" "$(now)") s wall"
relabel_record() { python3 -c 'import json, sys; r = json.load(open(sys.argv[1] + "/dataset.json"))["relabeled"]; print("; ".join("%d of %d improved, shards %s" % (p["improved"], p["tried"], p.get("shards") or "all") for p in r))' "$1"; }
echo "test: relabel records: merged array $(relabel_record "$W/rover-relabel"), single pass $(relabel_record "$W/single-relabel")"
python3 "$TOAST_ROOT/scripts/slurm/compare-datasets.py" "$W/rover-relabel" "$W/single-relabel" || fail "the merged relabel array differs from one relabel pass"
fi

# 7. Uninterrupted array runs, alternating with single-machine runs, for the timings.
for k in $(seq 1 "$TIMED"); do
  echo
  echo "== 7.$k timing: an uninterrupted array of $TASKS tasks, then a single-machine run (load average $(cut -d' ' -f1-3 /proc/loadavg); $(others))"
  t=$(now)
  "$TOAST_ROOT/scripts/slurm/dataset.sh" --workdir "$W" --name "timed-$k" --tasks "$TASKS" --cpus 1 -- "${FLAGS[@]}" >/dev/null
  wait_idle
  wall=$(secs "$t" "$(now)")
  m=$(last_job "timed-$k-merge")
  [[ $(state "$m") == COMPLETED ]] || fail "timed run $k: merge $m is $(state "$m")"
  grep -h "solves/s" "$W"/logs/timed-"$k"-shard-*.out | sed 's/^/  | /'
  grep -h "^slurm: job" "$W"/logs/timed-"$k"-shard-*.out | sed -E 's/.*\(array ([0-9_]+)\).*(cores [0-9,-]*[0-9]).*/  task \1: \2/'
  echo "test: array of $TASKS tasks + merge + check: $wall s from submission to checked dataset; $(awk -v n="$SAMPLES" -v w="$wall" 'BEGIN { printf "%.1f", n / w }') solves/s over that wall time"
  echo "test: $(others)"
  single "$W/single-$k"
  echo "test: $(others)"
  python3 "$TOAST_ROOT/scripts/slurm/compare-datasets.py" "$W/timed-$k" "$W/single-$k" >/dev/null || fail "timed run $k differs from the single-machine run"
  echo "test: timed-$k holds the same records as single-$k (compare-datasets.py)"
  echo "-- relabel of timed-$k as $TASKS tasks, then one pass of single-$k on this machine ($(others))"
  t=$(now)
  "$TOAST_ROOT/scripts/slurm/relabel.sh" --workdir "$W" --data "$W/timed-$k" --model "$MODEL" --tasks "$TASKS" >/dev/null
  wait_idle
  wall=$(secs "$t" "$(now)")
  m=$(last_job "timed-$k-relabel-merge")
  [[ $(state "$m") == COMPLETED ]] || fail "timed relabel $k: merge $m is $(state "$m")"
  grep -h "^slurm: relabel of shard" "$W"/logs/timed-"$k"-relabel-shard-*.out | sed 's/^/  | /'
  echo "test: relabel array of $TASKS tasks + merge + check: $wall s from submission to checked dataset; $(awk -v n="$SAMPLES" -v w="$wall" 'BEGIN { printf "%.1f", n / w }') warm solves/s over that wall time"
  t=$(now)
  "$TOAST_BIN/toast-lab" relabel --model "$MODEL" --data "$W/single-$k" --out "$W/single-$k-relabel" >/dev/null
  wall=$(secs "$t" "$(now)")
  echo "test: single-machine relabel (one process, one solve at a time): $wall s wall; $(awk -v n="$SAMPLES" -v w="$wall" 'BEGIN { printf "%.1f", n / w }') warm solves/s; $(others)"
  python3 "$TOAST_ROOT/scripts/slurm/compare-datasets.py" "$W/timed-$k-relabel" "$W/single-$k-relabel" >/dev/null || fail "timed relabel $k differs from the single-machine pass"
  echo "test: timed-$k-relabel holds the same records as single-$k-relabel (compare-datasets.py)"
done

echo
if ((FAILED)); then
  echo "test: FAILED (see above)"
  exit 1
fi
if ((TIMING_ONLY)); then
  echo "test: passed: every timed array run equals its single-machine run in every tensor but solve_time_s"
else
  echo "test: passed: the requeued and the cancelled task resumed; the merged dataset of $TASKS Slurm tasks equals the single-machine run in every tensor but solve_time_s; the relabel array (a task requeued) equals one relabel pass"
fi
