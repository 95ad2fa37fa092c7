"""The command line of scripts/bench.sh: its argparse parser, stdlib only.

``build_parser(prog)`` is what ``scripts/bench.sh --help`` prints; run as a program
(``python3 -S bench/bench_args.py ARGS``, as bench.sh does) it prints the chosen mode
(default, quick or full), or one line and exit 2 for a bad command line.
"""
import argparse
import sys

from dps_common.cli import OneLineParser, UsageError

EPILOG = """\
Core plant cost, the in-memory closed loop against its goals, controller cost, the ROS
loop (one process per node and composed) against the bare DDS ping-pong floor, recorder
throughput, thrust allocation per QP solver, the live view's cost, and the studies
(results.sh, Level 3 capability, the campaigns; about 2 min) against their goals. Every
comparison is measured side by side in this one run (never by the tests). Output: a table
per benchmark and a 'BENCH_JSON {...}' line each; all of it is also written to
runs/bench/<timestamp>.txt. --studies runs only the studies (bench/bench_studies.py).

scripts/bench.sh --soak [bench/soak.py options] runs only the soak instead, niced: case 2
repeated to 24 h simulated through ROS, recorded, with the redundant pair (hours of wall
time; scripts/bench.sh --soak --help lists its options)."""


def build_parser(prog="bench.sh"):
    """Return the parser of bench.sh's command line."""
    ap = OneLineParser(prog=prog, description="Benchmarks of the suite.", epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--quick", action="store_true", help="fewer steps (about 3 min)")
    mode.add_argument("--full", action="store_true",
                      help="a full 87,000-step case 1 through ROS")
    mode.add_argument("--studies", action="store_true",
                      help="only the studies against their goals (about 2 min)")
    return ap


def main(argv):
    """Print the mode of ``argv``; exit 2 with one line on a bad command line."""
    try:
        args = build_parser().parse_args(argv)
    except UsageError as exc:
        print(f"bench.sh: {exc}", file=sys.stderr)
        return 2
    print("quick" if args.quick else "full" if args.full else "studies" if args.studies
          else "default")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
