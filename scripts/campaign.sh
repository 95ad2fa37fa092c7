#!/usr/bin/env bash
# Monte Carlo campaign of the in-memory core (a campaign YAML file), as Dask tasks.
#   scripts/campaign.sh FILE [OPTIONS]   (--help lists them: dps_studies/campaign_args.py)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck disable=SC1091
. "$here/lib/help.sh"
[ $# -gt 0 ] || set -- --help
dps_help_if_asked scripts/campaign.sh ros2_ws/src/dps_studies/dps_studies/campaign_args.py \
  -- "$@"
DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
exec python -m dps_studies.campaign_cli "$@"
