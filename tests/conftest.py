"""Shared pytest setup.

The pure core modules are importable straight from the source tree, so the core tests run
with or without a colcon build. Node tests (marked ``ros``) need the built workspace; they
are skipped with a reason when rclpy or dps_msgs cannot be imported, and scripts/test.sh
fails if the build is missing, so CI never silently skips them.
"""
from srcpath import REPO, SRC, add_to_sys_path  # noqa: F401 (tests import REPO, SRC from here)

add_to_sys_path()
