"""The command line of compare (scripts/compare.sh): its argparse parser, stdlib only.

``build_parser(prog)`` is what dps_tools.compare_runs parses with and what
``scripts/compare.sh --help`` prints (scripts/lib/help.sh, no virtual environment needed);
the controller names and their default come from the laws registry (dps_control.laws).
"""
import argparse

from dps_common.cli import OneLineParser
from dps_control.laws import LAWS

DESCRIPTION = ("Every controller on identical seas (same seeds), ours beside the paper's "
               "Tables 4 and 6.")
EPILOG = """\
Default: one recorded ROS run per controller and seed (run_case, lockstep) in DIR/runs/,
then DIR/table.md, DIR/table.json (mean, spread and paired statistics over seeds),
DIR/overlay.png, gains.png, paired.png and DIR/run.yaml (command, git commit, versions).
--core uses the in-memory closed loop instead (the same numbers for the same seeds, much
faster, nothing recorded). --case 3: single-failure station keeping with thrusters (the
failure and thruster metrics with paired statistics over the seeds). The same command
again with the same DIR resumes: runs it finished are kept, an unfinished one is moved
aside (never deleted) and run again. Bad arguments: one line, exit 2, before any run."""


def build_parser(prog="compare"):
    """Return the parser of compare's command line (values checked by compare_runs)."""
    ap = OneLineParser(prog=prog, description=DESCRIPTION, epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", default="1", metavar="1|2|3", help="case study (default 1)")
    ap.add_argument("--seeds", metavar="N",
                    help="seeds 0 .. N-1 per controller (default 1)")
    ap.add_argument("--controllers", nargs="+", metavar="NAME",
                    help=f"controllers, as words or one quoted list (default: "
                         f"\"{' '.join(LAWS)}\")")
    ap.add_argument("--out", metavar="DIR",
                    help="output directory (default runs/compare_case<N>_<time>)")
    ap.add_argument("--duration", metavar="S",
                    help="simulate only S seconds per run (default: the whole case)")
    ap.add_argument("--core", action="store_true",
                    help="the in-memory closed loop instead of recorded ROS runs")
    ap.add_argument("--steps", metavar="N",
                    help="--core: simulate only N steps (or --duration)")
    ap.add_argument("--raw-steps", action="store_true",
                    help="the paper's mode: raw waypoint steps as the reference "
                         "(waypoint_node raw_steps:=true)")
    ap.add_argument("--observer", default="off", metavar="off|on|both",
                    help="on: the controllers on sensors and observer (run_case "
                         "--observer); both: also on the true state, with the paired "
                         "comparison in table.md / table.json \"observer\" (default off)")
    ap.add_argument("--composed", action="store_true",
                    help="ROS runs: each run's nodes in one process (run_case --composed; "
                         "the same numbers)")
    ap.add_argument("--lean", action="store_true",
                    help="ROS runs: without the mirrors odom and tau_wrench (run_case "
                         "--lean; the same numbers)")
    ap.add_argument("--runs", nargs="+", metavar="RUN_DIR",
                    help="no runs: the tables of these finished run directories (each "
                         "with metrics.json and bag/)")
    return ap
