"""The command line of run_case (scripts/run_case.sh): its argparse parser, stdlib only.

``build_parser(prog)`` is what run_case parses with and what ``scripts/run_case.sh --help``
prints (scripts/lib/help.sh, no virtual environment needed); the controller names come from
the laws registry (dps_control.laws, plain data).
"""
import argparse

from dps_common.cli import OneLineParser
from dps_control.laws import LAWS

from dps_tools.live_args import add_run_arguments

EXTERNAL = "external"     # --controller: the user's own node, started by the user

DESCRIPTION = "The main job: run one case study through ROS 2 and record, score and plot it."
EPILOG = """\
Starts recorder, controller, waypoint and plant nodes as separate processes (no ros2
launch), lockstep by default, waits for them in the ROS graph, shows progress, ends when
the path is done, then scores and plots into DIR: bag/, metrics.json, metrics.md, *.png,
logs/ and run.yaml (the command, git commit, package versions and every node's effective
parameters). With no arguments: case 1 with RAFC, printed beside the paper's RAFC column.
Ctrl-C stops every process and leaves a complete, scored bag. A node that dies is named
with its exit status and the simulated time ("controller exited (signal 9) at t = 412.3
s"); the others are stopped and the partial run is scored. Bad arguments, and a --params
file naming a parameter or node no node of the run has: one line, exit 2, before any
process starts. The supervisor is dps_tools/run_case.py."""


def build_parser(prog="run_case"):
    """Return the parser of run_case's command line (values checked by run_case)."""
    ap = OneLineParser(prog=prog, description=DESCRIPTION, epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", default="1", metavar="1|2|3|4",
                    help="case study: 1 and 2 follow the paper's waypoint paths, 3 is "
                         "single-failure station keeping on thrusters, 4 is case 3 with the "
                         "redundant pair and the online controller crashing (default 1)")
    ap.add_argument("--controller", default="rafc", metavar="|".join([*LAWS, EXTERNAL]),
                    help=f"control law (default rafc); {EXTERNAL}: every node but the "
                         "controller, your own node (started by you in the domain the run "
                         "prints; examples/user_pd_controller.py is one) answers each state "
                         "with tau, scored as 'external'")
    ap.add_argument("--seed", default="0", metavar="N",
                    help="seed of the seas and of the model uncertainty (default 0)")
    ap.add_argument("--out", metavar="DIR",
                    help="run directory, new or empty (default runs/case<N>_<controller>_"
                         "seed<N>_<time>)")
    ap.add_argument("--realtime", nargs="?", const="1.0", default=None, metavar="FACTOR",
                    help="run on the wall clock, FACTOR times faster (default: lockstep, as "
                         "fast as the nodes go)")
    ap.add_argument("--duration", metavar="S",
                    help="simulate only S seconds (default: the whole case)")
    ap.add_argument("--params", metavar="FILE",
                    help="a ROS parameter YAML file given to every node (sections "
                         "plant_node, waypoint_node, rafc_node, ..., or /** for settings "
                         "every node shares, such as dt); every name is checked first")
    ap.add_argument("--raw-steps", action="store_true",
                    help="the paper's mode: raw waypoint steps, no reference filter")
    ap.add_argument("--composed", action="store_true",
                    help="every node in one process and one executor (ROS 2 composition; "
                         "the same results, faster)")
    ap.add_argument("--uncertainty", metavar="U",
                    help="the plant's model uncertainty in [0, 0.9] (default: the case's, 0 "
                         "or 0.2)")
    ap.add_argument("--observer", action="store_true",
                    help="sensors (sensor_node) and observer (observer_node) in the loop: "
                         "the controller runs on state_estimate")
    ap.add_argument("--thrusters", nargs="?", const="", metavar="FILE",
                    help="thrusters and thrust allocation in the loop (case 3 always has "
                         "them); FILE: another thruster layout YAML")
    ap.add_argument("--faults", metavar="SPECS",
                    help="the run's faults, ';'-separated dps_common.faults strings, e.g. "
                         "'time_s=600 thruster=4 mode=zero; time_s=900 until_s=960 "
                         "sensor=gnss mode=dropout' ('' = none); case 3: instead of its "
                         "worst-thruster failure")
    ap.add_argument("--fail-at", metavar="S",
                    help="case 3: time of the worst thruster's failure, case 4: of the online "
                         "controller's crash (default 1800 s)")
    ap.add_argument("--lean", action="store_true",
                    help="without the standard-message mirrors odom and tau_wrench (neither "
                         "published nor recorded): fewer messages per step, the same "
                         "trajectories and metrics")
    ap.add_argument("--redundant", action="store_true",
                    help="two controllers (controller_a, controller_b) and the command "
                         "selector: a hot standby with bumpless changeover (case 4 has it); "
                         "controller faults ('time_s=900 controller=a mode=crash') need it")
    add_run_arguments(ap)
    return ap
