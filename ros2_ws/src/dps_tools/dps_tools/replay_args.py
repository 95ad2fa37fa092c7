"""The command line of replay (scripts/replay.sh): its argparse parser, stdlib only.

``build_parser(prog)`` is what dps_tools.replay parses with (values checked there) and what
``scripts/replay.sh --help`` prints (scripts/lib/help.sh, no virtual environment needed).
"""
import argparse

from dps_common.cli import OneLineParser

from dps_tools.live_args import add_replay_arguments

EPILOG = """\
Messages are published as the recorded bytes, in recorded order, on the recorded QoS,
history KEEP_ALL (a slow subscriber slows the replay down rather than losing messages).
At the end replay waits until reliable subscribers acknowledged every message. Runs on
the domain of scripts/env.sh (export ROS_DOMAIN_ID first to choose it), loopback only;
ROS arguments (--ros-args ...) go to its node. Bad input: one line on stderr, exit 2;
SIGINT/SIGTERM end the replay with exit 0."""


def build_parser(prog="replay"):
    """Return the parser of replay's command line."""
    parser = OneLineParser(prog=prog, description="Republish a recorded bag (rosbag2 "
                           "directory or .mcap file) with its recorded timing.",
                           epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("bag", metavar="BAG", help="rosbag2 bag directory or .mcap file")
    parser.add_argument("--rate", type=float, default=1.0, metavar="R",
                        help="playback speed factor (> 0, default 1)")
    parser.add_argument("--clock", action="store_true",
                        help="also publish /clock carrying the recorded log time of each "
                             "message (a recorded /clock is then not republished)")
    parser.add_argument("--topics", nargs="+", metavar="T", help="replay only these topics")
    parser.add_argument("--loop", action="store_true", help="start over at the end")
    parser.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                        help="skip the first S seconds of the bag")
    parser.add_argument("--wait-subscribers", type=int, default=0, metavar="N",
                        help="wait for N subscribers on every publisher before publishing")
    parser.add_argument("--wait-timeout", type=float, default=10.0, metavar="S",
                        help="longest wait for subscribers (s)")
    add_replay_arguments(parser)
    return parser
