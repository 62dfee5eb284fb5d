#!/usr/bin/env bash
# Tests the training sweep on a real Slurm (the single node of
# scripts/slurm/single-node-setup.sh, started here if it is not running). Not in CI.
#
#   scripts/slurm/test-sweep.sh [--samples 300] [--epochs 3] [--max-samples 200]
#                               [--eval-samples 30] [--out DIR]
#
# 1. a rover dataset of --samples as a 2-task array with its merge (scripts/slurm/dataset.sh);
# 2. the sweep: {ff, lstm} x {mse, lagrangian-mse} x seeds {0, 1} as an 8-task array (2 CPUs a
#    task: --threads 2), each task training and evaluating (eval --solve on
#    --eval-samples test samples), then the report job: toast-lab compare per seed and
#    scripts/compare-cv.py over the seeds (scripts/slurm/sweep.sh);
# 3. resubmits the same sweep: every task must find its model and evaluation and skip;
# 4. deletes one evaluation and resubmits that task (--only): it must evaluate only,
#    leaving its model's files as they were;
# 5. a preempted training: a 1-task sweep of a longer LSTM training (--resume-epochs
#    epochs) requeued (scontrol requeue, what a preemption with PreemptMode=REQUEUE does)
#    once its checkpoint holds two epochs; Slurm runs it again, it continues from its
#    checkpoint, and its model must equal, byte for byte, the same training run on this
#    machine without Slurm and without interruption (same --threads).
# Prints what it did and verified; exit 1 on a failed check. Outputs in --out (default
# out/slurm-sweep). TOAST_BIN: the binaries, toast-predictor built with training,
# toast-lab and toast-solver.
set -euo pipefail
USAGE="scripts/slurm/test-sweep.sh [--samples N] [--epochs E] [--max-samples N] [--eval-samples N] [--resume-epochs E] [--out DIR]"
source "$(dirname "${BASH_SOURCE[0]}")/lib-slurm.sh"

SAMPLES=300 EPOCHS=3 MAX_SAMPLES=200 EVAL_SAMPLES=30 RESUME_EPOCHS=30 OUT=$TOAST_ROOT/out/slurm-sweep
while (($#)); do
  case "$1" in
    --samples) need "$@"; SAMPLES=$2; shift 2 ;;
    --epochs) need "$@"; EPOCHS=$2; shift 2 ;;
    --max-samples) need "$@"; MAX_SAMPLES=$2; shift 2 ;;
    --eval-samples) need "$@"; EVAL_SAMPLES=$2; shift 2 ;;
    --resume-epochs) need "$@"; RESUME_EPOCHS=$2; shift 2 ;;
    --out) need "$@"; OUT=$2; shift 2 ;;
    -h | --help) sed -n '2,24p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) usage_error "unknown argument $1 (see --help)" ;;
  esac
done
for v in "$SAMPLES" "$EPOCHS" "$MAX_SAMPLES" "$EVAL_SAMPLES" "$RESUME_EPOCHS"; do [[ $v =~ ^[1-9][0-9]*$ ]] || usage_error "$v: a positive whole number"; done
need_bin toast-solver toast-predictor toast-lab

"$TOAST_ROOT/scripts/slurm/single-node-setup.sh"
fresh_out "$OUT"
W=$(realpath -- "$OUT")
FAILED=0
fail() { echo "test: FAILED: $*"; FAILED=1; }
last_job() { awk -v n="$1" '$3 == n { id = $2 } END { print id }' "$W/jobs.log"; }
state() { scontrol -o show job "$1" 2>/dev/null | sed -nE 's/.*JobState=([A-Z_]+).*/\1/p' | sort | uniq -c | awk '{ printf "%s %s ", $1, $2 }'; }
wait_idle() {
  local t=0
  while squeue -h -o %i | grep -q .; do
    sleep 0.5
    ((++t < 7200)) || { echo "test: FAILED: jobs still queued after an hour:"; squeue; exit 1; }
  done
}
now() { date +%s.%N; }
secs() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }
echo "test: $(uname -n), $(nproc) CPUs, load average $(cut -d' ' -f1-3 /proc/loadavg), $(others) at $(date -u +%FT%TZ); binaries $TOAST_BIN"

echo
echo "== 1. the dataset: rover, $SAMPLES samples, 2 shard tasks"
"$TOAST_ROOT/scripts/slurm/dataset.sh" --workdir "$W" --name rover --tasks 2 --cpus 1 -- --problem rover --samples "$SAMPLES" --seed 0
wait_idle
[[ -f $W/rover/dataset.json ]] || { echo "test: FAILED: no merged dataset"; exit 1; }
grep -E "^(records|solved|KKT)" "$W/rover.info.txt" | sed 's/^/  | /'

SWEEP=(--workdir "$W" --data "$W/rover" --archs "ff lstm" --losses "mse lagrangian-mse" --seeds "0 1" --epochs "$EPOCHS"
  --max-samples "$MAX_SAMPLES" --eval-samples "$EVAL_SAMPLES" --eval-solve --cpus 2)
echo
echo "== 2. the sweep: scripts/slurm/sweep.sh ${SWEEP[*]}"
t=$(now)
"$TOAST_ROOT/scripts/slurm/sweep.sh" "${SWEEP[@]}"
ARRAY=$(last_job train) REPORT=$(last_job sweep-report)
wait_idle
echo "test: sweep of 8 tasks + report: $(secs "$t" "$(now)") s from submission to report ($(others) at the end); tasks: $(state "$ARRAY"); report: $(state "$REPORT")"
[[ $(state "$ARRAY") == "8 COMPLETED " && $(state "$REPORT") == "1 COMPLETED " ]] || fail "a sweep job did not complete"
for f in "$W"/logs/train-"$ARRAY"_*.out; do
  echo "  $(basename "$f"): $(grep -h '^slurm: job' "$f" | sed -E 's/.*(cores [0-9,-]*[0-9]).*/\1/'); $(grep -hE '^slurm: (trained|[a-z]+ [a-z-]+ seed [0-9]+ done)' "$f" | tr '\n' ' ')"
done
[[ -f $W/report.txt ]] || fail "no report.txt"
echo "test: report.txt:"
sed 's/^/  | /' "$W/report.txt"
sha_before=$(cd "$W/models" && sha256sum ./*.json ./*.safetensors)

echo
echo "== 3. resubmit the same sweep: every task must skip"
"$TOAST_ROOT/scripts/slurm/sweep.sh" "${SWEEP[@]}" >/dev/null
ARRAY2=$(last_job train)
wait_idle
skipped=$(grep -l "trained and evaluated already" "$W"/logs/train-"$ARRAY2"_*.out | wc -l)
echo "test: $skipped of 8 tasks skipped; report: $(state "$(last_job sweep-report)")"
((skipped == 8)) || fail "only $skipped of 8 resubmitted tasks skipped"

echo
echo "== 4. delete the evaluation of task 1 and resubmit it (--only 1): it must evaluate only"
read -r arch loss seed < <(sed -n 2p "$W/sweep.tsv")
rm -rf "$W/models/rover-$arch-$loss-s$seed.eval"
"$TOAST_ROOT/scripts/slurm/sweep.sh" "${SWEEP[@]}" --only 1 >/dev/null
ARRAY3=$(last_job train)
wait_idle
grep -h "exists: evaluating it" "$W/logs/train-${ARRAY3}_1.out" | sed 's/^/  | /' || fail "task 1 did not evaluate only"
[[ -f $W/models/rover-$arch-$loss-s$seed.eval/eval.json ]] || fail "task 1 wrote no evaluation"
[[ $sha_before == "$(cd "$W/models" && sha256sum ./*.json ./*.safetensors)" ]] || fail "a model file changed on resubmission"
echo "test: the models' files are unchanged by the resubmissions (sha256)"

echo
echo "== 5. a preempted training: lstm mse seed 0, $RESUME_EPOCHS epochs, requeued once it has checkpointed two epochs"
R=$W/resume
"$TOAST_ROOT/scripts/slurm/sweep.sh" --workdir "$R" --data "$W/rover" --archs lstm --losses mse --seeds 0 \
  --epochs "$RESUME_EPOCHS" --max-samples "$MAX_SAMPLES" --eval-samples 8 --cpus 2 >/dev/null
RJOB=$(awk '$3 == "train" { id = $2 } END { print id }' "$R/jobs.log")
STEM=$R/models/rover-lstm-mse-s0
ckpt_epoch() { sed -n 's/.*"epoch":\([0-9]*\).*/\1/p' "$STEM.ckpt/state.json" 2>/dev/null || true; }
until [[ $(ckpt_epoch) =~ ^[0-9]+$ ]] && (($(ckpt_epoch) >= 2)); do
  [[ -f $STEM.json ]] && { fail "the training finished before it could be requeued (raise --resume-epochs)"; break; }
  sleep 0.05
done
scontrol requeue "${RJOB}_0"
echo "test: scontrol requeue ${RJOB}_0 with epoch $(ckpt_epoch) of $RESUME_EPOCHS checkpointed"
t=$(now)
wait_idle
echo "test: the requeued task and the report ended $(secs "$t" "$(now)") s after the requeue; task: $(state "${RJOB}_0")"
grep -h -E "^slurm: job|continuing from|no checkpoint|kept epoch" "$R/logs/train-${RJOB}_0.out" | sed 's/^/  | /'
grep -q "continuing from $STEM.ckpt after epoch" "$R/logs/train-${RJOB}_0.out" || fail "the requeued task did not continue from its checkpoint"
# The same training without Slurm and without interruption: what train.sbatch runs, less --resume.
"$TOAST_BIN/toast-predictor" train --data "$W/rover" --arch lstm --loss mse --seed 0 --epochs "$RESUME_EPOCHS" --threads 2 \
  --lr-final 1e-4 --floor-duals --max-samples "$MAX_SAMPLES" --out "$W/straight" 2>&1 | grep "kept epoch" | sed 's/^/  | /'
a=$(sha256sum <"$STEM.safetensors") b=$(sha256sum <"$W/straight.safetensors")
echo "test: weights sha256: requeued and resumed ${a%% *}, uninterrupted ${b%% *}"
[[ $a == "$b" ]] || fail "the resumed training's weights differ from the uninterrupted run's"
echo "test: resumed_after in its model: $(grep -o '"resumed_after":\[[0-9,]*\]' "$STEM.json" || echo none)"

echo
if ((FAILED)); then
  echo "test: FAILED (see above)"
  exit 1
fi
echo "test: passed: 8 training tasks ran as a Slurm array and the report job wrote the comparison; resubmission skipped finished tasks and evaluated a model without its evaluation; a requeued training continued from its checkpoint to the uninterrupted run's weights"
