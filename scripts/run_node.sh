#!/usr/bin/env bash
# Start one node of the suite: scripts/run_node.sh PACKAGE EXECUTABLE [ARGS...]
#   (--help lists every executable: scripts/lib/run_node_args.py)
# Uses `ros2 run` when a real ros2 CLI is on PATH, otherwise the installed executable.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck disable=SC1091
. "$here/lib/help.sh"
case "${1:-}" in
  -h | --help) dps_print_help scripts/run_node.sh scripts/lib/run_node_args.py; exit $?;;
esac
if [ $# -lt 2 ]; then
  echo "run_node.sh: give PACKAGE EXECUTABLE [ARGS...] (--help lists the executables)" >&2
  exit 2
fi
# shellcheck disable=SC1091
. "$here/env.sh"
pkg="$1"; exe="$2"; shift 2
if command -v ros2 >/dev/null 2>&1 && ros2 pkg prefix "$pkg" >/dev/null 2>&1; then
  exec ros2 run "$pkg" "$exe" "$@"
fi
bin="$DPS_REPO/ros2_ws/install/$pkg/lib/$pkg/$exe"
if [ ! -x "$bin" ]; then
  echo "run_node.sh: no executable '$exe' in package '$pkg' (looked for $bin; --help lists" \
    "them)" >&2
  exit 2
fi
exec "$bin" "$@"
