#!/usr/bin/env bash
# Rebuild a bag's metadata.yaml from its complete .mcap files: scripts/reindex.sh BAG
# (--help: dps_bag/cli_args.py). Bad input: one line on stderr, exit 2.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck disable=SC1091
. "$here/lib/help.sh"
dps_help_if_asked scripts/reindex.sh ros2_ws/src/dps_bag/dps_bag/cli_args.py reindex_parser -- "$@"
DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
exec "$DPS_REPO/ros2_ws/install/dps_bag/lib/dps_bag/reindex" "$@"
