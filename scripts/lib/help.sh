# The one help system of the scripts (sourced by them; needs no virtual environment):
#   dps_help_if_asked PROG FILE [FUNCTION] -- "$@"
# When an argument is -h or --help, print the help of FILE's argparse parser (FUNCTION,
# default build_parser; FILE relative to the checkout) with the system python3 and only
# its standard library (scripts/lib/help.py), then exit 0. Otherwise return.
# shellcheck shell=bash
dps_help_if_asked() {
  local prog="$1" file="$2" fn="build_parser"
  shift 2
  if [ "${1:-}" != "--" ]; then fn="$1"; shift; fi
  shift
  local a asked=0
  for a in "$@"; do case "$a" in -h | --help) asked=1; break;; esac; done
  [ "$asked" = 1 ] || return 0
  dps_print_help "$prog" "$file" "$fn"
  exit $?
}

# dps_print_help PROG FILE [FUNCTION]: print the help of FILE's parser (see above).
dps_print_help() {
  dps_stdlib_python scripts/lib/help.py "$1" "$(dps_repo)/$2" "${3:-build_parser}"
}

# dps_stdlib_python FILE [ARGS...]: run FILE (relative to the checkout) with python3 -S -B
# (the standard library only: no site-packages, no bytecode written), PYTHONPATH the
# source packages of ros2_ws/src.
dps_stdlib_python() {
  local repo py d path=""
  repo="$(dps_repo)"
  py="$(command -v python3 || command -v python3.11 || true)"
  if [ -z "$py" ]; then
    echo "$(basename "$0"): needs a python3 on PATH" >&2; return 2
  fi
  for d in "$repo"/ros2_ws/src/*/; do
    [ -f "$d/setup.py" ] && path="$path${path:+:}${d%/}"
  done
  local file="$1"; shift
  PYTHONPATH="$path" "$py" -S -B "$repo/$file" "$@"
}

dps_repo() { (cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd); }
