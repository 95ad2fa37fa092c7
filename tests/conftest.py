"""Shared pytest setup.

The pure core modules are importable straight from the source tree, so the core tests run
with or without a colcon build. Node tests (marked ``ros``) need the built workspace; they
are skipped with a reason when rclpy or dps_msgs cannot be imported, and scripts/test.sh
fails if the build is missing, so CI never silently skips them.
"""
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / "ros2_ws" / "src"
for pkg in ("dps_common", "dps_sim", "dps_control", "dps_tools"):
    path = str(SRC / pkg)
    if path not in sys.path:
        sys.path.insert(0, path)
