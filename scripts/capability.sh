#!/usr/bin/env bash
# Thruster capability of a layout: the attainable force set against the paper's tau box and
# the worst single failure for case 3 (dps_studies.capability; linear programs, no ROS).
#   scripts/capability.sh [--thrusters FILE] [--out FILE.md] [--simulate]
#                         [--controller rafc] [--seed 0]
# Default output: stdout. docs/thrusters_capability.md is made with
#   scripts/capability.sh --out docs/thrusters_capability.md
# --simulate adds one in-memory case-3 run per failed thruster (slow: 3600 s each).
#   scripts/capability.sh --level1 [--out DIR] [--thrusters FILE] [--direction-step 10]
#                         [--no-wave-drift]
# DP capability Level 1 in the manner of DNV-ST-0111 (dps_studies.dnv_capability): writes
# DIR/level1.json and DIR/level1.png (default DIR: runs/capability_level1); loads: wind,
# current and mean wave drift (--no-wave-drift: without the drift). docs/capability/
# is made with  scripts/capability.sh --level1 --out docs/capability
#   scripts/capability.sh --level3 [--out DIR] [--controller rafc] [--step-deg 10]
#                         [--duration S] [--workers N] [--thrusters FILE] [--wave-drift]
#                         [--slow-drift] [--realisations N] [--observer]
# DP capability Level 3 (time domain, dps_studies.dnv_level3, Dask LocalCluster): writes
# DIR/level3.json, level3.md, level3.png and level1_level3.png (default DIR:
# runs/capability_level3); finished directions are kept in DIR/level3_directions/, so an
# interrupted run resumes with the same command. docs/capability/level3.* were made with
#   scripts/capability.sh --level3 --step-deg 10 --out runs/l3_10   (then copied)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
case "${1:-}" in -h|--help) awk 'NR > 1 && /^#/ {sub(/^# ?/, ""); print; next} NR > 1 {exit}' "$0"; exit 0;; esac
DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
args=("$@")
level1=0
level3=0
has_out=0
for a in "$@"; do
  [ "$a" = "--level1" ] && level1=1
  [ "$a" = "--level3" ] && level3=1
  case "$a" in --out | --out=*) has_out=1 ;; esac
done
if [ "$level3" = 1 ] && [ "$has_out" = 0 ]; then
  args+=(--out "$DPS_REPO/runs/capability_level3")
elif [ "$level1" = 1 ] && [ "$has_out" = 0 ]; then
  args+=(--out "$DPS_REPO/runs/capability_level1")
fi
exec python -m dps_studies.capability "${args[@]}"
