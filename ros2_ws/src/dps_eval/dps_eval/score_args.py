"""The command line of score (scripts/score.sh): its argparse parser, stdlib only.

``build_parser(prog)`` is what score parses with and what ``scripts/score.sh --help`` prints
(scripts/lib/help.sh, no virtual environment needed).
"""
import argparse

from dps_common.cli import OneLineParser

DESCRIPTION = "Score a recorded DPS run: metrics (spec section 6), tables and figures."
EPILOG = """\
Writes DIR/metrics.json, DIR/metrics.md (beside the paper's column for the controller) and
the figures pose.png, xy.png, tau.png, steps.png, adaptive.png (with controller/status),
thrusters.png (thruster runs) and estimate.png (observer runs); prints the table. Case,
controller and seed come from the bag's metadata (custom_data, written by run_case);
--case, --controller or --seed that contradict it are refused. A run too short for any
waypoint step to be scored says why in one line instead of a table. Bad input (missing or
truncated bag, missing topics, a contradicting option, a run too short to score): one
line on stderr, exit 2."""


def build_parser(prog="score"):
    """Return the parser of score's command line."""
    ap = OneLineParser(prog=prog, description=DESCRIPTION, epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bag", help="rosbag2 bag directory of the run (run_case's DIR/bag)")
    ap.add_argument("--out", metavar="DIR", help="output directory (default: the bag's "
                    "parent)")
    ap.add_argument("--case", type=int, choices=(1, 2, 3, 4),
                    help="case study, for a bag without custom_data (default: the bag's)")
    ap.add_argument("--controller", metavar="NAME",
                    help="controller, for a bag without custom_data (default: the bag's, "
                         "else controller/status)")
    ap.add_argument("--seed", type=int, metavar="N",
                    help="seed, for a bag without custom_data (default: the bag's)")
    ap.add_argument("--thrusters", metavar="FILE",
                    help="thruster layout of the run (default: Northern Clipper)")
    ap.add_argument("--wall-time", type=float, dest="wall_time", metavar="S",
                    help="wall time of the run to record in metrics.json (default: the "
                         "bag's receive-time span)")
    ap.add_argument("--partial", action="store_true",
                    help="mark the run partial (ended early) in metrics.json and the title")
    ap.add_argument("--no-plots", action="store_true", help="write no figures")
    return ap
