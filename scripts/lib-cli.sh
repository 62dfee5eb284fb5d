# Shared by the scripts (sourced): the rules of their command lines and output folders.
# The sourcing script sets USAGE (its usage line) first.

CLI_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

# The sourcing script's header comment (what it runs, where its outputs go): its lines
# after the shebang up to the first that is no comment.
script_help() {
  awk 'NR == 1 && /^#!/ { next } /^#/ { sub(/^# ?/, ""); print; next } { exit }' "$1"
}

# `-h` or `--help` among the script's arguments (before a `--`): its header, exit 0,
# before it checks, builds or runs anything.
for cli_arg in "$@"; do
  case $cli_arg in
    --) break ;;
    -h | --help) script_help "$0"; exit 0 ;;
  esac
done
unset cli_arg

# Fails with the usage line: usage_error MESSAGE
usage_error() {
  echo "$(basename "$0"): $1" >&2
  echo "usage: $USAGE" >&2
  exit 2
}

# Fails with the usage line unless option $1 is followed by a value: need "$@". No value
# of these scripts starts with `--`, so `--out --cycles 5` means a forgotten value.
need() {
  (($# >= 2)) && [[ $2 != --* ]] || usage_error "$1 needs a value"
}

# The file that marks a folder as one of these scripts' output folders.
OUT_MARK=.toast-rt-output

# Empties output folder $1 for a new run, or makes it, and marks it; sets FRESH_OUT to its
# full path. Refuses what is no output folder of these scripts: `.`, `/`, the repository
# root or a folder above it, the home folder, and any folder with files that lacks the
# mark; and a folder another run of these scripts is using (a lock, `<folder>.lock` beside
# it, held on fd 9 for the life of the script and released however it ends). With
# `--or-next` (a default folder, not one the user named) a folder in use is no error: the
# first free one of `$1-2`, `$1-3`, ... is taken instead, and said, so that two runs with
# default settings both run.
fresh_out() {
  local dir=$1 real here k locked=0
  [[ -n $dir ]] || usage_error "--out needs a folder"
  real=$(realpath -m -- "$dir")
  if [[ ${2:-} == --or-next ]]; then
    mkdir -p -- "$(dirname -- "$real")"
    for k in "" $(seq 2 50); do
      exec 9>>"$real${k:+-$k}.lock"
      if flock -n 9; then
        if [[ -n $k ]]; then
          echo "$(basename "$0"): $dir is in use by another run ($(cat "$real.pid" 2>/dev/null || echo "pid unknown")): writing to $real-$k" >&2
        fi
        real=$real${k:+-$k}
        locked=1
        break
      fi
    done
  fi
  here=$(pwd -P)
  if [[ $real == / || $real == "$here" || $real == "$(realpath -m -- "${HOME:-/}")" || $CLI_ROOT/ == "$real"/* ]]; then
    echo "$(basename "$0"): refusing --out $dir: it would delete $real" >&2
    exit 2
  fi
  mkdir -p -- "$(dirname -- "$real")"
  ((locked)) || exec 9>>"$real.lock"
  if ((!locked)) && ! flock -n 9; then
    echo "$(basename "$0"): --out $dir is in use by another run ($(cat "$real.pid" 2>/dev/null || echo "pid unknown")): wait for it or give another --out" >&2
    exit 2
  fi
  echo $$ >"$real.pid"
  if [[ -e $real ]]; then
    if [[ ! -d $real ]]; then
      echo "$(basename "$0"): --out $dir is a file, not a folder" >&2
      exit 2
    fi
    if [[ -n $(ls -A -- "$real") && ! -e $real/$OUT_MARK ]]; then
      echo "$(basename "$0"): refusing --out $dir: it holds files this script did not write (no $OUT_MARK); give a new or empty folder" >&2
      exit 2
    fi
    rm -rf -- "$real"
  fi
  mkdir -p -- "$real"
  FRESH_OUT=$real
  echo "written by $(basename "$0"); deleted and rewritten by its next run into this folder" >"$real/$OUT_MARK"
}
