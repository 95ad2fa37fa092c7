"""The live view's command lines (run_case --live, replay --live, foxglove_bag), stdlib only.

``HOST`` and ``DEFAULT_PORT`` are where the Foxglove WebSocket server listens (loopback
only); ``add_run_arguments`` and ``add_replay_arguments`` add the options to those parsers
and ``foxglove_bag_parser`` is foxglove_bag's, so ``--help`` prints them without a virtual
environment (scripts/lib/help.sh).
"""
import argparse

from dps_common.cli import OneLineParser

HOST = "127.0.0.1"      # the server binds loopback only: no traffic leaves the machine
DEFAULT_PORT = 8765     # Foxglove's usual WebSocket port


def add_run_arguments(parser):
    """Add the live-mode options to run_case's parser (checked by dps_tools.live.check)."""
    parser.add_argument("--live", action="store_true",
                        help="serve the run to Foxglove (ws://127.0.0.1:PORT) and pace it "
                             "at --pace x real time")
    parser.add_argument("--port", help=f"live: the server's port (default {DEFAULT_PORT}; "
                                       "0 = any free port)")
    parser.add_argument("--pace", help="live: simulated seconds per wall second (default 1; "
                                       "0 = unpaced); the results are the same")


def add_replay_arguments(parser):
    """Add the live-mode options to replay's parser (checked by dps_tools.replay)."""
    parser.add_argument("--live", action="store_true",
                        help="serve the replay to Foxglove (ws://127.0.0.1:PORT) with the "
                             "scene; the server stays up after the end until SIGINT/SIGTERM")
    parser.add_argument("--port", type=int, default=None, metavar="N",
                        help=f"--live: the server's port (default {DEFAULT_PORT}; 0 = any "
                             "free port)")


def foxglove_bag_parser(prog="foxglove_bag"):
    """Return the parser of foxglove_bag's command line (values checked there)."""
    ap = OneLineParser(prog=prog, description="Write a Foxglove-ready copy of a bag: every "
                       "message unchanged plus the 3D scene (/scene/transforms, "
                       "/scene/entities), still a rosbag2 bag (docs/live.md).",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bag", metavar="BAG", help="rosbag2 bag directory (as run_case records it)")
    ap.add_argument("--out", metavar="DIR", help="the copy's directory (default "
                    "<BAG>_foxglove)")
    ap.add_argument("--thrusters", metavar="FILE", help="the run's thruster layout")
    return ap
