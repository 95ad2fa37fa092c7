#!/usr/bin/env bash
# Thruster capability of a layout (report), DP capability Levels 1 and 3 (DNV-ST-0111).
#   scripts/capability.sh [OPTIONS]   (--help lists them: dps_studies/capability_args.py)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck disable=SC1091
. "$here/lib/help.sh"
dps_help_if_asked scripts/capability.sh ros2_ws/src/dps_studies/dps_studies/capability_args.py \
  -- "$@"
DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
exec python -m dps_studies.capability "$@"
