#!/usr/bin/env bash
# The fault suite (issue 33): applies each fault to the real binaries and scripts and
# verifies what must hold after it. Each case prints what it did and what it verified;
# the script exits 1 if any verification failed.
#
#   scripts/faults.sh [--quick] [--out DIR] [--files N] [--flags N] [--cases N] [--seed S]
#                     [--only LIST] [--no-build]
#
# Cases (--only takes a comma-separated list of these names):
#   alone    a rover run made alone: the reference of the rogue cases
#   rogue    a rogue that made the services first (admitting four writers) publishes
#            well-formed messages of another run on all three at 500 Hz while the same
#            run is made again: 0 of them used (the drops counted in every log), the
#            records equal to the run made alone; a rogue started after the pipeline is
#            refused as a writer of every service
#   two      two scripts/run.sh started at once with default settings: both finish, each
#            in its own folder, on its own services, and each one's records equal the
#            run made alone
#   stop     SIGSTOP of the simulator, the predictor, the solver for 1.5 s (15 cycles at
#            10 Hz), then SIGCONT: the run goes on to its end, missing cycles only around
#            the stop
#   kill     SIGKILL, SIGTERM and SIGINT of each process of scripts/run.sh, and of
#            scripts/run.sh and scripts/ab.sh themselves: no process left, no last .done
#            and an INCOMPLETE marker on an interrupted run, records whole and without a
#            gap up to the last finished cycle
#   inputs   toast-bad-inputs: bad files of every kind the binaries read and generated
#            values of every flag with a value (--files, --flags; default 5000 each), 0
#            panics, each bad input refused in one line with exit 2
#   props    the property tests of every file reader and of the wire
#            (faults/tests/bad_files.rs, wire_messages.rs; release build, built here
#            whatever --no-build says), --cases cases per property (default 1000): 0 failures
# --quick: the CI size (shorter runs, 400 + 400 bad inputs, 100 cases a property, ab.sh
# and SIGINT cases left out). Outputs in DIR (default out/faults): each case's folder
# and logs.
# --seed S: the seed of the bad inputs and of the property tests' cases (their
# PROPTEST_RNG_SEED); default a fresh one, drawn from /dev/urandom and printed first, so
# that every run tries new inputs and any run can be repeated with --seed. A property
# test's failure is appended by proptest to faults/tests/regressions/<file>.txt (a `cc`
# line) and replayed first by every later `cargo test`: commit that file, with a plain
# test of the failing input in the file's `found` module; a sweep's defect keeps its input
# in DIR/bad-inputs/ (reproduce it with the same --seed).
set -uo pipefail
USAGE="scripts/faults.sh [--quick] [--out DIR] [--files N] [--flags N] [--cases N] [--seed S] [--only LIST] [--no-build]"
source "$(dirname "${BASH_SOURCE[0]}")/lib-cli.sh"
ROOT=$CLI_ROOT
B="${TOAST_BIN:-$ROOT/target/release}"
OUT="" QUICK=0 FILES="" FLAGS="" CASES="" SEED="" ONLY="alone,rogue,two,stop,kill,inputs,props" BUILD=1
while (($#)); do
  case "$1" in
    --quick) QUICK=1; shift ;;
    --out) need "$@"; OUT=$2; shift 2 ;;
    --files) need "$@"; FILES=$2; shift 2 ;;
    --flags) need "$@"; FLAGS=$2; shift 2 ;;
    --cases) need "$@"; CASES=$2; shift 2 ;;
    --seed) need "$@"; SEED=$2; shift 2 ;;
    --only) need "$@"; ONLY=$2; shift 2 ;;
    --no-build) BUILD=0; shift ;;
    -h | --help) sed -n '2,41p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) usage_error "unknown argument $1 (see --help)" ;;
  esac
done
if ((QUICK)); then FILES=${FILES:-400} FLAGS=${FLAGS:-400} CASES=${CASES:-100}; else FILES=${FILES:-5000} FLAGS=${FLAGS:-5000} CASES=${CASES:-1000}; fi
[[ $CASES =~ ^[1-9][0-9]{0,8}$ ]] || usage_error "--cases $CASES: a number of cases, 1 to 999999999"
FRESH=""
if [[ -z $SEED ]]; then SEED=$(od -An -N6 -tu8 /dev/urandom | tr -d ' ') FRESH=" (drawn fresh)"; fi
[[ $SEED =~ ^[0-9]{1,19}$ ]] || usage_error "--seed $SEED: a seed is a non-negative integer"
if [[ -n $OUT ]]; then fresh_out "$OUT"; else fresh_out "$ROOT/out/faults" --or-next; fi
OUT=$FRESH_OUT
cd "$ROOT" || exit 2
if ((BUILD)); then
  echo "building the binaries and the suite's tools (release)"
  cargo build --release --locked -p toast-solver -p toast-predictor -p toast-simulator -p toast-lab -p toast-faults \
    --bins 2>"$OUT/build.log" || { tail -20 "$OUT/build.log"; exit 1; }
fi
# The property tests (props) need the solver alone, beside their own test binaries.
NEED=(toast-solver)
[[ $ONLY == props ]] || NEED+=(toast-predictor toast-simulator toast-lab toast-rogue toast-records toast-bad-inputs)
for b in "${NEED[@]}"; do
  [[ -x $B/$b ]] || { echo "$B/$b is missing (run without --no-build)" >&2; exit 2; }
done
echo "fault suite: $(date -u '+%F %T UTC'), $(nproc) cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)), outputs in $OUT"
echo "seed $SEED$FRESH: --seed $SEED draws the same bad inputs and property cases again"

PASS=0 FAIL=0 FAILED=()
CASE=""
verify() { # verify WHAT CMD...: runs CMD, counts and prints the verdict
  local what=$1
  shift
  if "$@"; then
    PASS=$((PASS + 1)); echo "  PASS: $what"
  else
    FAIL=$((FAIL + 1)); FAILED+=("$CASE: $what"); echo "  FAIL: $what"
  fi
}
records() { # records DIR ARGS...: toast-records check, its lines indented, counted as one verification
  local dir=$1
  shift
  echo "  records of $(basename "$dir"):"
  if "$B/toast-records" check "$dir" "$@"; then
    PASS=$((PASS + 1))
  else
    FAIL=$((FAIL + 1)); FAILED+=("$CASE: records of $dir")
  fi
}
same() { # same A B: the two runs' records agree
  echo "  $(basename "$1") against $(basename "$2"):"
  if "$B/toast-records" same "$1" "$2"; then
    PASS=$((PASS + 1))
  else
    FAIL=$((FAIL + 1)); FAILED+=("$CASE: $(basename "$2") differs from $(basename "$1")")
  fi
}
want() { [[ ",$ONLY," == *",$1,"* ]]; }

# Every process this script starts, stopped by pid on any exit.
MINE=()
cleanup() {
  local pid
  for pid in "${MINE[@]}"; do kill -TERM "$pid" 2>/dev/null; done
  sleep 0.2
  for pid in "${MINE[@]}"; do kill -KILL "$pid" 2>/dev/null; done
  "$B/toast-simulator" cleanup >/dev/null 2>&1
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# Whether pid $1 is a live process (a zombie, dead but not yet reaped by its new parent,
# is not).
alive() { [[ -e /proc/$1 ]] && ! grep -q '^State:[[:space:]]*Z' "/proc/$1/status" 2>/dev/null; }
left() { local p n=0; for p in "$@"; do alive "$p" && n=$((n + 1)); done; echo $n; }
# Waits until `$1` holds at least $2 lines (records.jsonl of a run), at most $3 s.
wait_lines() {
  local t=0
  until [[ -f $1 ]] && (($(wc -l <"$1") >= $2)); do
    sleep 0.02; t=$((t + 1))
    ((t > ${3:-120} * 50)) && { echo "  (timed out waiting for $2 lines of $1)"; return 1; }
  done
}
wait_file() {
  local t=0
  until [[ -e $1 ]]; do
    sleep 0.02; t=$((t + 1))
    ((t > ${2:-60} * 50)) && { echo "  (timed out waiting for $1)"; return 1; }
  done
}
# Children of pid $1 named $2 (the pids a launch script started).
child() { ps -o pid=,comm= --ppid "$1" | awk -v n="$2" '$2 == n { print $1 }'; }
# The number after "dropped" in a log's summary line: number FILE PATTERN (a sed regex with
# one group).
number() { sed -n "s/$2/\1/p" "$1" | tail -1; }

# A pipeline by hand: solver and predictor served for RUN on PREFIX into DIR.
serve() { # serve DIR PREFIX RUN PREDICTOR_ARGS...
  local dir=$1 prefix=$2 run=$3
  shift 3
  mkdir -p "$dir"
  "$B/toast-solver" serve --problem rover --prefix "$prefix" --run "$run" --exit-with-parent --out "$dir" \
    --ready-file "$dir/solver.ready" 2>"$dir/solver.log" &
  SOLVER=$!; MINE+=("$SOLVER")
  "$B/toast-predictor" serve "$@" --prefix "$prefix" --run "$run" --exit-with-parent --out "$dir" \
    --ready-file "$dir/predictor.ready" 2>"$dir/predictor.log" &
  PRED=$!; MINE+=("$PRED")
  wait_file "$dir/solver.ready" && wait_file "$dir/predictor.ready"
}
unserve() { kill -TERM "$PRED" "$SOLVER" 2>/dev/null; wait "$PRED" "$SOLVER" 2>/dev/null; }
simulate() { # simulate DIR PREFIX RUN ARGS... (in the background: SIM)
  local dir=$1 prefix=$2 run=$3
  shift 3
  "$B/toast-simulator" run --problem rover --prefix "$prefix" --run "$run" --exit-with-parent --out "$dir" "$@" \
    2>"$dir/simulator.log" >/dev/null &
  SIM=$!; MINE+=("$SIM")
}

RUN=4242
SIM_ARGS=(--scenarios 2 --cycles 12 --events goal=5 --seed 0)

if want alone || want rogue; then
  CASE=alone
  echo; echo "== alone: rover, shift predictor, ${SIM_ARGS[*]}, run $RUN, made alone (the reference)"
  serve "$OUT/alone" "faults-$$-alone" $RUN --baseline shift --problem rover
  simulate "$OUT/alone" "faults-$$-alone" $RUN "${SIM_ARGS[@]}"
  wait "$SIM"; rc=$?
  unserve
  verify "the run ended with exit 0 (got $rc)" test "$rc" = 0
  records "$OUT/alone"
fi

if want rogue; then
  CASE=rogue
  echo; echo "== rogue: the same run again while toast-rogue publishes problems, warm starts, racing announcements and converged trajectories of another run on its three services (500 Hz each), having made them first"
  P="faults-$$-rogue"
  mkdir -p "$OUT/rogue"
  "$B/toast-rogue" --prefix "$P" --create --hz 500 --seconds 600 --ready-file "$OUT/rogue/rogue.ready" >"$OUT/rogue/rogue.log" 2>&1 &
  ROGUE=$!; MINE+=("$ROGUE")
  wait_file "$OUT/rogue/rogue.ready"
  serve "$OUT/rogue" "$P" $RUN --baseline shift --problem rover
  simulate "$OUT/rogue" "$P" $RUN "${SIM_ARGS[@]}"
  wait "$SIM"; rc=$?
  unserve
  kill -TERM "$ROGUE"; wait "$ROGUE"
  sed 's/^/  | /' "$OUT/rogue/rogue.log"
  verify "the run ended with exit 0 (got $rc)" test "$rc" = 0
  sent=$(number "$OUT/rogue/rogue.log" '.*sent \([0-9]*\) problems.*')
  verify "the rogue published (${sent:-0} problems, as many warm starts and trajectories)" test "${sent:-0}" -gt 100
  for f in solver predictor simulator; do
    grep -h "admits 4 writers" "$OUT/rogue/$f.log" | head -1 | sed "s/^/  | $f: /"
  done
  sp=$(number "$OUT/rogue/solver.log" '.*, \([0-9]*\) problems and [0-9]* warm starts of other runs.*')
  sw=$(number "$OUT/rogue/solver.log" '.*problems and \([0-9]*\) warm starts of other runs.*')
  pp=$(number "$OUT/rogue/predictor.log" '.*dropped \([0-9]*\) problems and.*')
  pt=$(number "$OUT/rogue/predictor.log" '.*problems and \([0-9]*\) trajectories of other runs.*')
  st=$(number "$OUT/rogue/simulator.log" '.*dropped \([0-9]*\) trajectories of other runs.*')
  echo "  foreign messages dropped and counted: solver ${sp:-?} problems + ${sw:-?} warm starts, predictor ${pp:-?} problems + ${pt:-?} trajectories, simulator ${st:-?} trajectories"
  verify "every process dropped and counted the rogue's messages" test "${sp:-0}" -gt 0 -a "${sw:-0}" -gt 0 -a "${pp:-0}" -gt 0 -a "${pt:-0}" -gt 0 -a "${st:-0}" -gt 0
  verify "no record names the rogue (its trajectories say predictor \"rogue\", 999 iterations)" \
    bash -c "! grep -q -e '\"predictor\":\"rogue\"' -e '\"iterations\":999' '$OUT/rogue/records.jsonl'"
  records "$OUT/rogue"
  same "$OUT/alone" "$OUT/rogue"

  echo; echo "== rogue after the pipeline: toast-rogue started once the run is under way, on services toast-rt made"
  P="faults-$$-late"
  serve "$OUT/rogue-late" "$P" $RUN --baseline shift --problem rover
  simulate "$OUT/rogue-late" "$P" $RUN "${SIM_ARGS[@]}"
  wait_lines "$OUT/rogue-late/records.jsonl" 1
  "$B/toast-rogue" --prefix "$P" --hz 500 --seconds 0.5 >"$OUT/rogue-late/rogue.log" 2>&1
  wait "$SIM"; rc=$?
  unserve
  sed 's/^/  | /' "$OUT/rogue-late/rogue.log"
  verify "the run ended with exit 0 (got $rc)" test "$rc" = 0
  verify "the rogue was refused as a writer of all three services" test "$(grep -c 'refused as a writer' "$OUT/rogue-late/rogue.log")" = 3
  verify "it sent nothing" grep -q "sent 0 problems, 0 warm starts, 0 trajectories" "$OUT/rogue-late/rogue.log"
  same "$OUT/alone" "$OUT/rogue-late"
fi

if want two; then
  CASE=two
  TWO_ARGS=()
  ((QUICK)) && TWO_ARGS=(--scenarios 2 --cycles 12)
  echo; echo "== two: scripts/run.sh ${TWO_ARGS[*]:-(default settings)} alone, then twice at once with the same settings"
  rm -rf "$ROOT/out/run-rover-shift" "$ROOT"/out/run-rover-shift-[0-9]*
  scripts/run.sh "${TWO_ARGS[@]}" >"$OUT/two-alone.log" 2>&1; rc=$?
  verify "run.sh alone ended with exit 0 (got $rc)" test "$rc" = 0
  rm -rf "$OUT/two-alone"; cp -r "$ROOT/out/run-rover-shift" "$OUT/two-alone"
  scripts/run.sh "${TWO_ARGS[@]}" >"$OUT/two-a.log" 2>&1 &
  A=$!; MINE+=("$A")
  scripts/run.sh "${TWO_ARGS[@]}" >"$OUT/two-b.log" 2>&1 &
  Bp=$!; MINE+=("$Bp")
  wait "$A"; ra=$?
  wait "$Bp"; rb=$?
  grep -h "in use by another run" "$OUT/two-a.log" "$OUT/two-b.log" | sed 's/^/  | /'
  verify "both runs ended with exit 0 (got $ra and $rb)" test "$ra" = 0 -a "$rb" = 0
  verify "each wrote its own folder (out/run-rover-shift and out/run-rover-shift-2)" \
    test -e "$ROOT/out/run-rover-shift/phase-0.done" -a -e "$ROOT/out/run-rover-shift-2/phase-0.done"
  for d in run-rover-shift run-rover-shift-2; do
    rm -rf "$OUT/two-$d"; cp -r "$ROOT/out/$d" "$OUT/two-$d"
    sp=$(number "$OUT/two-$d/solver.log" '.*, \([0-9]*\) problems and [0-9]* warm starts of other runs.*')
    sw=$(number "$OUT/two-$d/solver.log" '.*problems and \([0-9]*\) warm starts of other runs.*')
    pp=$(number "$OUT/two-$d/predictor.log" '.*dropped \([0-9]*\) problems and.*')
    st=$(number "$OUT/two-$d/simulator.log" '.*dropped \([0-9]*\) trajectories of other runs.*')
    verify "$d: no message of the other run reached it (dropped: solver ${sp:-?}+${sw:-?}, predictor ${pp:-?}, simulator ${st:-?})" \
      test "${sp:-x}${sw:-x}${pp:-x}${st:-x}" = 0000
    records "$OUT/two-$d"
    same "$OUT/two-alone" "$OUT/two-$d"
  done
fi

if want stop; then
  CASE=stop
  CYC=50
  ((QUICK)) && CYC=30
  for victim in simulator predictor solver; do
    echo; echo "== stop: SIGSTOP of the $victim for 1.5 s at cycle 8 of $CYC (10 Hz, solver deadline 100 ms), then SIGCONT"
    P="faults-$$-stop-$victim"
    serve "$OUT/stop-$victim" "$P" $RUN --baseline shift --problem rover
    simulate "$OUT/stop-$victim" "$P" $RUN --scenarios 1 --cycles $CYC --rate 10 --seed 0
    wait_lines "$OUT/stop-$victim/records.jsonl" 8
    case $victim in simulator) V=$SIM ;; predictor) V=$PRED ;; solver) V=$SOLVER ;; esac
    kill -STOP "$V"; n0=$(wc -l <"$OUT/stop-$victim/records.jsonl")
    sleep 1.5
    n1=$(wc -l <"$OUT/stop-$victim/records.jsonl"); kill -CONT "$V"
    echo "  stopped after cycle $n0, continued after cycle $n1"
    wait "$SIM"; rc=$?
    unserve
    verify "the run ended with exit 0 (got $rc)" test "$rc" = 0
    MIN=()
    [[ $victim == solver ]] && MIN=(--misses-at-least 5)
    records "$OUT/stop-$victim" --cycles $CYC --misses-within "$n0-$((n1 + 3))" --answered-after $((n1 + 3)) "${MIN[@]}"
  done
fi

if want kill; then
  CASE=kill
  SIGS=(KILL TERM INT)
  ((QUICK)) && SIGS=(KILL TERM)
  CYC=40
  for victim in toast-simulator toast-predictor toast-solver run.sh ab.sh; do
    for sig in "${SIGS[@]}"; do
      [[ $victim == ab.sh ]] && ((QUICK)) && continue
      d="$OUT/kill-${victim#toast-}-$sig"
      echo; echo "== kill: SIG$sig of $victim at cycle 8"
      # As from a terminal: a background job of this script would ignore SIGINT (bash
      # sets it so for jobs without job control), which no user's Ctrl-C meets.
      if [[ $victim == ab.sh ]]; then
        env --default-signal=INT scripts/ab.sh --scenarios 1 --cycles 20 --out "$d" shift >"$d.log" 2>&1 &
      else
        env --default-signal=INT scripts/run.sh --scenarios 1 --cycles $CYC --out "$d" -- --rate 10 >"$d.log" 2>&1 &
      fi
      S=$!; MINE+=("$S")
      wait_lines "$d/records.jsonl" 8
      KIDS=($(ps -o pid= --ppid "$S"))
      case $victim in
        run.sh | ab.sh) V=$S ;;
        *) V=$(child "$S" "$victim") ;;
      esac
      kill -"$sig" "$V"
      wait "$S"; rc=$?
      # What the launcher started stops by itself: give it a moment.
      for _ in $(seq 100); do (($(left "${KIDS[@]}") == 0)) && break; sleep 0.05; done
      n=$(left "${KIDS[@]}")
      echo "  $(basename "$d"): script exit $rc; its ${#KIDS[@]} children (${KIDS[*]}): $n left"
      verify "no process left" test "$n" = 0
      last=phase-0.done
      [[ $victim == ab.sh ]] && last=phase-1.done
      if [[ $victim == toast-simulator || $victim == run.sh || $victim == ab.sh ]]; then
        verify "interrupted: no $last, an INCOMPLETE marker, a non-zero exit" \
          test ! -e "$d/$last" -a -e "$d/INCOMPLETE" -a "$rc" != 0
        verify "the report says the run is incomplete" \
          bash -c "'$B/toast-simulator' report --dir '$d' --problem rover 2>/dev/null | grep -q 'INCOMPLETE RUN'"
        records "$d"
      else
        verify "the run went on to its end: $last, no INCOMPLETE, exit 0" test -e "$d/$last" -a ! -e "$d/INCOMPLETE" -a "$rc" = 0
        MIN=()
        [[ $victim == toast-solver ]] && MIN=(--misses-at-least 5)
        records "$d" --cycles $CYC "${MIN[@]}"
      fi
    done
  done
fi

if want inputs; then
  CASE=inputs
  echo; echo "== inputs: $FILES bad files and $FLAGS generated flag values through the binaries"
  [[ -d $OUT/alone ]] || { echo "  (needs the alone case's run)"; exit 2; }
  "$B/toast-bad-inputs" --bin "$B" --run-dir "$OUT/alone" --work "$OUT/bad-inputs" --files "$FILES" --flags "$FLAGS" \
    --seed "$SEED" >"$OUT/bad-inputs.txt" 2>"$OUT/bad-inputs.log"
  rc=$?
  sed 's/^/  | /' "$OUT/bad-inputs.txt"
  verify "0 defects over the bad inputs: no panic, no signal, no exit 1, every refusal one line and exit 2 (exit $rc)" test "$rc" = 0
fi

if want props; then
  CASE=props
  echo; echo "== props: the property tests of the file readers and the wire, $CASES cases a property, PROPTEST_RNG_SEED=$SEED"
  started=$SECONDS
  PROPTEST_RNG_SEED=$SEED PROPTEST_CASES=$CASES cargo test --release --locked -p toast-faults \
    --test bad_files --test wire_messages >"$OUT/props.log" 2>&1
  rc=$?
  grep -E '^test |^test result' "$OUT/props.log" | sed 's/^/  | /'
  echo "  ($((SECONDS - started)) s with the build; the log: $OUT/props.log)"
  verify "0 failures of the properties (exit $rc)" test "$rc" = 0
  if ((rc)); then
    echo "  a failing case was appended to faults/tests/regressions/*.txt (git diff shows it):"
    echo "  commit it with a plain test of its input (the 'minimal failing input' in the log)"
    echo "  in the file's \`found\` module; PROPTEST_RNG_SEED=$SEED draws the same cases again"
  fi
fi

echo
echo "fault suite: $PASS verifications passed, $FAIL failed"
for f in "${FAILED[@]}"; do echo "  failed: $f"; done
((FAIL == 0))
