#!/usr/bin/env bash
# The main job: run one case study through ROS 2 and record, score and plot it.
#   scripts/run_case.sh [OPTIONS]   (--help lists them: dps_tools/run_case_args.py)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck disable=SC1091
. "$here/lib/help.sh"
dps_help_if_asked scripts/run_case.sh ros2_ws/src/dps_tools/dps_tools/run_case_args.py -- "$@"
DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
# Nodes skip the generated message classes' per-field debug checks (python -O): the values
# they set are numbers they computed; this makes the lockstep loop markedly faster.
export PYTHONOPTIMIZE=1
exec python -m dps_tools.run_case "$@"
