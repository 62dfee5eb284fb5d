#!/usr/bin/env bash
# Checks the Dockerfile's run stage without a container engine: a minimal Debian
# bookworm (debootstrap --variant=minbase, close to debian:bookworm-slim) with the
# Debian packages the run stage installs (read from the Dockerfile), the binaries of
# TOAST_BIN, scripts/ and models/ where the image puts them (/opt/toast-rt), and then,
# inside that root (chroot, /proc, /dev and /dev/shm bound from the host): the binaries'
# libraries resolve, a dataset is solved, a shipped model is evaluated (with figures: the
# font), a network is trained, the pipeline runs (scripts/run.sh: taskset, iceoryx2 in
# /dev/shm) and scripts/compare-cv.py runs. Root; not in CI.
#
#   scripts/k8s/run-stage-chroot.sh [--rootfs /var/tmp/toast-rootfs]
#
# What this does not check: the build stage (rustup, scripts/setup.sh and the cargo
# build inside the image); the binaries here are TOAST_BIN's, built on this machine.
set -euo pipefail
USAGE="scripts/k8s/run-stage-chroot.sh [--rootfs DIR]"
source "$(dirname "${BASH_SOURCE[0]}")/../slurm/lib-slurm.sh"

ROOTFS=/var/tmp/toast-rootfs
while (($#)); do
  case "$1" in
    --rootfs) need "$@"; ROOTFS=$2; shift 2 ;;
    -h | --help) sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) usage_error "unknown argument $1 (see --help)" ;;
  esac
done
[[ $(id -u) == 0 ]] || { echo "run-stage-chroot: run as root (debootstrap, chroot, mounts)" >&2; exit 2; }
need_bin toast-solver toast-predictor toast-simulator toast-lab
"$TOAST_BIN/toast-predictor" train --help >/dev/null 2>&1 || { echo "run-stage-chroot: $TOAST_BIN/toast-predictor has no train command" >&2; exit 2; }

# The run stage's packages: the apt-get install line after the last FROM.
PACKAGES=$(awk '/^FROM /{stage = ""} {stage = stage $0 "\n"} END {printf "%s", stage}' "$TOAST_ROOT/Dockerfile" |
  tr '\n' ' ' | sed -E 's/\\ +/ /g' | grep -oE 'install -y --no-install-recommends [a-z0-9. +-]+' | head -1 |
  sed 's/install -y --no-install-recommends //')
[[ -n $PACKAGES ]] || { echo "run-stage-chroot: cannot read the run stage's packages from the Dockerfile" >&2; exit 1; }
echo "run-stage-chroot: the run stage installs: $PACKAGES"

if [[ ! -x $ROOTFS/bin/bash ]]; then
  command -v debootstrap >/dev/null || DEBIAN_FRONTEND=noninteractive apt-get install -y -qq debootstrap >/dev/null
  debootstrap --variant=minbase bookworm "$ROOTFS" http://deb.debian.org/debian >/dev/null
fi
echo "run-stage-chroot: root $ROOTFS, Debian $(cat "$ROOTFS/etc/debian_version")"
MOUNTS=()
cleanup() {
  local k
  for ((k = ${#MOUNTS[@]} - 1; k >= 0; k--)); do umount "${MOUNTS[$k]}" 2>/dev/null || true; done
}
trap cleanup EXIT
for m in proc dev dev/pts dev/shm; do
  mountpoint -q "$ROOTFS/$m" && continue
  if [[ $m == proc ]]; then mount -t proc proc "$ROOTFS/proc"; else mount --bind "/$m" "$ROOTFS/$m"; fi
  MOUNTS+=("$ROOTFS/$m")
done
cp /etc/resolv.conf "$ROOTFS/etc/resolv.conf"
# shellcheck disable=SC2086 # the package list is words
chroot "$ROOTFS" /bin/sh -c "apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $PACKAGES >/dev/null"

# What the image's COPY lines put in place.
rm -rf "$ROOTFS/opt/toast-rt" "$ROOTFS/work"
mkdir -p "$ROOTFS/opt/toast-rt/bin" "$ROOTFS/work"
for b in toast-solver toast-predictor toast-simulator toast-lab; do cp -L "$TOAST_BIN/$b" "$ROOTFS/opt/toast-rt/bin/"; done
cp -r "$TOAST_ROOT/scripts" "$TOAST_ROOT/models" "$ROOTFS/opt/toast-rt/"
rm -rf "$ROOTFS"/opt/toast-rt/models/*.eval

inside() {
  echo "run-stage-chroot: \$ $*"
  chroot "$ROOTFS" /usr/bin/env -i HOME=/root TOAST_ROOT=/opt/toast-rt TOAST_BIN=/opt/toast-rt/bin \
    PATH=/opt/toast-rt/bin:/usr/bin:/bin /bin/bash -c "cd /work && $*"
}
inside 'for b in /opt/toast-rt/bin/*; do ldd "$b" | grep -q "not found" && { ldd "$b"; exit 1; }; done; echo "every library of the four binaries resolves"'
inside 'toast-solver dataset --problem rover --samples 40 --seed 0 --jobs 2 --out /work/rover 2>&1 | tail -1'
inside 'toast-lab eval --model /opt/toast-rt/models/rover-ff-lagrangian-mse --data /work/rover --max-samples 8 --out /work/eval >/dev/null && ls /work/eval'
inside 'toast-predictor train --data /work/rover --arch ff --loss mse --epochs 1 --out /work/m 2>&1 | tail -1'
inside '/opt/toast-rt/scripts/run.sh --problem rover --predictor shift --scenarios 1 --cycles 5 --out /work/run | tail -4'
inside 'python3 /opt/toast-rt/scripts/compare-cv.py /work/eval /work/eval | tail -2'
echo "run-stage-chroot: the run stage's packages suffice for these commands"
