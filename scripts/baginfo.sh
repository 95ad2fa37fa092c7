#!/usr/bin/env bash
# Describe a bag: scripts/baginfo.sh BAG [--verify] (like `ros2 bag info`). --verify reads
# every message of every file in file order and checks the counts against metadata.yaml and
# the MCAP statistics, that each file is in log-time order and that splits do not overlap.
# Bad input: one line on stderr, exit 2; a failed --verify exits 1.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
exec "$DPS_REPO/ros2_ws/install/dps_bag/lib/dps_bag/baginfo" "$@"
