# Shared by run.sh and ab.sh (sourced): launching, waiting for and stopping toast-rt
# processes so that none outlives the script and no shared memory is left behind.

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BIN="$ROOT/target/release"
for b in toast-simulator toast-predictor toast-solver; do
  if [[ ! -x "$BIN/$b" ]]; then
    echo "$BIN/$b is missing: run scripts/setup.sh first" >&2
    exit 2
  fi
done

PIDS=()

# Starts a process pinned to $CORES, stderr to a log file: start LOG CMD...
start() {
  local log=$1
  shift
  taskset -c "$CORES" "$@" 2>"$log" &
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
# remove what dead processes left in shared memory.
cleanup() {
  local status=$?
  trap - EXIT INT TERM
  stop "${PIDS[@]}"
  "$BIN/toast-simulator" cleanup >/dev/null 2>&1 || true
  exit "$status"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# The predictor arguments for a model stem or a baseline name.
predictor_args() {
  case "$1" in
    cold | shift) echo "--baseline $1" ;;
    *) echo "--model $1" ;;
  esac
}
