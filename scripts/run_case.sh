#!/usr/bin/env bash
# The main job: run one case study through ROS 2 and record, score and plot it.
#
#   scripts/run_case.sh [--case 1|2] [--controller rafc|afc|fuzzy|mcf|pid] [--seed N]
#                       [--out DIR] [--realtime [FACTOR]] [--duration S] [--params FILE]
#
# Starts recorder, controller, waypoint and plant nodes as separate processes (no ros2
# launch), lockstep by default, shows progress, ends when the path is done, then scores and
# plots into runs/<name>/ (bag/, metrics.json, metrics.md, *.png, logs/). With no arguments:
# case 1 with RAFC, printed beside the paper's RAFC column. Ctrl-C stops every process and
# leaves a complete, scoreable bag. A failed node stops all others; the script exits non-zero
# with that node's error. --params gives a ROS parameter YAML file to every node
# (sections plant_node, waypoint_node, rafc_node, ..., or /** for all).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"

usage() { sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; }
die() { echo "run_case.sh: $*" >&2; exit 2; }

case_no=1; controller=rafc; seed=0; out=""; mode=lockstep; rate=1.0; duration=""; params=""
while [ $# -gt 0 ]; do
  case "$1" in
    --case) [ $# -ge 2 ] || die "--case needs 1 or 2"; case_no="$2"; shift 2;;
    --controller) [ $# -ge 2 ] || die "--controller needs a name"; controller="$2"; shift 2;;
    --seed) [ $# -ge 2 ] || die "--seed needs a number"; seed="$2"; shift 2;;
    --out) [ $# -ge 2 ] || die "--out needs a directory"; out="$2"; shift 2;;
    --duration) [ $# -ge 2 ] || die "--duration needs seconds"; duration="$2"; shift 2;;
    --params) [ $# -ge 2 ] || die "--params needs a YAML file"; params="$2"; shift 2;;
    --realtime)
      mode=realtime; shift
      if [ $# -gt 0 ] && [[ "$1" =~ ^[0-9]+([.][0-9]+)?$ ]]; then rate="$1"; shift; fi;;
    -h|--help) usage; exit 0;;
    *) die "unknown argument '$1' (see --help)";;
  esac
done
case "$case_no" in 1|2) ;; *) die "--case '$case_no': must be 1 or 2";; esac
case "$controller" in rafc|afc|fuzzy|mcf|pid) ;; *) die "--controller '$controller': must be one of rafc, afc, fuzzy, mcf, pid";; esac
[[ "$seed" =~ ^[0-9]+$ ]] || die "--seed '$seed': must be a non-negative integer"
if [ -n "$duration" ]; then
  [[ "$duration" =~ ^[0-9]*[.]?[0-9]+$ ]] && [[ ! "$duration" =~ ^[0.]+$ ]] \
    || die "--duration '$duration': must be a positive number of seconds"
fi
if [ -n "$params" ]; then
  [ -f "$params" ] || die "--params '$params': no such file"
  params="$(cd "$(dirname "$params")" && pwd)/$(basename "$params")"
fi
[[ "$rate" =~ ^[0-9]*[.]?[0-9]+$ ]] && [[ ! "$rate" =~ ^[0.]+$ ]] || die "--realtime '$rate': must be a positive number"

DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"

name="case${case_no}_${controller}_seed${seed}"
[ -n "$out" ] || out="$DPS_REPO/runs/${name}_$(date +%Y%m%d-%H%M%S)"
if [ -e "$out" ] && [ -n "$(ls -A "$out" 2>/dev/null)" ]; then
  die "--out '$out' exists and is not empty; choose another directory"
fi
mkdir -p "$out/logs"
out="$(cd "$out" && pwd)"
if [ -z "$duration" ]; then
  duration=$(python -c "from dps_control.paths import case_duration; print(case_duration('case$case_no'))")
fi
uncertainty=0.0; [ "$case_no" = 2 ] && uncertainty=0.2

echo "run_case: case $case_no, controller $controller, seed $seed, $mode$([ "$mode" = realtime ] && echo " x$rate"), ${duration} s simulated"
echo "run_case: output $out (ROS_DOMAIN_ID=$ROS_DOMAIN_ID)"

pids=(); names=()
start() {  # start NAME PKG EXE ARGS...: background process, log to logs/NAME.log
  local nm="$1" pkg="$2" exe="$3"; shift 3
  "$DPS_REPO/ros2_ws/install/$pkg/lib/$pkg/$exe" "$@" >"$out/logs/$nm.log" 2>&1 &
  pids+=($!); names+=("$nm")
}
stop_all() {  # SIGINT every live child, then SIGKILL after a grace period
  local p
  for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  for _ in $(seq 1 100); do
    local alive=0
    for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [ "$alive" = 0 ] && return 0
    sleep 0.1 || true  # a Ctrl-C kills the sleep; set -e must not end the script
  done
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
}
last_error() {  # last meaningful line of a node log
  grep -vE '^\s*$|rosout' "$out/logs/$1.log" | grep -E 'ERROR|Error|error|FAILED|Traceback|_node:' | tail -n 1 \
    || tail -n 1 "$out/logs/$1.log"
}
score() {
  "$DPS_REPO/ros2_ws/install/dps_tools/lib/dps_tools/score" "$out/bag" --out "$out" \
    --case "$case_no" --controller "$controller" --seed "$seed" --wall-time "$1" "${@:2}"
}
interrupted=0
on_signal() { interrupted=1; }
trap on_signal INT TERM
# From here on every failure is checked by hand: a Ctrl-C kills whatever foreground command
# runs (sleep, grep) and `set -e` would end the script before it has stopped the nodes.
set +e

# Nodes skip the generated message classes' per-field debug checks (python -O): the values
# they set are numbers they computed; this makes the lockstep loop markedly faster.
export PYTHONOPTIMIZE=1
ros=(--ros-args --log-level info)
[ -n "$params" ] && ros+=(--params-file "$params")
start recorder dps_tools recorder_node "${ros[@]}" -p output:="$out/bag" \
  -p "custom_data:=[case=$case_no, controller=$controller, seed=$seed, mode=$mode]"
for _ in $(seq 1 300); do
  grep -q "recorder ready" "$out/logs/recorder.log" 2>/dev/null && break
  kill -0 "${pids[0]}" 2>/dev/null || { echo "run_case: recorder failed: $(last_error recorder)" >&2; exit 1; }
  sleep 0.1 || true  # a Ctrl-C kills the sleep; set -e must not end the script
done
start controller dps_control "${controller}_node" "${ros[@]}" -p controller:="$controller"
start waypoint dps_control waypoint_node "${ros[@]}" -p path:="case$case_no"
start plant dps_sim plant_node "${ros[@]}" -p mode:="$mode" -p rate:="$rate" -p seed:="$seed" \
  -p duration_s:="$duration" -p uncertainty:="$uncertainty" -p wait_for_subscribers:=3 \
  -p progress_interval_s:="$(python -c "print(max(1.0, round(float('$duration') / 20, 1)))")"
t0=$(date +%s.%N)

# Follow the plant's progress lines; stop when the plant ends or any node fails.
plant_pid=${pids[3]}
shown=0; failed=""
while :; do
  if [ "$interrupted" = 1 ]; then break; fi
  n=$(grep -c "progress:" "$out/logs/plant.log" 2>/dev/null || true)
  if [ "${n:-0}" -gt "$shown" ]; then
    grep "progress:" "$out/logs/plant.log" | sed -n "$((shown + 1)),${n}p" | sed 's/.*progress: /run_case: /'
    shown=$n
  fi
  if ! kill -0 "$plant_pid" 2>/dev/null; then break; fi
  for i in 0 1 2; do
    if ! kill -0 "${pids[$i]}" 2>/dev/null; then
      [ "$interrupted" = 1 ] && break 2   # it ended on the same Ctrl-C
      failed="${names[$i]}"; break 2
    fi
  done
  sleep 0.2 || true  # a Ctrl-C kills the sleep; set -e must not end the script
done

if [ "$interrupted" = 1 ]; then
  echo "run_case: interrupted; stopping every node and closing the bag" >&2
  # A Ctrl-C in the terminal reaches the nodes too: let them end on their own first, then
  # signal whatever still runs (a `kill -INT` aimed at this script alone).
  for _ in $(seq 1 50); do
    alive=0
    for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [ "$alive" = 0 ] && break
    sleep 0.1 || true  # a Ctrl-C kills the sleep; set -e must not end the script
  done
  stop_all; wait 2>/dev/null || true
  wall=$(python -c "import time; print(round(time.time() - $t0, 3))")
  score "$wall" --partial || true
  echo "run_case: partial run kept in $out" >&2
  exit 130
fi
if [ -n "$failed" ]; then
  wait "${pids[$i]}" 2>/dev/null || true
  msg=$(last_error "$failed")
  stop_all; wait 2>/dev/null || true
  echo "run_case: node '$failed' failed: $msg (log: $out/logs/$failed.log)" >&2
  exit 1
fi
wait "$plant_pid"; plant_rc=$?
wall=$(python -c "import time; print(round(time.time() - $t0, 3))")
stop_all; wait 2>/dev/null || true
if [ "$plant_rc" != 0 ]; then
  echo "run_case: node 'plant' failed: $(last_error plant) (log: $out/logs/plant.log)" >&2
  exit 1
fi
echo "run_case: simulation done in ${wall} s wall; scoring"
score "$wall"
echo "run_case: results in $out"
