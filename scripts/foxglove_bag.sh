#!/usr/bin/env bash
# A Foxglove-ready copy of a recorded bag: scripts/foxglove_bag.sh BAG [OPTIONS]
# (--help lists them: dps_tools/live_args.py). Writes DIR (default <BAG>_foxglove): every
# message of BAG unchanged plus the 3D scene (/scene/transforms, /scene/entities: hull, desired pose, path,
# footprint, thruster arrows), all CDR, still a rosbag2 bag (docs/live.md). Open it in
# Foxglove with docs/foxglove/dps.json. Bad input: one line on stderr, exit 2.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck disable=SC1091
. "$here/lib/help.sh"
dps_help_if_asked scripts/foxglove_bag.sh ros2_ws/src/dps_tools/dps_tools/live_args.py foxglove_bag_parser -- "$@"
DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
exec "$DPS_REPO/ros2_ws/install/dps_tools/lib/dps_tools/foxglove_bag" "$@"
