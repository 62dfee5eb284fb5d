#!/usr/bin/env bash
# The run behind spin-abba-2026-12-24.txt: BLOCKS blocks of ABBA of the main job, block at
# once (A) against --spin-us 200 (B), outputs in DIR/run<k>-us<US>{,.txt};
# then `python3 parse-abba.py DIR` tabulates them.
#   docs/results/pipeline/spin-abba.sh DIR [BLOCKS]   (from the checkout's root, after scripts/setup.sh)
set -u
D=${1:?usage: spin-abba.sh DIR [BLOCKS]}; BLOCKS=${2:-3}
MODEL=models/rover-ff-lagrangian-mse-dagger2
mkdir -p "$D"
i=0
for ((b = 1; b <= BLOCKS; b++)); do
  for us in 0 200 200 0; do
    i=$((i + 1))
    echo "run $i spin-us $us start $(date -u +%T) load $(cut -d' ' -f1-3 /proc/loadavg)"
    if [ "$us" = 0 ]; then SPIN=(); else SPIN=(--spin-us "$us"); fi
    scripts/ab.sh --problem rover --cycles 40 --events goal=10 --interleave "${SPIN[@]}" \
      --out "$D/run$i-us$us" shift "$MODEL" "select:$MODEL" "race:$MODEL" > "$D/run$i-us$us.txt" 2>&1
    echo "run $i exit $? end $(date -u +%T)"
  done
done
