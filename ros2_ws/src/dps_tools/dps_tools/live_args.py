"""The live view's command-line options (run_case --live, replay --live), stdlib only.

``HOST`` and ``DEFAULT_PORT`` are where the Foxglove WebSocket server listens (loopback
only); ``add_run_arguments`` and ``add_replay_arguments`` add the options to those parsers,
so ``--help`` prints them without a virtual environment (scripts/lib/help.sh).
"""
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
