#!/usr/bin/env bash
# Republish a recorded bag: scripts/replay.sh BAG [--rate R] [--clock] [--topics T ...] [--loop]
#                                               [--start-offset S] [--wait-subscribers N]
#                                               [--live [--port N]]
# (see dps_tools/replay.py). Runs on the domain of scripts/env.sh (export ROS_DOMAIN_ID first
# to choose it), loopback only. Bad input: one line on stderr, exit 2.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck disable=SC1091
. "$here/env.sh"
exe="$DPS_REPO/ros2_ws/install/dps_tools/lib/dps_tools/replay"
if [ -x "$exe" ]; then
  exec "$exe" "$@"
fi
exec python -m dps_tools.replay "$@"
