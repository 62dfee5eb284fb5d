#!/usr/bin/env bash
# Sets up a fresh Debian (bookworm) machine for toast-rt: the Debian packages, IPOPT 3.14
# with MUMPS 5.7 (scripts/build-ipopt.sh, into .deps/), .deps/cargo-config.toml (how a
# crate outside this checkout finds that IPOPT: scripts/new-problem.sh), and the release
# build of the pipeline's binaries (toast-predictor without its training: see below).
# Idempotent: run it again after a pull. Needs Rust (rustup) already installed.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib-cli.sh"   # --help: the header above
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"

# python3-venv: the venv scripts/check-python.sh builds and tests the Python package in.
PACKAGES=(gcc g++ gfortran make patch cmake pkg-config libclang-dev curl ca-certificates liblapack-dev libblas-dev util-linux fonts-dejavu-core python3-venv)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO=sudo
  echo "setup: installing ${missing[*]}" >&2
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
command -v cargo >/dev/null || { echo "setup: error: cargo not found; install Rust from https://rustup.rs" >&2; exit 1; }

# The three processes of the pipeline, all the main job runs; the lab (toast-lab), the
# trainer (toast-predictor with its default `train` feature) and the benchmarks build on
# demand (scripts/reproduce-models.sh, cargo bench). One cargo invocation: two (say, the
# predictor and simulator while IPOPT builds) resolve features apart and compile
# iceoryx2, serde and the planner twice, which costs more than the overlap gains.
scripts/build-ipopt.sh
# --no-default-features leaves the trainer out; the malloc override stays in.
cargo build --release --locked -p toast-solver -p toast-predictor -p toast-simulator --no-default-features \
  --features toast-solver/malloc-override,toast-predictor/malloc-override --bins
# Where a crate outside this checkout finds that IPOPT: .cargo/config.toml points
# ipopt-sys at .deps/ by a path relative to this checkout, which a crate elsewhere does
# not see (its build would try to download IPOPT). scripts/new-problem.sh installs this
# file as the new crate's .cargo/config.toml (docs/your-problem.md).
DEPS=${TOAST_DEPS:-$ROOT/.deps}
PC=$DEPS/ipopt/lib/pkgconfig
[ -f "$PC/ipopt.pc" ] || { echo "setup: error: $PC/ipopt.pc is missing after scripts/build-ipopt.sh" >&2; exit 1; }
PC=${PC//\\/\\\\}
PC=${PC//\"/\\\"}
cat >"$DEPS/cargo-config.toml.tmp" <<EOF
# Written by scripts/setup.sh of $ROOT (rewritten by its next run).
# Install it as .cargo/config.toml of a crate outside that checkout
# (scripts/new-problem.sh does): ipopt-sys then finds the IPOPT 3.14 + MUMPS 5.7 that
# scripts/build-ipopt.sh built, instead of trying to download one. As in the checkout,
# a PKG_CONFIG_PATH set in the environment takes precedence.
[env]
PKG_CONFIG_PATH = "$PC"
EOF
mv "$DEPS/cargo-config.toml.tmp" "$DEPS/cargo-config.toml"
# The IPOPT the Python package's extension module links (a shared library cannot take
# the static system LAPACK, BLAS and gfortran of .deps/ipopt): python/.cargo/config.toml
# points its build there (docs/python.md).
TOAST_DEPS=$DEPS scripts/ipopt-pic.sh
echo "setup: done; binaries in target/release (toast-solver, toast-predictor without training, toast-simulator)" >&2
