#!/usr/bin/env bash
# Every controller on identical seas (same seeds), ours beside the paper's Tables 4 and 6.
#   scripts/compare.sh [OPTIONS]   (--help lists them: dps_tools/compare_args.py)
# The runs, their resume and the tables: dps_tools/compare_runs.py.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck disable=SC1091
. "$here/lib/help.sh"
dps_help_if_asked scripts/compare.sh ros2_ws/src/dps_tools/dps_tools/compare_args.py -- "$@"
DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
exec python -m dps_tools.compare_runs "$@"
