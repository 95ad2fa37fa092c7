"""The command line of scripts/run_node.sh and the suite's executables, stdlib only.

``executables(src)`` reads the console scripts of every package's setup.py under ``src``
(ros2_ws/src) without a build: each setup.py runs with a stand-in ``setuptools`` whose
``setup()`` only keeps its arguments (dps_control's derive from the laws registry).
``build_parser(prog)`` lists them in its help (scripts/run_node.sh --help).
"""
import argparse
import os
import runpy
import sys
import types
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "ros2_ws" / "src"
# the packages' setup.py files run in this process (without scripts/env.sh, so that --help
# works before setup): should one of them ever start DDS, it stays on loopback
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"


def _entry_points(setup_py):
    """Return the executable names of one setup.py's console_scripts."""
    kept = {}
    stub = types.ModuleType("setuptools")
    stub.setup = lambda **kw: kept.update(kw)
    stub.find_packages = lambda *a, **kw: []
    saved = sys.modules.get("setuptools")
    sys.modules["setuptools"] = stub
    cwd = os.getcwd()
    path = list(sys.path)
    try:
        os.chdir(setup_py.parent)       # setup.py globs its data files relative to here
        runpy.run_path(str(setup_py), run_name="__main__")
    finally:
        os.chdir(cwd)
        sys.path[:] = path
        if saved is None:
            sys.modules.pop("setuptools", None)
        else:
            sys.modules["setuptools"] = saved
    scripts = (kept.get("entry_points") or {}).get("console_scripts", [])
    return [line.split("=", 1)[0].strip() for line in scripts]


def executables(src=SRC):
    """[(package, executable)] of every suite package under ``src``, in package order."""
    out = []
    for setup_py in sorted(Path(src).glob("*/setup.py")):
        out += [(setup_py.parent.name, name) for name in _entry_points(setup_py)]
    return out


def build_parser(prog="run_node.sh"):
    """Return the parser of run_node.sh (its help lists every executable)."""
    rows = "\n".join(f"  {pkg:<12} {name}" for pkg, name in executables())
    ap = argparse.ArgumentParser(
        prog=prog, formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Start one node or tool of the suite: `ros2 run PACKAGE EXECUTABLE` "
                    "when a real ros2 CLI\nis on PATH, otherwise the installed executable.",
        epilog=f"Executables (PACKAGE EXECUTABLE):\n{rows}\n\ne.g. {prog} dps_control "
               "rafc_node --ros-args --params-file my.yaml -p kappa:=0.5\nA parameter the "
               "node does not declare is refused in one line naming the closest valid\n"
               "name (exit 2).")
    ap.add_argument("package", metavar="PACKAGE", help="the package, e.g. dps_control")
    ap.add_argument("executable", metavar="EXECUTABLE", help="the executable, e.g. rafc_node")
    ap.add_argument("args", nargs=argparse.REMAINDER, metavar="ARGS",
                    help="its arguments, e.g. --ros-args -p NAME:=VALUE")
    return ap


if __name__ == "__main__":      # python3 run_node_args.py: one 'package executable' a line
    for package, name in executables():
        print(package, name)
