"""Helpers for tests that need ROS 2 (rclpy, the built workspace, DDS between processes)."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
INSTALL = REPO / "ros2_ws" / "install"


def require_ros():
    """Skip (or fail, under scripts/test.sh) when rclpy and dps_msgs are not importable."""
    try:
        import dps_msgs.msg  # noqa: F401
        import rclpy  # noqa: F401
    except ImportError as exc:  # pragma: no cover - depends on the environment
        if os.environ.get("DPS_REQUIRE_ROS") == "1":
            pytest.fail(f"ROS 2 environment missing under scripts/test.sh: {exc}")
        pytest.skip(f"ROS 2 environment not available: {exc} (run scripts/test.sh)")


_claim = None


def _kill_leftovers(domain):
    """Kill and warn about processes still running on `domain` (see fresh_domain)."""
    import signal
    import warnings

    from dps_common.domain import processes_on_domains
    pids = processes_on_domains().get(domain, [])
    if not pids:
        return
    names = []
    for pid in pids:
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                cmdline = f.read().replace(b"\0", b" ").decode(errors="replace")
            names.append(f"{pid} {cmdline[:120]}")
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    warnings.warn(f"process(es) left running on ROS domain {domain} by an earlier test, "
                  f"killed: {'; '.join(names)}")


def fresh_domain():
    """Claim and return a ROS_DOMAIN_ID of our own for one multi-process test, never the session's.

    Claimed through dps_common.domain (no other run on this machine uses it). The claim is
    held until the next call; tests end their processes before they return. A process still
    running on the previous domain at the next call is a leak of the test before: it is
    killed and named in a warning (pytest's warnings summary), so it can neither answer a later
    test's messages nor go unnoticed.
    """
    global _claim
    from dps_common.domain import claim_domain
    if _claim is not None:
        _kill_leftovers(_claim.domain)
        _claim.release()
    session = int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    _claim = claim_domain(exclude=(session,))
    return _claim.domain


from dps_common.domain import ros_env  # noqa: E402,F401 (loopback-only, own domain)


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


class RosClient:
    """An rclpy node of the test process on its own context and domain.

    with RosClient(domain) as ros: ros.node.create_subscription(...); ros.spin_until(pred)
    """

    def __init__(self, domain, name="test_client"):
        self.domain = domain
        self.name = name

    def __enter__(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=self.domain)
        self.node = rclpy.create_node(self.name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        return self

    def spin_until(self, predicate, timeout, procs=()):
        """Spin until predicate() is true (True), the timeout passes or a process ends (False)."""
        import time
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            if any(p.poll() is not None for p in procs):
                # drain what is already queued, then report
                for _ in range(50):
                    self.executor.spin_once(timeout_sec=0.01)
                return predicate()
            self.executor.spin_once(timeout_sec=0.05)
        return predicate()

    def spin_while_progress(self, predicate, progress, idle_timeout=60.0, procs=()):
        """Spin until predicate() is true, as long as progress() keeps changing.

        progress() is e.g. a count of messages: this fails only after idle_timeout s without any
        progress, so a slow, loaded machine is waited for and a stuck run is not.
        """
        import time
        last, since = progress(), time.monotonic()
        while not predicate():
            if time.monotonic() - since > idle_timeout:
                return False
            if any(p.poll() is not None for p in procs):
                return self.spin_until(predicate, idle_timeout)
            self.executor.spin_once(timeout_sec=0.05)
            now = progress()
            if now != last:
                last, since = now, time.monotonic()
        return True

    def __exit__(self, *exc):
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
        return False


def finish(proc, timeout=20, grace=10):
    """Wait up to `grace` s for a child to end by itself, then SIGINT it.

    Returns (returncode, stdout, stderr).
    """
    import signal
    try:
        proc.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
    return proc.returncode, out, err


def run_once(cmd, domain, timeout=60):
    """Run a command to completion on its own domain: (returncode, stdout, stderr)."""
    res = subprocess.run(cmd, env=ros_env(domain), capture_output=True, text=True,
                         timeout=timeout)
    return res.returncode, res.stdout, res.stderr
