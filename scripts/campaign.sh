#!/usr/bin/env bash
# Monte Carlo campaign of the in-memory core: controllers x seeds x sea states x model
# uncertainties x fault sets (a campaign YAML file), as Dask tasks.
#
#   scripts/campaign.sh FILE [--out DIR] [--workers N] [--scheduler ADDRESS] [--serial]
#                       [--no-analysis]
#
# Default: a Dask LocalCluster of N (2) worker processes on this machine, started and
# stopped here (scheduler and workers on 127.0.0.1, no dashboard); --scheduler ADDRESS uses
# an existing cluster (its workers need this checkout, built: the code versions must
# match); --serial runs the tasks in this process. Each finished task is written at once to
# DIR/rows/<task>.parquet (one row per run), so a killed campaign resumes where it stopped
# and a re-run computes nothing new. Then the analysis: DIR/results.parquet, summary.md,
# distributions.png, paired.json/png, worst.json with the run_case.sh command reproducing
# each worst case. DIR defaults to runs/campaign_<name>. File format: see
# campaigns/example.yaml and the module docstring of dps_studies/campaign.py.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
case "${1:-}" in -h|--help|"") awk 'NR > 1 && /^#/ {sub(/^# ?/, ""); print; next} NR > 1 {exit}' "$0"; exit 0;; esac
DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
args=("$@")
has_out=0
file=""
prev=""
for a in "$@"; do
  case "$a" in
    --out | --out=*) has_out=1 ;;
    -*) ;;
    *) case "$prev" in --out | --workers | --scheduler) ;; *) [ -n "$file" ] || file="$a" ;; esac ;;
  esac
  prev="$a"
done
if [ "$has_out" = 0 ] && [ -n "$file" ]; then
  name="$(basename "$file")"; name="${name%.*}"
  args+=(--out "$DPS_REPO/runs/campaign_$name")
fi
exec python -m dps_studies.campaign_cli "${args[@]}"
