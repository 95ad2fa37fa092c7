#!/usr/bin/env bash
# Republish a recorded bag: scripts/replay.sh BAG [OPTIONS]   (--help lists them:
# dps_tools/replay_args.py). Bad input: one line on stderr, exit 2.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck disable=SC1091
. "$here/lib/help.sh"
dps_help_if_asked scripts/replay.sh ros2_ws/src/dps_tools/dps_tools/replay_args.py -- "$@"
# shellcheck disable=SC1091
. "$here/env.sh"
exe="$DPS_REPO/ros2_ws/install/dps_tools/lib/dps_tools/replay"
if [ -x "$exe" ]; then
  exec "$exe" "$@"
fi
exec python -m dps_tools.replay "$@"
