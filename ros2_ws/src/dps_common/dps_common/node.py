"""The node contract of the suite and its runner: init, spin, clean exit, one-line errors.

Every suite node is a :class:`SuiteNode`. The contract ``run`` relies on, and nothing else:

- ``done``: set (``finish()`` or ``fail()``) when the node has ended its work (the setter
  completes the runner's ``ended`` future, which ends its spin); the runner
  stops spinning it;
- ``failure``: None, or the one-line reason the run failed (``fail(reason)``); the process
  then exits 1 printing ``<name>: <reason>`` last on stderr;
- ``close()``: called once on the way out (after a Ctrl-C/SIGTERM too), before the node is
  destroyed: log what was published, close files;
- ``executor_kind``: ``"events"`` (rclpy's EventsExecutor) or ``"single"`` (the
  SingleThreadedExecutor, for nodes that take messages themselves);
- ``request_stop()``: what a Ctrl-C asks of the node when several share a process
  (``run_nodes``): end its work now (the default) or after a drain (the recorder).

``run`` spins one node in its process; ``run_nodes`` spins several in one process and one
executor, as ROS 2 composition does: when the first node ends (normally or not), every other
node is asked to stop and the process ends once all have.

A bad parameter raises ``dps_common.params.ParameterError`` from the constructor (exit 2).
Nothing given is silently ignored: once a node has declared its parameters (at its first
publisher or subscription), an override (``-p``, a params file's section of the node)
naming none of them is refused in one line naming the closest valid name (exit 2); names
from a wildcard section (``/**``) that the node lacks are left to the other nodes, logged.
A list mixing integers and floats (``M:=[1.0,0,...]``, which rcl refuses) is taken as a
list of floats. With the environment variable DPS_PARAMETERS_DIR set (run_case sets it),
every node writes its effective parameters to DIR/<node>.yaml once constructed (run_case
gathers them into run.yaml).
``SETTINGS`` / ``EXTRA_PARAMETERS`` of a node class name what it declares, so that
``parameter_names()`` tells a supervisor the valid names before any node starts.
"""
import os
import re
import shutil
import signal
import sys
import tempfile
import time
from pathlib import Path

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.task import Future

from dps_common import faults, overrides, schema, yamlio
from dps_common import params as _params
from dps_common.params import ParameterError
from dps_common.stamps import check_step_stamp

#: close(): the longest wall time a node waits for its readers' acknowledgments, s
ACK_WAIT_S = 10.0

#: the parameters rclpy's Node declares itself (valid on every node)
ROS_PARAMETERS = ("use_sim_time", "start_type_description_service")
#: environment variable: the directory where each node writes its effective parameters
PARAMETERS_DIR_ENV = "DPS_PARAMETERS_DIR"
#: corrected copies of params files holding mixed int/float lists (overrides.float_lists)
_FLOAT_LISTS_DIR = Path(tempfile.gettempdir()) / f"dps-params-{os.getpid()}"
_global_argv = []       # the arguments run_nodes gave rclpy.init (what every node sees)

__all__ = ["SuiteNode", "CountingPublisher", "RunFailed", "make_executor", "run", "run_nodes",
           "say"]


class CountingPublisher:
    """Publisher wrapper that counts what it published.

    Nodes log the counts on close, so a recording can be checked against them.
    """

    def __init__(self, publisher):
        self.publisher = publisher
        self.count = 0

    def publish(self, msg):
        """Publish and count."""
        self.publisher.publish(msg)
        self.count += 1

    def get_subscription_count(self):
        """Return the number of matched subscriptions."""
        return self.publisher.get_subscription_count()


def say(node, text):
    """Log an info line, or print it to stderr once a Ctrl-C/SIGTERM shut the context down.

    After that shutdown rosout is gone; printing to stderr instead means the line is never lost
    or replaced by an rcl error.
    """
    if node.context.ok():
        node.get_logger().info(text)
    else:
        print(f"[INFO] [{node.get_name()}]: {text}", file=sys.stderr, flush=True)


class SuiteNode(Node):
    """Base class of every suite node (see the module docstring for the contract).

    Keyword arguments go to rclpy's Node (e.g. ``cli_args``, ``parameter_overrides``,
    ``use_global_arguments=False``), so several suite nodes can share one process with
    their own parameters and remappings.
    """

    executor_kind = "events"
    #: ((settings class, parameter prefix), ...) the node declares with declare_settings
    SETTINGS = ()
    #: parameters it declares otherwise (e.g. "faults")
    EXTRA_PARAMETERS = ()

    @classmethod
    def parameter_names(cls, **fixed):
        """Names of the parameters the node declares (``fixed``: its constructor's arguments).

        What a supervisor checks a command line against before the node starts; a test
        checks it against what each node really declares.
        """
        names = {prefix + row.name for settings, prefix in cls.SETTINGS
                 for row in schema.settings(settings)}
        return names | set(cls.EXTRA_PARAMETERS) | set(ROS_PARAMETERS)

    def __init__(self, name, **kwargs):
        if kwargs.get("cli_args"):
            kwargs["cli_args"] = overrides.float_lists(kwargs["cli_args"], _FLOAT_LISTS_DIR)
        super().__init__(name, **kwargs)
        self._given_argv = (list(_global_argv) if kwargs.get("use_global_arguments", True)
                            else []) + list(kwargs.get("cli_args") or [])
        self._checked = False
        self.ended = None
        self.done = False
        self.failure = None
        self._counted = []
        self._live = None

    def create_publisher(self, *args, **kwargs):
        """Create a publisher, once the overrides are checked (check_overrides)."""
        self._check_before_use()
        return super().create_publisher(*args, **kwargs)

    def create_subscription(self, *args, **kwargs):
        """Create a subscription, once the overrides are checked (check_overrides)."""
        self._check_before_use()
        return super().create_subscription(*args, **kwargs)

    def _check_before_use(self):
        # rclpy's own publishers and services are created before SuiteNode sets _checked
        if getattr(self, "_checked", True) is False:
            self.check_overrides()

    def check_overrides(self):
        """Refuse an override naming no parameter of this node (ParameterError, one line).

        Runs when the node creates its first publisher or subscription (its parameters are
        declared by then, and it has neither said it is ready nor touched a topic) and,
        for a node that has none, once it is constructed. Names from a wildcard section
        this node lacks are logged, not refused: they are for the other nodes.
        """
        if self._checked:
            return
        self._checked = True
        declared = set(self._parameters)
        # rclpy keeps the overrides of the node (params files, -p, parameter_overrides)
        # in this attribute; it has no public accessor
        given = set(getattr(self, "_parameter_overrides", {}))
        unknown = sorted(given - declared)
        if not unknown:
            return
        where, wild = overrides.origins(self._given_argv, self.get_name())
        for name in unknown:
            if name not in wild:
                raise ParameterError(overrides.unknown_parameter(name, declared,
                                                                 where.get(name)))
        self.get_logger().info(f"not parameters of this node, left to the others (wildcard "
                               f"section): {', '.join(unknown)}")

    def record_parameters(self):
        """Write the effective parameters to $DPS_PARAMETERS_DIR/<node>.yaml (when it is set)."""
        folder = os.environ.get(PARAMETERS_DIR_ENV)
        if not folder:
            return
        values = {name: _params.plain(self.get_parameter(name).value)
                  for name in sorted(self._parameters)}
        stem = self.get_fully_qualified_name().strip("/").replace("/", ".")
        path = Path(folder) / f"{stem}.yaml"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(yamlio.dump({"node": self.get_fully_qualified_name(),
                                     "parameters": values}, flat_lists=True))

    # -- the contract
    @property
    def done(self):
        """True once the node has ended its work (``finish()``, ``fail()``, or its own code)."""
        return self.__dict__.get("_done", False)

    @done.setter
    def done(self, value):
        self._done = bool(value)
        ended = self.__dict__.get("ended")
        if self._done and ended is not None and not ended.done():
            ended.set_result(self.get_name())   # wakes run_nodes' spin

    def finish(self):
        """End the node's work normally."""
        self.done = True

    def fail(self, reason):
        """End the run with an error (one line; the first reason given wins)."""
        if self.failure is None:
            self.failure = " ".join(str(reason).split())
            self.get_logger().error(self.failure)
        self.done = True

    def stamp_ok(self, msg, what):
        """Return True when msg's step and header stamp agree with this node's dt (s).

        Otherwise fail the run with one line naming ``what`` (the topic) and both values
        (dps_common.stamps.check_step_stamp) and return False.
        """
        error = check_step_stamp(msg.step, msg.header.stamp.sec, msg.header.stamp.nanosec,
                                 self.dt)
        if error:
            self.fail(f"{what} {error}")
            return False
        return True

    def request_stop(self):
        """End the node's work because the run is ending (a Ctrl-C, or another node ended).

        Nodes that must drain first (the recorder) override it; a second call ends at once.
        """
        self.finish()

    def close(self):
        """Wait for the readers' acknowledgments, then log what this node published.

        Every counted (reliable) publisher waits until its matched readers have acknowledged
        what it sent, at most ACK_WAIT_S in all: a reader that lags behind (a recorder or a
        user's node on a loaded machine) would otherwise lose the last messages when this
        process ends. Skipped after a Ctrl-C/SIGTERM shut the context down.
        """
        if self.context.ok():
            from rclpy.duration import Duration
            deadline = time.monotonic() + ACK_WAIT_S
            for p in self._counted:
                left = deadline - time.monotonic()
                if left <= 0 or not p.publisher.wait_for_all_acked(Duration(seconds=left)):
                    break
        if self._counted:
            counts = {p.publisher.topic_name: p.count for p in self._counted}
            say(self, f"published: {counts}")

    # -- helpers every node uses
    def counted_publisher(self, msg_type, topic, qos):
        """Create a CountingPublisher whose count close() logs."""
        pub = CountingPublisher(self.create_publisher(msg_type, topic, qos))
        self._counted.append(pub)
        return pub

    def declare_faults(self, example):
        """Declare the read-only string-array parameter ``faults``; return the parsed Faults.

        One 'key=value ...' string per fault (dps_common.faults; ``example`` shows one in
        the description). ``self.fault_text`` keeps the entries for error messages; a bad
        entry is a ParameterError naming the parameter and its value.
        """
        from rcl_interfaces.msg import ParameterDescriptor, ParameterType

        desc = ParameterDescriptor(
            name="faults", type=ParameterType.PARAMETER_STRING_ARRAY, read_only=True,
            description="faults of the run, one 'key=value ...' string each (dps_common."
                        f"faults), e.g. '{example}'")
        value = self.declare_parameter("faults", [""], desc).value
        entries = [v for v in (value or []) if str(v).strip()]
        self.fault_text = repr(entries)
        try:
            return faults.faults_from_list(entries)
        except ValueError as exc:
            raise ParameterError(f"parameter 'faults' = {entries!r}: "
                                 f"{' '.join(str(exc).split())}") from None

    def declare_settings(self, cls, prefix="", apply=None, check=None):
        """Declare the ROS parameters of settings class ``cls``; return the validated instance.

        The parameters are declared through dps_common.params. With ``apply``, its live fields
        may be set while the node runs: ``check(new)`` may refuse, ``apply(new)`` takes the new
        instance; the other fields are read-only.
        """
        value = _params.declare_settings(self, cls, prefix)
        if apply is not None:
            if self._live is None:
                self._live = _params.LiveSettings(self)
            box = [value]

            def current():
                return box[0]

            def take(new):
                box[0] = new
                apply(new)
            self._live.bind(prefix, cls, current, take, check)
        return value


def make_executor(context=None, kind=None):
    """Return the executor the suite's nodes (and the benchmark floor) spin.

    rclpy's EventsExecutor (a C++ event queue: far less per-callback overhead than rebuilding a
    wait set each spin_once), or the SingleThreadedExecutor for kind="single" or
    DPS_EXECUTOR=single.
    """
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
    """Create and spin ``node_class(**kwargs)`` (a SuiteNode) until shutdown or until ``done``.

    Exit codes: 0 on a normal end or Ctrl-C/SIGTERM, 1 when the node failed (``fail()``,
    RunFailed or an unexpected exception), 2 for a bad parameter or argument.
    """
    return run_nodes([(name, lambda: node_class(**kwargs))], name, args)


def _rcl_text(exc):
    """One line of an rcl error, without its source locations."""
    return re.sub(r",? at /\S+:\d+", "", " ".join(str(exc).split()))


def _init(argv):
    """rclpy.init with ``argv`` (mixed int/float lists made float lists); None or a problem.

    The params files and -p rules are checked first, so that a missing file or a rule
    without ``:=`` is one line (rcl would log an error of its own before raising).
    """
    global _global_argv
    rules, files = overrides.ros_arguments(argv)
    for f in files:
        try:
            overrides.load_params_file(f)
        except overrides.OverrideError as exc:
            return f"--params-file {exc}"
    for name, value in rules:
        if value is None:
            return f"-p '{name}': expected NAME:=VALUE"
    _global_argv = overrides.float_lists(argv, _FLOAT_LISTS_DIR)
    try:
        rclpy.init(args=_global_argv)
    except RCLError as exc:
        return _rcl_text(exc)
    return None


def run_nodes(factories, name, args=None, kind=None):
    """Create the nodes (``factories``: (label, callable returning a SuiteNode)) and spin them.

    One process, one executor (the SingleThreadedExecutor if any node asks for it, else
    ``make_executor``'s, or ``kind``). The run ends once every node is done: when the first one
    ends, normally or with ``fail()``, every other node is asked to ``request_stop()`` (what a
    supervisor's SIGINT asks of a node in its own process). With several nodes a Ctrl-C or
    SIGTERM asks every node to stop (the recorder drains) and a second one ends at once.
    Exit codes as ``run``; with several nodes the error line names the node (its label while it
    is being created, then its ROS name) that failed first.
    """
    def on_sigterm(signum, frame):
        raise KeyboardInterrupt

    # SIGTERM takes the same clean path as Ctrl-C (rclpy chains to this handler).
    signal.signal(signal.SIGTERM, on_sigterm)
    problem = _init(args if args is not None else sys.argv)
    if problem:
        print(f"{name}: {problem}", file=sys.stderr, flush=True)
        return 2
    nodes = []
    code, error, who = 0, None, name
    try:
        for label, make in factories:
            if len(factories) > 1:
                who = label
            node = make()
            if not isinstance(node, SuiteNode):
                raise TypeError(f"{type(node).__name__} is not a SuiteNode")
            node.check_overrides()      # a node without publishers: not checked yet
            nodes.append(node)
            node.record_parameters()
        who = name
        if kind is None and any(n.executor_kind == "single" for n in nodes):
            kind = "single"
        executor = make_executor(kind=kind or (nodes[0].executor_kind if nodes else None))
        for node in nodes:
            executor.add_node(node)
        signals = []
        if len(nodes) > 1:
            def on_signal(signum, frame):
                signals.append(signum)
                for n in nodes:
                    if not n.done:
                        n.request_stop()
            signal.signal(signal.SIGINT, on_signal)
            signal.signal(signal.SIGTERM, on_signal)
        stopping, ended = False, Future()
        for node in nodes:
            node.ended = ended
            if node.done:
                ended.set_result(node.get_name())
        while rclpy.ok() and not all(n.done for n in nodes):
            # until the first node ends, no Python between callbacks (about 8 us per
            # callback less than a spin_once loop); then spin_once while the others stop
            if stopping:
                executor.spin_once(timeout_sec=0.5)
            else:
                executor.spin_until_future_complete(ended, timeout_sec=0.5)
            if not stopping and any(n.done for n in nodes):
                stopping = True
                for n in nodes:
                    if not n.done:
                        n.request_stop()
        failed = next((n for n in nodes if n.failure), None)
        if failed is not None:
            if len(nodes) > 1:
                who = failed.get_name()
            raise RunFailed(failed.failure)
    except ParameterError as exc:
        code, error = 2, str(exc)
    except RCLError as exc:      # a node's own command line (composed) rcl cannot parse
        code, error = 2, _rcl_text(exc)
    except RunFailed as exc:
        code, error = 1, str(exc)
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 0
    except Exception as exc:  # noqa: BLE001
        if nodes and not nodes[0].context.ok():
            code = 0  # a callback raced the Ctrl-C/SIGTERM shutdown (publisher gone)
        else:
            code, error = 1, (f"unexpected error: {type(exc).__name__}: "
                              f"{' '.join(str(exc).split())}")
    finally:
        # A second Ctrl-C/SIGTERM must not cut the cleanup (e.g. a bag being closed) short.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        for node in nodes:
            node.close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
        shutil.rmtree(_FLOAT_LISTS_DIR, ignore_errors=True)
    if error is not None:
        # last, so it is the line a supervisor (scripts/run_case.sh) shows
        print(f"{who}: {error}", file=sys.stderr, flush=True)
    return code
