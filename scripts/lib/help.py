"""Print the --help of a suite command from its argparse parser, with the stdlib only.

    python3 -S -B scripts/lib/help.py PROG FILE [FUNCTION]

FILE is the command's parser module (e.g. ros2_ws/src/dps_tools/dps_tools/run_case_args.py);
its FUNCTION (default ``build_parser``) is called with ``prog=PROG`` and returns the
parser. The module is loaded from its path, so its package's ``__init__`` (which may import
numpy or PyYAML) is not run; its own imports (dps_common.cli, dps_control.laws: stdlib only)
resolve through PYTHONPATH, which scripts/lib/help.sh sets to the source packages. Run with
``-S -B``: no site-packages (no virtual environment needed), no bytecode written.
"""
import importlib.util
import sys


def main(argv):
    """Print the help text of FILE's parser; exit 0 (2 with one line on bad use)."""
    if len(argv) not in (2, 3):
        print("help.py: usage: help.py PROG FILE [FUNCTION]", file=sys.stderr)
        return 2
    prog, path = argv[0], argv[1]
    function = argv[2] if len(argv) == 3 else "build_parser"
    spec = importlib.util.spec_from_file_location("_dps_help_target", path)
    if spec is None:
        print(f"{prog}: no parser module {path}", file=sys.stderr)
        return 2
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sys.stdout.write(getattr(module, function)(prog=prog).format_help())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
