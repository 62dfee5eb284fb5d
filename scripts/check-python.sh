#!/usr/bin/env bash
# Builds the Python package toast_rt (python/, docs/python.md) as a user does, into one
# abi3 wheel with maturin (--locked: python/Cargo.lock), installs it into a venv with
# numpy and pytest (target/python-venv; maturin, numpy, pytest, onnxruntime and onnx from PyPI,
# nothing else) and runs python/tests against the installed wheel, with the shipped
# models' ONNX exports and the built-in engine's outputs (predictor/tests/onnx.rs, run
# with TOAST_ONNX_REFERENCE=target/onnx-reference) for the onnxruntime check. The
# wheel's Rust build uses this checkout's target directory in the profile `wheel`
# (target/wheel, apart from the binaries' target/release: the extension links scripts/ipopt-pic.sh's IPOPT,
# TOAST_IPOPT_PIC, and ipopt-sys keeps the first it saw); the tests that compare with the
# command line use target/release's binaries (skipped where one is not built). PyTorch
# is not installed: the toast_rt.torch tests skip, the NumPy check of their math runs.
# CI runs it (.ci/run).
#
#   scripts/check-python.sh [--venv DIR] [-- PYTEST_ARGS...]
set -euo pipefail
USAGE="scripts/check-python.sh [--venv DIR] [-- PYTEST_ARGS...]"
source "$(dirname "${BASH_SOURCE[0]}")/lib-cli.sh"
ROOT=$CLI_ROOT
VENV=$ROOT/target/python-venv
while (($#)); do
  case "$1" in
    --venv) need "$@"; VENV=$2; shift 2 ;;
    --) shift; break ;;
    -h | --help) sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) usage_error "unknown argument $1 (see --help)" ;;
  esac
done
step() { echo "check-python: $*"; }
started=$SECONDS
if [[ ! -x $VENV/bin/python ]]; then
  step "python3 -m venv $VENV"
  python3 -m venv "$VENV"
fi
step "pip install maturin numpy pytest onnxruntime onnx (PyPI)"
"$VENV/bin/python" -m pip install -q --disable-pip-version-check "maturin>=1.9,<2" numpy pytest onnxruntime onnx
# The IPOPT a shared library can link (scripts/ipopt-pic.sh; scripts/setup.sh writes it).
PIC=${TOAST_IPOPT_PIC:-${TOAST_DEPS:-$ROOT/.deps}/ipopt-pic}
step "scripts/ipopt-pic.sh --out $PIC"
"$ROOT/scripts/ipopt-pic.sh" --out "$PIC"
WHEELS=$ROOT/target/wheels
rm -f "$WHEELS"/toast_rt-*.whl
step "maturin build --profile wheel --locked (python/, target directory $ROOT/target)"
(cd "$ROOT/python" && CARGO_TARGET_DIR=$ROOT/target PKG_CONFIG_PATH=$PIC/lib/pkgconfig "$VENV/bin/maturin" build --profile wheel --locked \
  --interpreter "$VENV/bin/python" --out "$WHEELS")
step "pip install the wheel"
"$VENV/bin/python" -m pip install -q --disable-pip-version-check --force-reinstall --no-deps "$WHEELS"/toast_rt-*.whl
# The exports and the built-in engine's outputs for python/tests/test_onnxruntime.py.
# --workspace: the features of the test command's own build, so nothing is rebuilt there.
REFS=$ROOT/target/onnx-reference
rm -rf "$REFS" && mkdir -p "$REFS"
step "ONNX references: cargo test --workspace --test onnx (TOAST_ONNX_REFERENCE=$REFS)"
(cd "$ROOT" && TOAST_ONNX_REFERENCE=$REFS cargo test -q --locked --workspace --test onnx -- every_shipped_model_exports >/dev/null)
step "pytest python/tests"
# From the checkout's root: python/ holds the package's sources without the native module.
# -rs: every skipped test named with its reason (PyTorch's, without it); a missing
# binary fails (TOAST_REQUIRE_BIN).
(cd "$ROOT" && TOAST_BIN=${TOAST_BIN:-$ROOT/target/release} TOAST_REQUIRE_BIN=1 \
  TOAST_ONNX_REFERENCE=$REFS TOAST_REQUIRE_ONNXRUNTIME=1 "$VENV/bin/python" -m pytest -q -rs -p no:cacheprovider python/tests "$@")
step "done in $((SECONDS - started)) s"
