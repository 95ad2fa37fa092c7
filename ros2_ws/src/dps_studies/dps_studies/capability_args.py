"""The command line of capability (scripts/capability.sh): its argparse parser, stdlib only.

``build_parser(prog)`` is what dps_studies.capability parses with and what
``scripts/capability.sh --help`` prints (scripts/lib/help.sh, no virtual environment needed).
"""
import argparse

from dps_common.cli import OneLineParser

#: the report's file in --out DIR
REPORT = "thrusters_capability.md"

DESCRIPTION = ("Thruster capability of a layout: the attainable force set against the paper's "
               "tau box and the worst single failure for case 3; DP capability Levels 1 and 3 "
               "in the manner of DNV-ST-0111.")
EPILOG = """\
Three modes. The report (linear programs, no ROS): the attainable set per DOF and the
holding margin of each single thruster failure against case 3's mean load; --simulate adds
one in-memory case-3 run per failed thruster (slow: 3600 s each). docs/thrusters_capability.md
is made with  scripts/capability.sh --out docs
--level1 (dps_studies.dnv_capability): DIR/level1.json and DIR/level1.png; loads: wind,
current and mean wave drift. docs/capability/ is made with
  scripts/capability.sh --level1 --out docs/capability
--level3 (time domain, dps_studies.dnv_level3, Dask LocalCluster): DIR/level3.json,
level3.md, level3.png and level1_level3.png; finished directions are kept in
DIR/level3_directions/, so an interrupted run resumes with the same command.
docs/capability/level3.* were made with
  scripts/capability.sh --level3 --step-deg 10 --out runs/l3_10   (then copied)
Each output records the command, git commit, dirty flag and package versions. An option
of another mode is refused, not ignored; bad input: one line, exit 2."""


def build_parser(prog="capability"):
    """Return the parser of capability's command line (modes checked by capability.main)."""
    ap = OneLineParser(prog=prog, description=DESCRIPTION, epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--thrusters", default=None, metavar="FILE",
                    help="layout YAML (default: Northern Clipper)")
    ap.add_argument("--out", metavar="DIR",
                    help=f"output directory: the report's DIR/{REPORT} (default: stdout); "
                         "--level1, --level3: DIR/level1.*, DIR/level3.* (default "
                         "runs/capability_level1, runs/capability_level3)")
    ap.add_argument("--simulate", action="store_true",
                    help="report: also run case 3 in memory with each thruster failing and "
                         "rank the failures by the deviation they cause")
    ap.add_argument("--controller", metavar="NAME", default=None,
                    help="--simulate, --level3: the controller (default rafc)")
    ap.add_argument("--seed", metavar="N", type=int, default=None,
                    help="--simulate: the seed of the seas (default 0; Level 3 takes "
                         "--realisations instead)")
    ap.add_argument("--level1", action="store_true",
                    help="DNV-ST-0111 Level 1 capability to --out DIR (level1.json/.png)")
    ap.add_argument("--direction-step", metavar="DEG", type=float, default=None,
                    help="--level1: direction step, deg (default 10, as Level 1 prescribes)")
    ap.add_argument("--no-wave-drift", action="store_true",
                    help="--level1: leave the mean wave drift out of the loads (wind and "
                         "current only)")
    ap.add_argument("--level3", action="store_true",
                    help="DNV-ST-0111 Level 3 (time domain) to --out DIR (level3.json/.png)")
    ap.add_argument("--step-deg", metavar="DEG", default=None,
                    help="--level3: direction step, deg (a multiple of 10 dividing 360)")
    ap.add_argument("--duration", metavar="S", default=None,
                    help="--level3: run length, s (default 900: a third settling, then the "
                         "evaluation window)")
    ap.add_argument("--workers", metavar="N", default=None,
                    help="--level3: Dask LocalCluster workers (default 2)")
    ap.add_argument("--wave-drift", action="store_true",
                    help="--level3: simulate the mean wave drift too (EnvironmentConfig."
                         "wave_drift_enabled; Level 1 there then includes it)")
    ap.add_argument("--slow-drift", action="store_true",
                    help="--level3: simulate the slowly varying wave drift (Newman's "
                         "approximation within each wave direction, its mean the mean "
                         "drift; EnvironmentConfig.wave_drift_slowly_varying; implies "
                         "--wave-drift)")
    ap.add_argument("--observer", action="store_true",
                    help="--level3: the controller on the wave-filtering observer (sensors "
                         "and observer, tuned to each condition's sea) instead of the true "
                         "state")
    ap.add_argument("--realisations", metavar="N", default=None,
                    help="--level3: wave realisations per condition (seeds 0..N-1), held "
                         "when all are held (default 1)")
    return ap
