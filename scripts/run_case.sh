#!/usr/bin/env bash
# The main job: run one case study through ROS 2 and record, score and plot it.
#
#   scripts/run_case.sh [--case 1|2|3|4] [--controller rafc|afc|fuzzy|mcf|pid|external]
#                       [--seed N] [--out DIR] [--realtime [FACTOR]] [--duration S]
#                       [--params FILE] [--raw-steps] [--composed] [--uncertainty U]
#                       [--observer] [--thrusters [FILE]] [--faults SPECS] [--fail-at S]
#                       [--lean] [--redundant]
#
# Starts recorder, controller, waypoint and plant nodes as separate processes (no ros2
# launch), lockstep by default, waits for them in the ROS graph, shows progress, ends when
# the path is done, then scores and plots into runs/<name>/ (bag/, metrics.json,
# metrics.md, *.png, logs/). With no arguments: case 1 with RAFC, printed beside the
# paper's RAFC column. Ctrl-C stops every process and leaves a complete, scored bag. A node
# that dies is named with its exit status and the simulated time ("controller exited
# (signal 9) at t = 412.3 s"); the others are stopped and the partial run is scored.
# --params gives a ROS parameter YAML file to every node (sections plant_node,
# waypoint_node, rafc_node, ..., or /** for settings every node shares, such as dt).
# --raw-steps: the paper's mode (raw waypoint steps, no reference filter). --composed: the
# same nodes in one process and one executor (ROS 2 composition; same results, faster).
# --uncertainty U: the plant's model uncertainty (default: the case's, 0 or 0.2).
# --observer: sensor_node and observer_node in the loop, the controller on state_estimate.
# --case 3: station keeping on thrusters (thrust_allocator), the worst thruster failing at
# --fail-at S (default 1800 s). --thrusters [FILE]: thrusters on case 1 or 2 too (FILE:
# another layout). --faults 'SPEC; SPEC': the run's faults ('time_s=600 thruster=4
# mode=zero', 'time_s=900 until_s=960 sensor=gnss mode=dropout'; '' = none), instead of
# case 3's failure. --lean: without the mirrors odom and tau_wrench (neither published nor
# recorded; same trajectories and metrics, two messages fewer per step).
# --redundant: two controllers (controller_a, controller_b) and the command_selector, a hot
# standby with bumpless changeover; --case 4: case 3's station keeping with the pair, the
# online controller crashing at --fail-at S (default 1800 s); controller faults
# ('time_s=900 controller=a mode=crash|nonfinite|limits|unhealthy') need the pair.
# --controller external: every node but the controller; your own node (started by you in
# the domain the run prints; examples/user_pd_controller.py is one) answers each state with
# tau; the plant starts once it is there and the recorder takes its tau; scored as 'external'.
# The supervisor is dps_tools/run_case.py.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
case "${1:-}" in -h|--help) awk 'NR > 1 && /^#/ {sub(/^# ?/, ""); print; next} NR > 1 {exit}' "$0"; exit 0;; esac
DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
# Nodes skip the generated message classes' per-field debug checks (python -O): the values
# they set are numbers they computed; this makes the lockstep loop markedly faster.
export PYTHONOPTIMIZE=1
exec python -m dps_tools.run_case "$@"
