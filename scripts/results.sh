#!/usr/bin/env bash
# Regenerate docs/results.md: every measured table and figure the README quotes.
#   scripts/results.sh [OPTIONS]   (--help lists them: dps_studies/results_args.py)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck disable=SC1091
. "$here/lib/help.sh"
dps_help_if_asked scripts/results.sh ros2_ws/src/dps_studies/dps_studies/results_args.py -- "$@"
DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
exec python -m dps_studies.results "$@"
