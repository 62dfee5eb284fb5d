# Shared by run.sh and ab.sh (sourced): launching, waiting for and stopping toast-rt
# processes so that none outlives the script and no shared memory is left behind.

source "$(dirname "${BASH_SOURCE[0]}")/lib-cli.sh"
ROOT=$CLI_ROOT
# TOAST_BIN: the binaries (default target/release of this checkout; the Slurm and
# Kubernetes jobs point it at a build on shared storage or in the image).
BIN="${TOAST_BIN:-$ROOT/target/release}"
for b in toast-simulator toast-predictor toast-solver; do
  if [[ ! -x "$BIN/$b" ]]; then
    echo "$BIN/$b is missing: run scripts/setup.sh first" >&2
    exit 2
  fi
done

PIDS=()

# Starts a process pinned to $CORES, stderr to a log file: start LOG CMD... (the lock on
# the output folder, fd 9, is not inherited: it is this script's).
start() {
  local log=$1
  shift
  taskset -c "$CORES" "$@" 2>"$log" 9>&- &
  PIDS+=($!)
  LAST_PID=$!
}

# Waits until file $1 exists or process $2 died; fails after $3 seconds.
wait_for_file() {
  local file=$1 pid=$2 limit=${3:-60}
  local t=0
  while [[ ! -e "$file" ]]; do
    if ! kill -0 "$pid" 2>/dev/null; then
      echo "process $pid exited before writing $file" >&2
      return 1
    fi
    sleep 0.05
    t=$((t + 1))
    if ((t > limit * 20)); then
      echo "timed out waiting for $file" >&2
      return 1
    fi
  done
}

# SIGTERM, then SIGKILL after 5 s: stop PID...
stop() {
  local pid
  for pid in "$@"; do kill -TERM "$pid" 2>/dev/null || true; done
  for pid in "$@"; do
    for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.05; done
    if kill -0 "$pid" 2>/dev/null; then
      echo "process $pid did not stop on SIGTERM: killed" >&2
      kill -KILL "$pid" 2>/dev/null || true
    fi
    wait "$pid" 2>/dev/null || true
  done
}

# On any exit (normal, error, Ctrl-C, a crashed child): stop everything we started and
# remove what dead processes left in shared memory. (A kill -9 of this script runs no
# trap: then its processes stop by themselves, started with --exit-with-parent.)
cleanup() {
  local status=$?
  trap - EXIT INT TERM
  # Only this script's own shell cleans up: a subshell forked from it (the watch below)
  # that is killed before it has reset the inherited traps runs them too.
  [[ $BASHPID == "$$" ]] || exit "$status"
  kill "${WATCH:-}" 2>/dev/null || true
  stop "${PIDS[@]}"
  "$BIN/toast-simulator" cleanup >/dev/null 2>&1 || true
  exit "$status"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# This run's id, given to all three processes: they serve it alone.
RUN=$(od -An -N8 -tu8 /dev/urandom | tr -d ' ')

# This script stops with its own launcher too (dagger.sh, a Slurm step, killed with -9):
# a watch on both, once a second, that sends it SIGTERM when the launcher is gone.
LAUNCHER=$PPID SELF=$$
( while kill -0 "$LAUNCHER" 2>/dev/null && kill -0 "$SELF" 2>/dev/null; do sleep 1; done
  kill -TERM "$SELF" 2>/dev/null ) 9>&- >/dev/null 2>&1 &
WATCH=$!

# Options both scripts take, with their defaults. common_option parses one (from "$@")
# and sets TAKEN to the number of words it used (0: not a common option).
PROBLEM=rover SCENARIOS=3 CYCLES="" SEED=0 OUT="" CORES=0,1 SPIN="" DEADLINE=50 EVENTS=none
SETS=()
common_option() {
  TAKEN=2
  case "$1" in
    --set) need "$@"; SETS+=(--set "$2") ;;
    --problem) need "$@"; PROBLEM=$2 ;;
    --scenarios) need "$@"; SCENARIOS=$2 ;;
    --cycles) need "$@"; CYCLES=$2 ;;
    --seed) need "$@"; SEED=$2 ;;
    --out) need "$@"; OUT=$2 ;;
    --cores) need "$@"; CORES=$2 ;;
    --warm-deadline-ms) need "$@"; DEADLINE=$2 ;;
    --events) need "$@"; EVENTS=$2 ;;
    --spin) SPIN=--spin; TAKEN=1 ;;
    --spin-us) need "$@"; [[ $2 =~ ^[0-9]+$ ]] || usage_error "--spin-us takes whole microseconds, not $2"; SPIN="--spin-us $2" ;;
    *) TAKEN=0 ;;
  esac
}

# Writes the scenario starts to OUT/starts: the first $SCENARIOS draws of $SEED whose
# SPEC cold solve converges (many raw PDG draws are infeasible: a scenario of missed
# cycles measures nothing), so every phase and both scripts start from the same.
make_starts() {
  taskset -c "$CORES" "$BIN/toast-solver" sample --problem "$PROBLEM" --feasible --count "$SCENARIOS" \
    --seed "$SEED" --out "$OUT/starts" "${SETS[@]}" 2>"$OUT/starts.log" || { cat "$OUT/starts.log" >&2; return 1; }
}

# Starts the solver for $PROBLEM under $PREFIX, logging to OUT/solver.log, and waits
# until its ports are open; sets SOLVER to its pid. LINEAR_SOLVER=mumps in the
# environment picks IPOPT's MUMPS instead of the default faer; HARD=1 has it solve the
# hard problem where the problem lets real-time solves soften blocks (toast-solver serve
# --hard); MEMORY_TRACE=FILE has the solver write a line there whenever its resident
# memory changed over a cycle.
start_solver() {
  start "$OUT/solver.log" "$BIN/toast-solver" serve --problem "$PROBLEM" --prefix "$PREFIX" --run "$RUN" "${SETS[@]}" --exit-with-parent \
    --warm-deadline-ms "$DEADLINE" --out "$OUT" --ready-file "$OUT/solver.ready" $SPIN \
    ${MEMORY_TRACE:+--memory-trace "$MEMORY_TRACE"} \
    ${LINEAR_SOLVER:+--linear-solver "$LINEAR_SOLVER"} ${HARD:+--hard}
  SOLVER=$LAST_PID
  wait_for_file "$OUT/solver.ready" "$SOLVER"
}

# Starts a predictor (a baseline name, a model stem, select:STEM for the selecting
# predictor over that model, or race:STEM for the portfolio: the solver races the model's
# prediction against its own shift) writing its histograms to $2 and
# its log to $3, and waits until it is ready; sets PRED to its pid: start_predictor P DIR LOG
start_predictor() {
  local which=(--model "$1")
  [[ $1 == cold || $1 == shift ]] && which=(--baseline "$1")
  [[ $1 == select:* ]] && which=(--model "${1#select:}" --select)
  [[ $1 == race:* ]] && which=(--model "${1#race:}" --race)
  [[ $1 == race-select:* ]] && which=(--model "${1#race-select:}" --race --select)
  start "$3" "$BIN/toast-predictor" serve "${which[@]}" --problem "$PROBLEM" --prefix "$PREFIX" --run "$RUN" "${SETS[@]}" --exit-with-parent \
    --out "$2" --ready-file "${3%.log}.ready" $SPIN
  PRED=$LAST_PID
  wait_for_file "${3%.log}.ready" "$PRED"
}
