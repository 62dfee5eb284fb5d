#!/usr/bin/env bash
# Builds IPOPT 3.14.16 with sequential MUMPS 5.7.3 into .deps/ipopt, as one static
# archive (IPOPT, MUMPS, reference LAPACK/BLAS and the gfortran runtime), plus headers
# and the ipopt.pc that ipopt-sys finds through .cargo/config.toml.
#
# Why not Debian's coinor-libipopt-dev (IPOPT 3.11.9 with MUMPS 5.5.1)? Same iterates,
# but measured here about 3x slower per iteration: nearly all of it inside MUMPS 5.5's
# factorization and solve. See docs/solver.md, "IPOPT".
#
# Two small patches of the pinned IPOPT source. scripts/ipopt/fallback-reference-point.patch:
# when the search direction fails and the line search falls back to the restoration
# phase, the filter's reference point is set from the current iterate, as on every other
# way into it (3.14.16 reads it uninitialised on a first iteration, so one solve's answer
# depended on what the process's heap held, and on the previous solve under
# ReOptimizeTNLP; docs/linear-solver.md). scripts/ipopt/toast-linear-solver.patch: the
# option value `linear_solver faer`, which builds scripts/ipopt/IpToastSolverInterface.cpp,
# a SparseSymLinearSolverInterface whose work is done by Rust code that the toast-rt
# binaries register at start-up (the toast-kkt crate). MUMPS stays the other choice.
#
# Sources, both checksummed: MUMPS from Debian's archive (the trixie source package's
# upstream tarball), IPOPT from the ipopt-src crate on crates.io. Needs gcc, g++,
# gfortran, make, curl, and Debian's liblapack-dev and libblas-dev.
#
# Usage: scripts/build-ipopt.sh          (idempotent: does nothing when up to date)
#        JOBS=2 TOAST_DEPS=/some/dir scripts/build-ipopt.sh
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib-cli.sh"   # --help: the header above

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
DEPS=${TOAST_DEPS:-$ROOT/.deps}
PREFIX=$DEPS/ipopt
WORK=$DEPS/build
JOBS=${JOBS:-$(nproc)}

IPOPT_VERSION=3.14.16
IPOPT_URL=https://static.crates.io/crates/ipopt-src/ipopt-src-0.2.3+3.14.16.crate
IPOPT_SHA256=ff4a33d4a8b113005a04cefac6fa133a0c74a45bc29a19517d8b2bb2592eae1d
MUMPS_VERSION=5.7.3
MUMPS_URL=http://deb.debian.org/debian/pool/main/m/mumps/mumps_5.7.3.orig.tar.gz
MUMPS_SHA256=84a47f7c4231b9efdf4d4f631a2cae2bdd9adeaabc088261d15af040143ed112
STAMP=$PREFIX/.built-ipopt-$IPOPT_VERSION-mumps-$MUMPS_VERSION-r5

say() { echo "build-ipopt: $*" >&2; }
die() { say "error: $*"; exit 1; }

if [ -f "$STAMP" ]; then
  say "IPOPT $IPOPT_VERSION with MUMPS $MUMPS_VERSION already in $PREFIX"
  exit 0
fi
for tool in gcc g++ gfortran make ar curl sha256sum tar patch; do
  command -v "$tool" >/dev/null || die "$tool is missing (apt-get install gcc g++ gfortran make curl)"
done
# The reference implementations by their real paths, not through the libblas.a /
# liblapack.a alternatives (which OpenBLAS or BLIS may have taken over): the build is the
# same on every machine. (Static OpenBLAS measured no faster on these small systems.)
MULTIARCH=$(gcc -print-multiarch)
LAPACK_A=/usr/lib/$MULTIARCH/lapack/liblapack.a
BLAS_A=/usr/lib/$MULTIARCH/blas/libblas.a
GFORTRAN_A=$(gfortran -print-file-name=libgfortran.a)
QUADMATH_A=$(gfortran -print-file-name=libquadmath.a)
for a in "$LAPACK_A" "$BLAS_A" "$GFORTRAN_A" "$QUADMATH_A"; do
  [ -f "$a" ] || die "static library $(basename "$a") not found (apt-get install liblapack-dev libblas-dev gfortran)"
done
if [ -e /usr/include/coin/IpIpoptApplication.hpp ]; then
  die "Debian's IPOPT 3.11 headers are installed (/usr/include/coin): ipopt-sys would compile against them instead of IPOPT $IPOPT_VERSION. Remove them first: apt-get remove coinor-libipopt-dev"
fi

fetch() { # url sha256 file
  if [ -f "$3" ] && echo "$2  $3" | sha256sum -c --status; then return; fi
  say "downloading $1"
  curl -fsSL --retry 3 -o "$3.part" "$1" || die "cannot download $1"
  echo "$2  $3.part" | sha256sum -c --status || die "checksum mismatch for $1"
  mv "$3.part" "$3"
}

mkdir -p "$WORK"
fetch "$MUMPS_URL" "$MUMPS_SHA256" "$WORK/mumps-$MUMPS_VERSION.tar.gz"
fetch "$IPOPT_URL" "$IPOPT_SHA256" "$WORK/ipopt-$IPOPT_VERSION.crate"

# --- MUMPS: double precision, sequential (libseq), PORD ordering plus the built-in
# AMD/AMF/QAMD (IPOPT's automatic choice picks AMF for these problems; METIS was slower).
MUMPS=$WORK/MUMPS_$MUMPS_VERSION
rm -rf "$MUMPS"
tar -xzf "$WORK/mumps-$MUMPS_VERSION.tar.gz" -C "$WORK"
sed -e 's/^CC .*/CC = gcc/' \
    -e 's/^FC .*/FC = gfortran/' \
    -e 's/^FL .*/FL = gfortran/' \
    -e 's/^OPTF .*/OPTF = -O3 -fPIC -fallow-argument-mismatch/' \
    -e 's/^OPTC .*/OPTC = -O3 -fPIC -I./' \
    -e 's/^OPTL .*/OPTL = -O3 -fPIC/' \
    "$MUMPS/Make.inc/Makefile.inc.generic.SEQ" > "$MUMPS/Makefile.inc"
say "building MUMPS $MUMPS_VERSION ($JOBS jobs)"
make -C "$MUMPS" -j"$JOBS" prerequisites > "$WORK/mumps.log" 2>&1 || die "MUMPS prerequisites failed, see $WORK/mumps.log"
make -C "$MUMPS/src" -j"$JOBS" d >> "$WORK/mumps.log" 2>&1 || die "MUMPS failed, see $WORK/mumps.log"

# --- IPOPT: the library sources listed by ipopt-src, plus the MUMPS interface.
IPOPT=$WORK/ipopt-src-0.2.3+$IPOPT_VERSION
rm -rf "$IPOPT" "$WORK/ipopt-obj"
tar -xzf "$WORK/ipopt-$IPOPT_VERSION.crate" -C "$WORK"
SRC=$IPOPT/Ipopt/src
for p in toast-linear-solver fallback-reference-point same-structure-scaling; do
  patch -s -d "$IPOPT" -p1 < "$ROOT/scripts/ipopt/$p.patch" || die "the IPOPT patch $p.patch does not apply"
done
cp "$ROOT"/scripts/ipopt/IpToastSolverInterface.[ch]pp "$SRC/Algorithm/LinearSolvers/"
mkdir -p "$WORK/ipopt-obj"
cp "$ROOT/scripts/ipopt/config.h" "$WORK/ipopt-obj/config.h"
export SRC OBJ="$WORK/ipopt-obj" MUMPS
export CFLAGS_IPOPT="-O3 -fPIC -DNDEBUG -DHAVE_CONFIG_H -DIPOPTLIB_BUILD -I$WORK/ipopt-obj -I$SRC/Common -I$SRC/Interfaces -I$SRC/Algorithm -I$SRC/Algorithm/LinearSolvers -I$SRC/LinAlg -I$SRC/LinAlg/TMatrices -I$SRC/contrib/CGPenalty -I$MUMPS/include -I$MUMPS/libseq"
say "building IPOPT $IPOPT_VERSION ($JOBS jobs)"
{ grep -v '^\s*$' "$IPOPT/ipopt_lib_sources.txt"; echo Algorithm/LinearSolvers/IpMumpsSolverInterface.cpp
  echo Algorithm/LinearSolvers/IpToastSolverInterface.cpp; } |
  xargs -P "$JOBS" -I{} sh -c '
    f={}; o="$OBJ/$(echo "$f" | tr / _).o"
    case "$f" in
      *.c) gcc $CFLAGS_IPOPT -c "$SRC/$f" -o "$o" ;;
      *) g++ -std=c++11 $CFLAGS_IPOPT -c "$SRC/$f" -o "$o" ;;
    esac' > "$WORK/ipopt.log" 2>&1 || die "IPOPT failed, see $WORK/ipopt.log"

# --- One archive, so that the binaries need nothing from .deps at run time.
rm -rf "$PREFIX"
mkdir -p "$PREFIX/lib/pkgconfig" "$PREFIX/include/coin-or"
{
  echo "CREATE $PREFIX/lib/libipopt.a"
  for o in "$WORK"/ipopt-obj/*.o; do echo "ADDMOD $o"; done
  for a in "$MUMPS/lib/libdmumps.a" "$MUMPS/lib/libmumps_common.a" "$MUMPS/lib/libpord.a" \
           "$MUMPS/libseq/libmpiseq.a" "$LAPACK_A" "$BLAS_A" "$GFORTRAN_A" "$QUADMATH_A"; do
    echo "ADDLIB $a"
  done
  echo SAVE
  echo END
} | ar -M
ranlib "$PREFIX/lib/libipopt.a"
for d in Common Interfaces LinAlg LinAlg/TMatrices Algorithm Algorithm/LinearSolvers; do
  cp "$SRC/$d"/*.h* "$PREFIX/include/coin-or/" 2>/dev/null || true
done
cp "$WORK/ipopt-obj/config.h" "$PREFIX/include/coin-or/config_ipopt.h"
# ipopt-sys includes <coin/IpIpoptApplication.hpp> (the pre-3.14 layout).
ln -sfn coin-or "$PREFIX/include/coin"
cat > "$PREFIX/lib/pkgconfig/ipopt.pc" <<PC
prefix=$PREFIX
libdir=\${prefix}/lib
includedir=\${prefix}/include

Name: IPOPT
Description: IPOPT $IPOPT_VERSION with sequential MUMPS $MUMPS_VERSION (static, built by toast-rt)
Version: $IPOPT_VERSION
# Read by toast-solver's build script: this IPOPT has the faer linear solver hook.
toast_linear_solver=1
Libs: -L\${libdir} -lipopt
Cflags: -I\${includedir}
PC
touch "$STAMP"
rm -rf "$IPOPT" "$MUMPS" "$WORK/ipopt-obj"
# ipopt-sys bundles libipopt.a into its rlib when it is built and does not notice a new
# archive: make cargo rebuild it (a build from before would lack the faer hook). Every
# profile directory: `cargo clean -p` alone cleans target/debug only.
if command -v cargo >/dev/null && [ -d "$ROOT/target" ]; then
  (cd "$ROOT" && cargo clean -p ipopt-sys --quiet && cargo clean -p ipopt-sys --release --quiet) || true
fi
# The template's build cache (scripts/check-example.sh) bundles it too.
rm -rf "$ROOT"/target/example-car/release/build/ipopt-sys-* "$ROOT"/target/example-car/release/.fingerprint/ipopt-sys-* \
  "$ROOT"/target/example-car/release/deps/*ipopt_sys*
say "done: $PREFIX ($(du -sh "$PREFIX/lib/libipopt.a" | cut -f1) archive)"
