#!/usr/bin/env bash
# Describe a bag: scripts/baginfo.sh BAG [--verify] (like `ros2 bag info`)
# (--help: dps_bag/cli_args.py). Bad input: one line on stderr, exit 2.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck disable=SC1091
. "$here/lib/help.sh"
dps_help_if_asked scripts/baginfo.sh ros2_ws/src/dps_bag/dps_bag/cli_args.py baginfo_parser -- "$@"
DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
exec "$DPS_REPO/ros2_ws/install/dps_bag/lib/dps_bag/baginfo" "$@"
