#!/usr/bin/env bash
# Regenerate docs/results.md: every measured table and figure the README quotes.
#
#   scripts/results.sh [--seeds N] [--out FILE] [--controllers "rafc afc fuzzy mcf pid"]
#                      [--cases "1 2"] [--duration S] [--jobs J]
#
# Runs every controller on identical seas (seeds 0 .. N-1, default 10) in the in-memory
# closed loop for case 1 and case 2, each with the reference model and with the paper's raw
# waypoint steps, then writes FILE (default docs/results.md) with the date, machine, command
# and git commit, and the per-job tables and figures in the directory FILE without .md
# (docs/results/). --duration S simulates only S seconds per run (for quick checks); --jobs J
# runs J simulations at a time (default 1; the machine is shared). Finished simulations of a
# unchanged sources are kept in runs/results_cache/, so an interrupted run resumes. The full
# paths with --seeds 5 --jobs 2 took 11-15 min on the 2-core AMD EPYC VM (2026-12-18) and
# 77 min on the loaded Intel VM (2026-12-16).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
die() { echo "results.sh: $*" >&2; exit 2; }
seeds=10; out=""; controllers="rafc afc fuzzy mcf pid"; cases="1 2"; duration=""; jobs=1
cmd="scripts/results.sh"
for a in "$@"; do          # recorded as a user reruns it: an argument with spaces quoted
  if [[ "$a" =~ ^[A-Za-z0-9_./:=+,@%-]+$ ]]; then cmd="$cmd $a"; else cmd="$cmd '$a'"; fi
done
while [ $# -gt 0 ]; do
  case "$1" in
    --seeds) [ $# -ge 2 ] || die "--seeds needs a number"; seeds="$2"; shift 2;;
    --out) [ $# -ge 2 ] || die "--out needs a file"; out="$2"; shift 2;;
    --controllers) [ $# -ge 2 ] || die "--controllers needs names"; controllers="$2"; shift 2;;
    --cases) [ $# -ge 2 ] || die "--cases needs 1 and/or 2"; cases="$2"; shift 2;;
    --duration) [ $# -ge 2 ] || die "--duration needs seconds"; duration="$2"; shift 2;;
    --jobs) [ $# -ge 2 ] || die "--jobs needs a number"; jobs="$2"; shift 2;;
    -h|--help) awk 'NR > 1 && /^#/ {sub(/^# ?/, ""); print; next} NR > 1 {exit}' "$0"; exit 0;;
    *) die "unknown argument '$1' (see --help)";;
  esac
done
[[ "$seeds" =~ ^[0-9]+$ ]] && [ "$seeds" -ge 2 ] || die "--seeds '$seeds': must be an integer >= 2"
[[ "$jobs" =~ ^[1-9][0-9]*$ ]] || die "--jobs '$jobs': must be a positive integer"
span=()
[ -n "$duration" ] && span=(--duration "$duration")   # checked and converted by results
DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
[ -n "$out" ] || out="$DPS_REPO/docs/results.md"
# shellcheck disable=SC2086
exec python -m dps_studies.results --out "$out" --seeds "$seeds" --controllers $controllers \
  --cases $cases --jobs "$jobs" --command "$cmd" --cache "$DPS_REPO/runs/results_cache" \
  "${span[@]}"
