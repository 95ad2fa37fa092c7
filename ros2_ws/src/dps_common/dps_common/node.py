"""Entry-point wrapper shared by every node: init, spin, clean exit, one-line errors."""
import os
import signal
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from dps_common.params import ParameterError


class CountingPublisher:
    """Wraps a publisher and counts what it published (nodes log the counts on close, so a
    recording can be checked against them)."""

    def __init__(self, publisher):
        self.publisher = publisher
        self.count = 0

    def publish(self, msg):
        self.publisher.publish(msg)
        self.count += 1

    def get_subscription_count(self):
        return self.publisher.get_subscription_count()


def log_published(node, publishers):
    """Log 'published: {topic: count, ...}' for CountingPublishers (None entries skipped)."""
    counts = {pub.publisher.topic_name: pub.count for pub in publishers if pub is not None}
    say(node, f"published: {counts}")


def say(node, text):
    """Log an info line; after a Ctrl-C/SIGTERM shut the context down (rosout is gone) print
    it to stderr instead, so the line is never lost or replaced by an rcl error."""
    if node.context.ok():
        node.get_logger().info(text)
    else:
        print(f"[INFO] [{node.get_name()}]: {text}", file=sys.stderr, flush=True)


def make_executor(context=None, kind=None):
    """The executor the suite's nodes (and the benchmark floor) spin: rclpy's EventsExecutor
    (a C++ event queue: far less per-callback overhead than rebuilding a wait set each
    spin_once), or the SingleThreadedExecutor for kind="single" or DPS_EXECUTOR=single.
    The recorder asks for "single": it drains its subscriptions with rclpy's take API."""
    kind = kind or os.environ.get("DPS_EXECUTOR", "events")
    if kind != "single":
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor(context=context)
        except ImportError:  # pragma: no cover - older rclpy
            pass
    return SingleThreadedExecutor(context=context)


class RunFailed(RuntimeError):
    """A node ends the run with an error (message: one line, exit code 1)."""


def run(node_class, name, args=None, **kwargs):
    """Create `node_class(**kwargs)` and spin it until shutdown or until it sets `node.done`.

    Exit codes: 0 on a normal end or Ctrl-C/SIGTERM, 1 when the node raised RunFailed
    (or set node.failure), 2 for a bad parameter or argument.
    """
    def on_sigterm(signum, frame):
        raise KeyboardInterrupt

    # SIGTERM takes the same clean path as Ctrl-C (rclpy chains to this handler).
    signal.signal(signal.SIGTERM, on_sigterm)
    rclpy.init(args=args if args is not None else sys.argv)
    node = None
    code, error = 0, None
    try:
        node = node_class(**kwargs)
        executor = make_executor(kind=getattr(node, "executor_kind", None))
        executor.add_node(node)
        while rclpy.ok() and not getattr(node, "done", False):
            executor.spin_once(timeout_sec=0.5)
        if getattr(node, "failure", None):
            raise RunFailed(node.failure)
    except ParameterError as exc:
        code, error = 2, str(exc)
    except RunFailed as exc:
        code, error = 1, str(exc)
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 0
    except Exception as exc:  # noqa: BLE001
        if node is not None and not node.context.ok():
            code = 0  # a callback raced the Ctrl-C/SIGTERM shutdown (publisher gone)
        else:
            code, error = 1, f"unexpected error: {type(exc).__name__}: {' '.join(str(exc).split())}"
    finally:
        # A second Ctrl-C/SIGTERM must not cut the cleanup (e.g. a bag being closed) short.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    if error is not None:
        # last, so it is the line a supervisor (scripts/run_case.sh) shows
        print(f"{name}: {error}", file=sys.stderr, flush=True)
    return code
