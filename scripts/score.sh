#!/usr/bin/env bash
# Score a recorded run: scripts/score.sh BAG [OPTIONS]   (--help lists them:
# dps_eval/score_args.py). Bad input: one line on stderr, exit 2.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck disable=SC1091
. "$here/lib/help.sh"
dps_help_if_asked scripts/score.sh ros2_ws/src/dps_eval/dps_eval/score_args.py -- "$@"
DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
exec "$DPS_REPO/ros2_ws/install/dps_eval/lib/dps_eval/score" "$@"
