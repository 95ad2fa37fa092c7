"""The command line of results (scripts/results.sh): its argparse parser, stdlib only.

``build_parser(prog)`` is what dps_studies.results parses with and what
``scripts/results.sh --help`` prints (scripts/lib/help.sh, no virtual environment needed);
the controller names and their default come from the laws registry (dps_control.laws).
"""
import argparse

from dps_common.cli import OneLineParser
from dps_control.laws import LAWS

DESCRIPTION = "Regenerate docs/results.md: every measured table and figure the README quotes."
EPILOG = """\
Runs every controller on identical seas (seeds 0 .. N-1) in the in-memory closed loop for
case 1 and case 2, each with the reference model and with the paper's raw waypoint steps,
then writes DIR/results.md with the date, machine, command, git commit, dirty flag and
package versions, and the per-job tables and figures in DIR/results/. Finished simulations
of unchanged (committed) sources are kept in the cache, so an interrupted run resumes. The
full paths with --seeds 5 --jobs 2 took 54 s, setup check included, on the idle 2-core AMD
EPYC VM (2026-12-22, compiled engine; scripts/bench.sh --studies, docs/speed.md). Bad
arguments: one line, exit 2."""


def build_parser(prog="results"):
    """Return the parser of results' command line (values checked by results.main)."""
    ap = OneLineParser(prog=prog, description=DESCRIPTION, epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", metavar="DIR",
                    help="output directory: DIR/results.md and DIR/results/ (default: docs "
                         "of the checkout)")
    ap.add_argument("--seeds", type=int, default=10, metavar="N",
                    help="seeds 0 .. N-1, at least 2 for paired intervals (default 10)")
    ap.add_argument("--controllers", nargs="+", metavar="NAME",
                    help=f"controllers, as words or one quoted list (default: "
                         f"\"{' '.join(LAWS)}\")")
    ap.add_argument("--cases", nargs="+", metavar="N",
                    help="cases, 1 and/or 2, as words or one quoted list (default \"1 2\")")
    ap.add_argument("--steps", type=int, metavar="N",
                    help="simulate only N steps per run (quick checks)")
    ap.add_argument("--duration", metavar="S",
                    help="simulate only S seconds per run (the steps of the cases' dt)")
    ap.add_argument("--jobs", type=int, default=1, metavar="J",
                    help="simulations at a time, worker processes (default 1; the machine "
                         "is shared)")
    ap.add_argument("--cache", metavar="DIR",
                    help="directory of finished simulations to reuse (default "
                         "runs/results_cache of the checkout)")
    ap.add_argument("--no-cache", action="store_true",
                    help="neither reuse nor keep finished simulations")
    return ap
