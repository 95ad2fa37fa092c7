"""Helpers for tests that need ROS 2 (rclpy, the built workspace, DDS between processes)."""
import itertools
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
INSTALL = REPO / "ros2_ws" / "install"
_counter = itertools.count()


def require_ros():
    """Skip (or fail, under scripts/test.sh) when rclpy and dps_msgs are not importable."""
    try:
        import rclpy  # noqa: F401
        import dps_msgs.msg  # noqa: F401
    except ImportError as exc:  # pragma: no cover - depends on the environment
        if os.environ.get("DPS_REQUIRE_ROS") == "1":
            pytest.fail(f"ROS 2 environment missing under scripts/test.sh: {exc}")
        pytest.skip(f"ROS 2 environment not available: {exc} (run scripts/test.sh)")


def fresh_domain():
    """A ROS_DOMAIN_ID of our own for one multi-process test (1..100, never the session's)."""
    session = int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    while True:
        domain = 1 + (os.getpid() * 7 + next(_counter) * 13) % 100
        if domain != session:
            return domain


def ros_env(domain):
    """Environment for a child process: loopback-only DDS on the given domain."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    return env


def executable(pkg, exe):
    path = INSTALL / pkg / "lib" / pkg / exe
    if not path.exists():
        pytest.fail(f"{path} is not installed (run scripts/setup.sh)")
    return str(path)


def start(cmd, domain, **kwargs):
    """Start a child process on its own domain, output captured to text pipes."""
    return subprocess.Popen(cmd, env=ros_env(domain), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


def python_cmd(*args):
    return [sys.executable, *args]
