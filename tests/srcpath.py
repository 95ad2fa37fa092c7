"""The suite's Python packages in the source tree (ros2_ws/src/<pkg>), for sys.path and PYTHONPATH.

Every directory of ros2_ws/src with a setup.py is an ament_python package of the suite; the
pure core imports straight from these directories, with or without a colcon build.
"""
import os
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / "ros2_ws" / "src"
PACKAGE_DIRS = tuple(str(d) for d in sorted(SRC.iterdir()) if (d / "setup.py").is_file())


def add_to_sys_path():
    """Put every package directory first on sys.path (once)."""
    for path in reversed(PACKAGE_DIRS):
        if path not in sys.path:
            sys.path.insert(0, path)


def environment(base=None):
    """Return a copy of ``base`` (default os.environ) with the packages first on PYTHONPATH."""
    env = dict(os.environ if base is None else base)
    env["PYTHONPATH"] = os.pathsep.join(PACKAGE_DIRS + (env.get("PYTHONPATH", ""),))
    return env
