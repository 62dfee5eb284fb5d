#!/usr/bin/env bash
# Starts a problem of your own in a crate outside this checkout: copies the template
# examples/car/ (its sources, tests, Cargo.toml and Cargo.lock; not its target/) to DEST,
# points its toast-rt dependencies at this checkout by absolute path, and installs
# DEST/.cargo/config.toml, which tells ipopt-sys where scripts/setup.sh built IPOPT
# (without it, a build outside this checkout tries to download IPOPT and fails). Run
# scripts/setup.sh first. Then: cd DEST && cargo build --release (docs/your-problem.md).
#
#   scripts/new-problem.sh DEST        # DEST: a new or empty folder
set -euo pipefail
USAGE="scripts/new-problem.sh DEST"
source "$(dirname "${BASH_SOURCE[0]}")/lib-cli.sh"
ROOT=$CLI_ROOT
DEST=""
while (($#)); do
  case "$1" in
    -h | --help) sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) usage_error "unknown option $1 (see --help)" ;;
    *) [[ -z $DEST ]] || usage_error "one DEST only (got $DEST and $1)"; DEST=$1; shift ;;
  esac
done
[[ -n $DEST ]] || usage_error "DEST is missing"
die() { echo "new-problem.sh: $1" >&2; exit "${2:-2}"; }

TEMPLATE=$ROOT/examples/car
DEPS=${TOAST_DEPS:-$ROOT/.deps}
CONFIG=$DEPS/cargo-config.toml
[[ -f $CONFIG ]] || die "$CONFIG is missing: run scripts/setup.sh first (it builds IPOPT and writes that file)"
if [[ -e $DEST && ! -d $DEST ]]; then die "$DEST is a file, not a folder"; fi
if [[ -d $DEST && -n $(ls -A -- "$DEST") ]]; then die "$DEST is not empty: give a new or empty folder"; fi
mkdir -p -- "$DEST" || die "cannot make $DEST"
DEST=$(cd -- "$DEST" && pwd -P)
[[ $DEST != "$(cd "$TEMPLATE" && pwd -P)" ]] || die "DEST is the template itself"

for f in "$TEMPLATE"/*; do
  [[ $(basename "$f") == target ]] || cp -R -- "$f" "$DEST/"
done
# path = "../../planner" -> path = "/abs/checkout/planner", escaped for TOML and sed.
abs=${ROOT//\\/\\\\}
abs=${abs//\"/\\\"}
abs=$(printf '%s' "$abs" | sed -e 's/[\\&#]/\\&/g')
sed -i -E "s#path = \"\.\./\.\./([A-Za-z0-9_-]+)\"#path = \"$abs/\1\"#" "$DEST/Cargo.toml"
if grep -q 'path = "\.\.' "$DEST/Cargo.toml"; then
  die "$DEST/Cargo.toml still has a relative path dependency: examples/car/Cargo.toml changed its form" 1
fi
for crate in planner solver predictor simulator lab; do
  [[ -f $ROOT/$crate/Cargo.toml ]] || die "$ROOT/$crate/Cargo.toml is missing: is $ROOT a toast-rt checkout?" 1
done
mkdir -p "$DEST/.cargo"
cp -- "$CONFIG" "$DEST/.cargo/config.toml"
cat >&2 <<EOF
new-problem.sh: the template is in $DEST (the toast-rt crates of $ROOT by path; IPOPT of $(cd "$DEPS" && pwd -P)/ipopt by .cargo/config.toml)
  cd $DEST && cargo build --release && target/release/toast-solver problems
  then rename the problem in src/lib.rs and take it through docs/your-problem.md (toast-lab check --problem NAME)
EOF
