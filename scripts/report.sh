#!/usr/bin/env bash
# The report card of one controller: the suite's fixed benchmark against baselines, one page.
#   scripts/report.sh --controller NAME [--baselines "rafc pid"] [--seeds N] [--quick] --out DIR
#   (--help lists the options: dps_studies/report_args.py; manual: docs/report.md)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck disable=SC1091
. "$here/lib/help.sh"
dps_help_if_asked scripts/report.sh ros2_ws/src/dps_studies/dps_studies/report_args.py -- "$@"
DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
exec python -m dps_studies.report "$@"
