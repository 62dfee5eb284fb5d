#!/usr/bin/env bash
# Derives from the IPOPT archive of scripts/build-ipopt.sh (.deps/ipopt/lib/libipopt.a)
# the one a shared library can link: the Python package's extension module (python/,
# docs/python.md). That archive bundles Debian's static reference LAPACK and BLAS,
# libgfortran and libquadmath, which are not built position-independent; IPOPT's and
# MUMPS's own objects are (-fPIC). This keeps those objects only (every member no
# system archive holds byte for byte under its name) and writes DIR/lib/libipopt.a
# and DIR/lib/pkgconfig/ipopt.pc, whose toast_shared_libs line links the four as shared ones
# (the system's liblapack.so.3 and libblas.so.3: the reference ones unless Debian's
# alternatives point elsewhere). Seconds; idempotent. scripts/setup.sh runs it.
#
#   scripts/ipopt-pic.sh [--deps DIR] [--out DIR]   # defaults: .deps (TOAST_DEPS), DEPS/ipopt-pic
set -euo pipefail
USAGE="scripts/ipopt-pic.sh [--deps DIR] [--out DIR]"
source "$(dirname "${BASH_SOURCE[0]}")/lib-cli.sh"
DEPS=${TOAST_DEPS:-$CLI_ROOT/.deps}
OUT=""
while (($#)); do
  case "$1" in
    --deps) need "$@"; DEPS=$2; shift 2 ;;
    --out) need "$@"; OUT=$2; shift 2 ;;
    -h | --help) sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) usage_error "unknown argument $1 (see --help)" ;;
  esac
done
OUT=$(realpath -m -- "${OUT:-$DEPS/ipopt-pic}")
SRC=$DEPS/ipopt/lib/libipopt.a
[[ -f $SRC ]] || { echo "ipopt-pic: $SRC is missing: run scripts/build-ipopt.sh (scripts/setup.sh) first" >&2; exit 1; }
if [[ -f $OUT/lib/libipopt.a && $OUT/lib/libipopt.a -nt $SRC && -f $OUT/lib/pkgconfig/ipopt.pc ]]; then
  echo "ipopt-pic: $OUT is up to date" >&2
  exit 0
fi
MULTIARCH=$(gcc -print-multiarch)
SYSTEM=(/usr/lib/"$MULTIARCH"/lapack/liblapack.a /usr/lib/"$MULTIARCH"/blas/libblas.a
  "$(gfortran -print-file-name=libgfortran.a)" "$(gfortran -print-file-name=libquadmath.a)")
T=$(mktemp -d); trap 'rm -rf "$T"' EXIT
python3 - "$SRC" "$T/obj" "${SYSTEM[@]}" <<'PY'
import hashlib, os, sys
src, out, system = sys.argv[1], sys.argv[2], sys.argv[3:]

def members(path):
    data = open(path, "rb").read()
    assert data[:8] == b"!<arch>\n", f"{path}: not an ar archive"
    pos, longnames = 8, b""
    while pos < len(data):
        h = data[pos:pos + 60]
        name, size = h[:16].decode().rstrip(), int(h[48:58].decode())
        body = data[pos + 60:pos + 60 + size]
        pos += 60 + size + (size & 1)
        if name in ("/", "/SYM64/"):
            continue
        if name == "//":
            longnames = body
            continue
        if name.startswith("/"):
            off = int(name[1:])
            name = longnames[off:longnames.index(b"/\n", off)].decode()
        yield name.rstrip("/"), body

# A member is the system's when a system archive holds the same bytes under its name.
theirs = {(n, hashlib.sha256(b).digest()) for a in system for n, b in members(a)}
os.makedirs(out)
everything = list(members(src))
kept = 0
for k, (name, body) in enumerate(everything):
    if (name, hashlib.sha256(body).digest()) in theirs:
        continue
    open(os.path.join(out, f"{k:05d}-{name}"), "wb").write(body)
    kept += 1
print(f"ipopt-pic: kept {kept} of {len(everything)} members (IPOPT and MUMPS)", file=sys.stderr)
PY
mkdir -p "$OUT/lib/pkgconfig"
rm -f "$OUT/lib/libipopt.a.tmp"
(cd "$T/obj" && ar qc "$OUT/lib/libipopt.a.tmp" ./*.o) && ranlib "$OUT/lib/libipopt.a.tmp"
mv "$OUT/lib/libipopt.a.tmp" "$OUT/lib/libipopt.a"
LIBDIR=/usr/lib/$MULTIARCH
cat >"$OUT/lib/pkgconfig/ipopt.pc" <<PC
prefix=$OUT
libdir=\${prefix}/lib
includedir=$DEPS/ipopt/include

Name: IPOPT
Description: IPOPT with sequential MUMPS (static, position-independent; LAPACK, BLAS, gfortran shared), derived by toast-rt's scripts/ipopt-pic.sh
Version: $(sed -n 's/^Version: //p' "$DEPS/ipopt/lib/pkgconfig/ipopt.pc")
# Read by toast-solver's build script: this IPOPT has the faer linear solver hook.
toast_linear_solver=1
# Read by the Python package's build script (python/build.rs): the shared libraries the
# archive needs, as link arguments (ipopt-sys links every library of Libs alike: static).
toast_shared_libs=-L$LIBDIR/lapack -L$LIBDIR/blas -llapack -lblas -lgfortran -lquadmath
Libs: -L\${libdir} -lipopt
Cflags: -I\${includedir}
PC
# ipopt-sys bundles the archive into its rlib and does not notice a new one (its build
# script reads the pkg-config file once): make the wheel's build (profile `wheel`,
# python/Cargo.toml) redo it; the binaries' release build never links this one.
rm -rf "$CLI_ROOT"/target/wheel/build/ipopt-sys-* "$CLI_ROOT"/target/wheel/.fingerprint/ipopt-sys-* \
  "$CLI_ROOT"/target/wheel/deps/*ipopt_sys* "$CLI_ROOT"/python/target/wheel/build/ipopt-sys-* \
  "$CLI_ROOT"/python/target/wheel/.fingerprint/ipopt-sys-* "$CLI_ROOT"/python/target/wheel/deps/*ipopt_sys*
echo "ipopt-pic: wrote $OUT/lib/libipopt.a and its ipopt.pc" >&2
