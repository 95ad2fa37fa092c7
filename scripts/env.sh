# Shared environment of every script of the suite. Source it: `. scripts/env.sh`.
# Activates .venv, sources ros2_ws/install/setup.bash, keeps DDS on loopback and picks a
# ROS_DOMAIN_ID (export your own before sourcing to override it).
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
export DPS_REPO="$_dps_repo"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# No DDS traffic may leave this machine's loopback interface.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_STATIC_PEERS=""
unset ROS_LOCALHOST_ONLY
# Our own domain, so concurrent runs cannot see each other (0..101 are safe with Fast DDS).
if [ -z "${ROS_DOMAIN_ID:-}" ]; then
  export ROS_DOMAIN_ID=$(( 10 + ($$ % 90) ))
fi
export PYTHONUNBUFFERED=1
unset _dps_repo _dps_nounset
