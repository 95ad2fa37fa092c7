"""The command line of campaign (scripts/campaign.sh): its argparse parser, stdlib only.

``build_parser(prog)`` is what dps_studies.campaign_cli parses with and what
``scripts/campaign.sh --help`` prints (scripts/lib/help.sh, no virtual environment needed).
"""
import argparse

from dps_common.cli import OneLineParser

DESCRIPTION = ("Monte Carlo campaign of the in-memory core: controllers x seeds x sea states x "
               "model uncertainties x fault sets (a campaign YAML file), as Dask tasks.")
EPILOG = """\
Default: a Dask LocalCluster of N worker processes on this machine, started and stopped
here (scheduler and workers on 127.0.0.1, no dashboard). Each finished task is written at
once to DIR/rows/<task>.parquet (one row per run), so a killed campaign resumes where it
stopped and a re-run computes nothing new. Then the analysis: DIR/results.parquet,
summary.md, distributions.png, paired.json/png, worst.json with the run_case.sh command
reproducing each worst case; DIR/run.yaml records the command, git commit, dirty flag and
package versions. File format: campaigns/example.yaml and the module docstring of
dps_studies/campaign.py. Bad input: one line, exit 2; a failing task: one line, exit 1
(the finished rows stay); Ctrl-C: one line, exit 130 (the same command resumes)."""


def build_parser(prog="campaign"):
    """Return the parser of campaign's command line (values checked by campaign_cli)."""
    ap = OneLineParser(prog=prog, description=DESCRIPTION, epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("file", metavar="FILE", help="the campaign YAML file")
    ap.add_argument("--out", metavar="DIR",
                    help="output directory (default runs/campaign_<name of FILE>)")
    ap.add_argument("--workers", default="2", metavar="N",
                    help="worker processes of the LocalCluster (default 2)")
    ap.add_argument("--scheduler", metavar="ADDRESS",
                    help="an existing Dask cluster instead (its workers need this "
                         "checkout, built: the code versions must match)")
    ap.add_argument("--serial", action="store_true", help="run the tasks in this process")
    ap.add_argument("--no-analysis", action="store_true", dest="no_analysis",
                    help="only the rows, no analysis")
    return ap
