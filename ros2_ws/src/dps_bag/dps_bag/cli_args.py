"""The command lines of reindex and baginfo (scripts/reindex.sh, scripts/baginfo.sh), stdlib only.

``reindex_parser(prog)`` and ``baginfo_parser(prog)`` are what dps_bag.cli parses with and
what the scripts' ``--help`` prints (scripts/lib/help.sh, no virtual environment needed).
"""
import argparse

from dps_common.cli import OneLineParser

REINDEX_EPILOG = """\
For a bag a crash or SIGKILL left without metadata.yaml, or with one that misses the last
closed splits (like `ros2 bag reindex`). Incomplete files (the split open at the crash) are
left out and kept on disk. Bad input: one line on stderr, exit 2."""
BAGINFO_EPILOG = """\
Files, duration, start/end, message counts per topic and custom data from metadata.yaml
(like `ros2 bag info`). --verify also reads every message of every file in file order and
checks the counts against metadata.yaml and the MCAP statistics, that each file is in
log-time order and that the splits do not overlap (exit 1 if not). Bad input (missing path,
not a bag, truncated file, unknown option): one line on stderr, exit 2."""


def reindex_parser(prog="reindex"):
    """Return the parser of ``reindex BAG``."""
    ap = OneLineParser(prog=prog, description="Rebuild a bag's metadata.yaml from its "
                       "complete .mcap files.", epilog=REINDEX_EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bag", metavar="BAG", help="rosbag2 bag directory")
    return ap


def baginfo_parser(prog="baginfo"):
    """Return the parser of ``baginfo BAG [--verify]``."""
    ap = OneLineParser(prog=prog, description="Describe a rosbag2 bag (MCAP).",
                       epilog=BAGINFO_EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bag", metavar="BAG", help="rosbag2 bag directory or .mcap file")
    ap.add_argument("--verify", action="store_true",
                    help="read every message and check counts, order and splits")
    return ap
