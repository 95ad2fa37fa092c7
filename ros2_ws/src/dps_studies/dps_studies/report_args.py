"""The command line of the report card (scripts/report.sh): its argparse parser, stdlib only.

``build_parser(prog)`` is what dps_studies.report parses with and what
``scripts/report.sh --help`` prints (scripts/lib/help.sh, no virtual environment needed).
"""
import argparse

from dps_common.cli import OneLineParser
from dps_control.laws import LAWS

DESCRIPTION = ("The report card of one controller: the suite's fixed benchmark against "
               "baselines, as one self-contained page.")
EPILOG = f"""\
Runs the benchmark set (dps_studies.report_items, its BENCHMARK_VERSION): case 1 and case 2
paired over seeds 0 .. N-1 with the baselines, case 3 (the worst single thruster fails),
case 4 (the online controller of a redundant pair crashes), DP capability Level 3 intact
and with the worst single failure (30 deg grid) of every controller, and a small sea-state
campaign, all in the in-memory loop on identical seas. Writes DIR/index.html (one page,
images inline, no network), DIR/report.json (every number) and DIR/items/ (each finished
item; a rerun with the same settings skips them, so an interrupted report resumes).
NAME: a registered law ({', '.join(LAWS)}), an installed plugin's entry point name
(group dps.controllers) or module:Class (docs/plugins.md). --quick: 3 seeds, 1500 s of
cases 1 and 2, 900 s of cases 3 and 4 (the failure at 450 s), a 90 deg Level 3 grid of
300 s runs, a 700 s campaign: a few minutes. Manual: docs/report.md. Bad arguments: one
line, exit 2."""


def build_parser(prog="report"):
    """Return the parser of the report's command line (values checked by report.main)."""
    ap = OneLineParser(prog=prog, description=DESCRIPTION, epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--controller", required=True, metavar="NAME",
                    help="the controller under test")
    ap.add_argument("--baselines", metavar="NAMES",
                    help="baselines, one quoted list (default: every other registered "
                         "law; with --quick two of rafc, pid, afc)")
    ap.add_argument("--seeds", metavar="N",
                    help="seeds 0 .. N-1 of the cases, at least 2 (default 5; --quick 3)")
    ap.add_argument("--quick", action="store_true",
                    help="the quick form: short runs, coarse grid (a few minutes)")
    ap.add_argument("--workers", metavar="N", default="2",
                    help="Dask worker processes of Level 3 and the campaign (default 2)")
    ap.add_argument("--out", required=True, metavar="DIR",
                    help="output directory (index.html, report.json, items/)")
    return ap
