#!/usr/bin/env bash
# Shared environment of every script of the suite. Source it: `. scripts/env.sh`.
# Activates .venv, sources ros2_ws/install/setup.bash, keeps DDS on loopback and picks a
# ROS_DOMAIN_ID (export your own before sourcing to override it).
# Usage: . scripts/env.sh   (run as a program it only prints this text)
if [ "${BASH_SOURCE[0]}" = "$0" ]; then
  awk 'NR > 1 && NR <= 5 && /^#/ {sub(/^# ?/, ""); print}' "$0"
  case "${1:-}" in -h | --help) exit 0;; esac
  echo "env.sh: source it (. scripts/env.sh): run as a program it changes nothing" >&2
  exit 2
fi
_dps_repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ ! -f "$_dps_repo/ros2_ws/install/setup.bash" ] || [ ! -x "$_dps_repo/.venv/bin/python" ]; then
  echo "env.sh: the workspace is not built; run scripts/setup.sh first" >&2
  return 1 2>/dev/null || exit 1
fi
# shellcheck disable=SC1091
. "$_dps_repo/.venv/bin/activate"
_dps_nounset=0; case $- in *u*) _dps_nounset=1; set +u;; esac
# shellcheck disable=SC1091
. "$_dps_repo/ros2_ws/install/setup.bash"
[ "$_dps_nounset" = 1 ] && set -u
# The ros-jazzy wheels install std_msgs, rcl_interfaces, ... into the venv prefix (its
# share/ament_index): expose it as the underlay of the workspace, so ament_index_python and
# a real Jazzy ros2cli (`ros2 interface show dps_msgs/msg/VesselState`) resolve every
# package, and CMake finds the interfaces when a user builds a package against the suite.
_dps_add_prefix() {  # _dps_add_prefix VAR DIR: append DIR to the path list VAR once
  case ":${!1:-}:" in *":$2:"*) ;; *) export "$1=${!1:+${!1}:}$2";; esac
}
_dps_add_prefix AMENT_PREFIX_PATH "$_dps_repo/.venv"
_dps_add_prefix CMAKE_PREFIX_PATH "$_dps_repo/.venv"
unset -f _dps_add_prefix
export DPS_REPO="$_dps_repo"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# No DDS traffic may leave this machine's loopback interface.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_STATIC_PEERS=""
unset ROS_LOCALHOST_ONLY
# Our own domain, so concurrent runs cannot see each other: claim a free one in 1..100 by
# holding an flock on /tmp/dps-ros-domains/<id>.lock (DPS_DOMAIN_LOCK_DIR overrides the
# directory) for this shell's lifetime (the files dps_common.domain uses for the tests),
# skipping a domain a live process was started on (a node left running by a killed run
# would answer ours). An exported ROS_DOMAIN_ID is used as is.
if [ -z "${ROS_DOMAIN_ID:-}" ]; then
  _dps_locks="${DPS_DOMAIN_LOCK_DIR:-/tmp/dps-ros-domains}"
  mkdir -p "$_dps_locks"
  for _dps_d in $(shuf -i 1-100); do
    exec {_dps_fd}>>"$_dps_locks/$_dps_d.lock"
    if flock -n "$_dps_fd" \
        && ! grep -qsxz "ROS_DOMAIN_ID=$_dps_d" /proc/[0-9]*/environ; then
      export ROS_DOMAIN_ID=$_dps_d; break
    fi
    exec {_dps_fd}>&-
  done
  if [ -z "${ROS_DOMAIN_ID:-}" ]; then
    echo "env.sh: no free ROS_DOMAIN_ID in 1..100 (see $_dps_locks)" >&2
    return 1 2>/dev/null || exit 1
  fi
  unset _dps_d _dps_fd _dps_locks
fi
export PYTHONUNBUFFERED=1
# The compiled kernels' cache (dps_common.jit keys a subdirectory by their sources); setup.sh
# fills it, so neither a node nor a test compiles.
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$_dps_repo/.numba_cache}"
unset _dps_repo _dps_nounset
