#!/usr/bin/env bash
# Every controller on identical seas (same seeds), ours beside the paper's Tables 4 and 6.
#
#   scripts/compare.sh [--case 1|2|3] [--seeds N] [--out DIR] [--core] [--duration S]
#                      [--controllers "rafc afc fuzzy mcf pid"] [--raw-steps] [--composed]
#                      [--observer on|both] [--lean]
#
# Default: one recorded ROS run per controller and seed (scripts/run_case.sh, lockstep) in
# DIR/runs/, then DIR/table.md, DIR/table.json (mean, spread and paired statistics over
# seeds), DIR/overlay.png, gains.png, paired.png. --core uses the in-memory closed loop
# instead (same numbers for the same seeds, much faster, nothing recorded). --raw-steps: the
# paper's mode, raw waypoint steps as the reference (waypoint_node raw_steps:=true).
# --composed: each ROS run's nodes in one process (run_case.sh --composed; same numbers).
# --lean: the runs without the mirrors odom and tau_wrench (run_case.sh --lean; same numbers).
# --case 3: single-failure station keeping with thrusters (RAFC, AFC, PID, ... compared on
# the failure and thruster metrics with paired statistics over the seeds).
# --observer on: the controllers on sensors and observer (run_case.sh --observer); both:
# also on the true state, with the paired comparison in table.md / table.json "observer".
# DIR defaults to runs/compare_case<N>_<time>. The same command again with the same DIR
# resumes: runs it finished are kept, an unfinished one is moved aside and run again.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
die() { echo "compare.sh: $*" >&2; exit 2; }
case_no=1; seeds=1; out=""; core=0; duration=""; controllers="rafc afc fuzzy mcf pid"; raw=()
composed=()
lean=()
observer=off
while [ $# -gt 0 ]; do
  case "$1" in
    --case) [ $# -ge 2 ] || die "--case needs 1, 2 or 3"; case_no="$2"; shift 2;;
    --seeds) [ $# -ge 2 ] || die "--seeds needs a number"; seeds="$2"; shift 2;;
    --out) [ $# -ge 2 ] || die "--out needs a directory"; out="$2"; shift 2;;
    --duration) [ $# -ge 2 ] || die "--duration needs seconds"; duration="$2"; shift 2;;
    --controllers) [ $# -ge 2 ] || die "--controllers needs names"; controllers="$2"; shift 2;;
    --core) core=1; shift;;
    --raw-steps) raw=(--raw-steps); shift;;
    --composed) composed=(--composed); shift;;
    --lean) lean=(--lean); shift;;
    --observer) [ $# -ge 2 ] || die "--observer needs on, off or both"; observer="$2"; shift 2;;
    -h|--help) awk 'NR > 1 && /^#/ {sub(/^# ?/, ""); print; next} NR > 1 {exit}' "$0"; exit 0;;
    *) die "unknown argument '$1' (see --help)";;
  esac
done
case "$case_no" in 1|2|3) ;; *) die "--case '$case_no': must be 1, 2 or 3";; esac
case "$observer" in off|on|both) ;; *) die "--observer '$observer': must be on, off or both";; esac
[[ "$seeds" =~ ^[1-9][0-9]*$ ]] || die "--seeds '$seeds': must be a positive integer"
[ -n "${controllers// /}" ] || die "--controllers '': give at least one controller"
DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
# the controller names and the duration, before any run starts (one line, exit 2)
span=()
[ -n "$duration" ] && span=(--duration "$duration")
# shellcheck disable=SC2086
python -m dps_studies.compare --check --case "$case_no" --controllers $controllers "${span[@]}" \
  || exit 2
[ -n "$out" ] || out="$DPS_REPO/runs/compare_case${case_no}_$(date +%Y%m%d-%H%M%S)"
mkdir -p "$out"
if [ "$core" = 1 ]; then
  # shellcheck disable=SC2086
  exec python -m dps_studies.compare --core --case "$case_no" --seeds "$seeds" \
    --controllers $controllers --out "$out" "${span[@]}" "${raw[@]}" --observer "$observer"
fi
dirs=()
done_mark=compare.done       # in a run directory: the options of the run it finished
interrupted=0
interrupted_exit() {
  echo "compare.sh: interrupted; the runs finished before are kept in $out/runs (the same" \
    "command resumes)" >&2
  exit 130
}
trap 'interrupted=1' INT TERM
for ((s = 0; s < seeds; s++)); do
  for c in $controllers; do
   kinds=(true); [ "$observer" = on ] && kinds=(observer)
   [ "$observer" = both ] && kinds=(true observer)
   for kind in "${kinds[@]}"; do
    if [ "$interrupted" = 1 ]; then interrupted_exit; fi
    d="$out/runs/${c}_seed$s"
    extra=()
    [ -n "$duration" ] && extra=(--duration "$duration")
    if [ "$kind" = observer ]; then d="$out/runs/${c}_observer_seed$s"; extra+=(--observer); fi
    run=(--case "$case_no" --controller "$c" --seed "$s" "${extra[@]}" "${raw[@]}"
         "${composed[@]}" "${lean[@]}")
    dirs+=("$d")
    # a run this command finished before (same options) is kept; anything else there is
    # moved aside, never deleted
    if [ -f "$d/$done_mark" ] && [ "$(cat "$d/$done_mark")" = "${run[*]}" ]; then
      echo "compare.sh: case $case_no, $c, seed $s: finished before, kept ($d)"
      continue
    fi
    if [ -e "$d" ]; then
      aside="$d.unfinished-$(date +%Y%m%d-%H%M%S)"
      mv "$d" "$aside"
      echo "compare.sh: $d held an unfinished or other run: moved to $aside"
    fi
    echo "compare.sh: case $case_no, $c, seed $s${extra:+ ${extra[*]}}"
    # the filter ignores Ctrl-C, so run_case can still print its partial score through it
    set +e
    "$here/run_case.sh" --out "$d" "${run[@]}" \
      | (trap '' INT; exec grep -vE '^run_case: t = |^\|')
    rc=${PIPESTATUS[0]}
    set -e
    if [ "$rc" = 130 ] || [ "$interrupted" = 1 ]; then interrupted_exit; fi
    if [ "$rc" != 0 ]; then
      echo "compare.sh: run $c seed $s failed; the runs finished before it are kept in" \
        "$out/runs (the same command resumes)" >&2
      exit 1
    fi
    printf '%s\n' "${run[*]}" > "$d/$done_mark"
   done
  done
done
python -m dps_studies.compare --case "$case_no" --seeds "$seeds" --runs "${dirs[@]}" --out "$out" \
  "${raw[@]}"
echo "compare.sh: results in $out"
