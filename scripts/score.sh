#!/usr/bin/env bash
# Score a recorded run: scripts/score.sh BAG [--out DIR] [--case 1|2|3] [--controller NAME]
#   [--seed N] [--thrusters FILE] [--no-plots] [--wall-time S] [--partial]. Writes metrics.json,
#   metrics.md and the figures (default DIR: the bag's parent) and prints the table; --help
#   lists every option. A bad bag gives one line and exit code 2.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
exec "$DPS_REPO/ros2_ws/install/dps_eval/lib/dps_eval/score" "$@"
