"""run_case: one case study through ROS 2, recorded, scored and plotted (scripts/run_case.sh).

    run_case [OPTIONS]        (the options: dps_tools.run_case_args)

Starts recorder_node, the controller, waypoint_node and plant_node as separate processes
(no ros2 launch; ``--composed``: one ``composed`` process holding them all), plus the
stages the options ask for (sensor_node and observer_node with ``--observer``,
thrust_allocator with ``--thrusters`` and on case 3, foxglove_node with ``--live``:
dps_tools.live; with ``--redundant`` and on case 4 two controllers of the law and the
command_selector: dps_tools.pair, a member whose process ends is restarted and rejoins),
each logging to DIR/logs/. Readiness comes from the ROS graph, progress from a best-effort
/clock subscription; when the plant ends the others are stopped and the bag is scored
(metrics.json, metrics.md, figures; case 4 also ``changeover``). ``--controller external``
waits for a node of yours to publish ``tau``. A node that exits early is named with its
exit status and the simulated time (exit 1), Ctrl-C keeps a complete bag (exit 130);
either way the partial run is scored. Bad arguments: one line, exit 2. Every option, and
what a run directory holds: docs/running.md; the live view: docs/live.md; the pair:
docs/redundancy.md.
"""
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

from dps_bag.metadata import complete_mcap_files
from dps_bag.reindex import reindex
from dps_bag.salvage import describe
from dps_common import faults as faultlib
from dps_common import stamps
from dps_common.cli import UsageError, command_line, positive_number, repo_dir
from dps_common.faults import after_end, format_fault
from dps_common.sensing import SENSORS
from dps_common.thrusters import load_layout
from dps_common.topics import ODOM, SELECTOR_STATUS, SUITE_TOPICS, WRENCH, subscription_qos
from dps_control.controllers import CONTROLLERS
from dps_control.paths import case_duration
from dps_eval import score
from dps_loop.scenario import scenario
from dps_msgs.msg import SelectorStatus
from dps_tools.pair import PairWatch, pair_commands, selector_command

from dps_tools import live, run_record
from dps_tools.run_case_args import EXTERNAL, build_parser
from dps_tools.run_check import check_run

NAME = "run_case"
POLL_S = 0.2          # supervisor loop period (wall time)
READY_TIMEOUT_S = 120.0
EXTERNAL_TIMEOUT_S = 600.0    # how long the run waits for it to publish tau (wall time)
TAU_TOPIC = "/tau"
STOP_GRACE_S = 15.0   # after SIGINT, before SIGKILL
END_GRACE_S = 60.0    # a node ended cleanly: how long the plant may take to end too


def parse_args(argv):
    """Command line -> namespace; UsageError (one line) on bad input."""
    args = build_parser().parse_args(argv)
    live.check(args)
    if args.case not in ("1", "2", "3", "4"):
        raise UsageError(f"--case '{args.case}': must be 1, 2, 3 or 4")
    args.case = int(args.case)
    args.redundant = args.redundant or args.case == 4
    if args.case not in (3, 4) and args.fail_at is not None:
        raise UsageError("--fail-at is an option of --case 3 and 4")
    if args.fail_at is not None and args.faults is not None:
        raise UsageError("--fail-at and --faults: give one (--faults replaces case 3's "
                         "failure)")
    if args.fail_at is not None:
        try:
            args.fail_at = float(args.fail_at)
        except ValueError:
            raise UsageError(f"--fail-at '{args.fail_at}': must be a number of seconds "
                             f">= 0") from None
        if not (math.isfinite(args.fail_at) and args.fail_at >= 0):
            raise UsageError(f"--fail-at '{args.fail_at:g}': must be a number of seconds >= 0")
    args.actuation = "thrusters" if args.case in (3, 4) or args.thrusters is not None else \
        "generalized"
    if args.thrusters:
        if not Path(args.thrusters).is_file():
            raise UsageError(f"--thrusters '{args.thrusters}': no such file")
        args.thrusters = str(Path(args.thrusters).resolve())
    else:
        args.thrusters = None
    args.faults = _faults(args)
    args.faults_text = "; ".join(format_fault(f) for f in args.faults or ())
    if args.controller not in (*CONTROLLERS, EXTERNAL):
        raise UsageError(f"--controller '{args.controller}': must be one of "
                         f"{', '.join(CONTROLLERS)} or {EXTERNAL} (your own node)")
    if args.controller == EXTERNAL and args.composed:
        raise UsageError("--composed with --controller external: your controller is a process "
                         "of its own, so the run's nodes are too (leave out --composed)")
    if args.controller == EXTERNAL and args.redundant:
        raise UsageError("--redundant with --controller external: the pair is two controllers "
                         "of the suite's laws (leave out --redundant)")
    if not args.seed.isdigit():
        raise UsageError(f"--seed '{args.seed}': must be a non-negative integer")
    args.seed = int(args.seed)
    args.duration = (positive_number(args.duration, "--duration") if args.duration is not None
                     else float(case_duration(f"case{args.case}")))
    _check_fault_times(args)
    args.rate = positive_number(args.realtime, "--realtime") if args.realtime is not None else None
    if args.uncertainty is not None:
        try:
            u = float(args.uncertainty)
        except ValueError:
            u = math.nan
        if not 0.0 <= u <= 0.9:
            raise UsageError(f"--uncertainty '{args.uncertainty}': must be a number in "
                             "[0, 0.9]")
        args.uncertainty = u
    if args.params is not None:
        if not Path(args.params).is_file():
            raise UsageError(f"--params '{args.params}': no such file")
        args.params = str(Path(args.params).resolve())
    return args


def _check_fault_times(args):
    """Refuse a --fail-at or --faults time at or after the run's end: it would never act.

    Case 3's own failure (1800 s) in a run cut short by --duration is the user's choice and
    stays allowed.
    """
    if args.fail_at is not None and args.fail_at >= args.duration:
        raise UsageError(f"--fail-at '{args.fail_at:g}': at or after the end of the run "
                         f"({args.duration:g} s), the failure would never happen")
    late = after_end(args.faults or (), args.duration)
    if late is not None:
        raise UsageError(f"--faults '{format_fault(late)}': time_s at or after the end of "
                         f"the run ({args.duration:g} s), the fault would never happen")


def _faults(args):
    """Return the Faults of ``--faults`` (None when not given), checked against the stages."""
    if args.faults is None:
        return None
    specs = [part.strip() for part in args.faults.split(";") if part.strip()]
    try:
        faults = faultlib.faults_from_list(specs, "--faults")
    except faultlib.FaultError as exc:
        raise UsageError(" ".join(str(exc).split())) from None
    for f in faults:
        if f.thruster is not None and args.actuation != "thrusters":
            raise UsageError(f"--faults '{faultlib.format_fault(f)}': a thruster fault needs "
                             f"thrusters in the loop (--thrusters or --case 3)")
        if f.sensor is not None and not args.observer:
            raise UsageError(f"--faults '{faultlib.format_fault(f)}': a sensor fault needs "
                             f"the sensors in the loop (--observer)")
        if f.controller is not None and not args.redundant:
            raise UsageError(f"--faults '{faultlib.format_fault(f)}': a controller fault "
                             f"needs the redundant pair (--redundant or --case 4)")
    try:
        if args.actuation == "thrusters":
            faultlib.check_targets(faults, thrusters=load_layout(args.thrusters or "").m)
        faultlib.check_targets(faults, sensors=SENSORS, controllers=faultlib.PAIR)
    except ValueError as exc:
        raise UsageError(f"--faults: {' '.join(str(exc).split())}") from None
    return faults


def executable(package, name):
    """Path of an installed executable (the standard layout `ros2 run` uses)."""
    from ament_index_python.packages import get_package_prefix
    return str(Path(get_package_prefix(package)) / "lib" / package / name)


def thruster_setup(args):
    """Thrusters in the loop: (scenario, plant_node parameters, layout parameters) for args.

    Case 3 fails its worst thruster, case 4 crashes controller a, at ``--fail-at`` (default
    1800 s) unless ``--faults`` gives the faults; cases 1 and 2 (``--thrusters``) run with
    ``--faults`` or none.
    """
    changes = {"thrusters_file": args.thrusters or "", "actuation": "thrusters"}
    if args.faults is not None:
        changes["faults"] = args.faults
    sc = scenario(args.case, **changes)
    if args.fail_at is not None:
        sc = replace(sc, faults=tuple(replace(f, time_s=args.fail_at) for f in sc.faults))
    layout = ["-p", f"thrusters_file:={args.thrusters}"] if args.thrusters else []
    eta0 = ",".join(f"{float(v)!r}" for v in sc.initial_eta)
    plant = ["-p", "actuation:=thrusters", "-p", f"initial_eta:=[{eta0}]",
             *_fault_parameter(sc.faults, "thruster"), *layout]
    return sc, plant, layout


def _fault_parameter(faults, kind):
    """Return the ``-p faults:=[...]`` arguments of the ``kind`` ("thruster", "sensor") faults."""
    mine = [f for f in faults if f.target[0] == kind]
    return ["-p", "faults:=[" + ",".join(f"'{format_fault(f)}'" for f in mine) + "]"] \
        if mine else []


def observer_commands(commands, args, ros, executable, faults=()):
    """Node commands of run_case with sensors and observer in the loop (``--observer``).

    Adds sensor_node (seeded with the run's seed, answering every state; ``faults``: its
    ``-p faults:=[...]`` arguments, the sensor dropouts of the run) and observer_node
    before the plant, and remaps the controller's ``state`` to ``state_estimate``. The plant
    still waits for three subscribers of ``state``: the recorder, the waypoint node and the
    sensor node.
    """
    out = []
    for label, name, cmd in commands:
        if label == "controller":
            cmd = [*cmd, "-r", "state:=state_estimate"]
        if label == "plant":
            out.append(("sensors", "sensor_node",
                        [executable("dps_sim", "sensor_node"), *ros,
                         "-p", f"seed:={args.seed}", *faults]))
            out.append(("observer", "observer_node",
                        [executable("dps_control", "observer_node"), *ros]))
        out.append((label, name, cmd))
    return out


def lean_arguments():
    """Per node, the extra arguments of a lean run: the mirrors odom and tau_wrench left out.

    {"plant": odom_every:=0, "controller": wrench_every:=0, "recorder": every suite topic
    but the two}; also what bench/bench_loop.py runs its lean variants with.
    """
    kept = ", ".join(f'"{t}"' for t in SUITE_TOPICS if t not in (ODOM, WRENCH))
    return {"plant": ["-p", "odom_every:=0"], "controller": ["-p", "wrench_every:=0"],
            "recorder": ["-p", f"topics:=[{kept}]"]}


def node_commands(args, out):
    """[(label, ROS node name, command)] of the run, in start order (the plant last)."""
    ros = ["--ros-args", "--log-level", "info"]
    if args.params:
        ros += ["--params-file", args.params]
    mode = "realtime" if args.rate else "lockstep"
    # the bag's custom_data: what the run is
    tags = [f"case={args.case}", f"controller={args.controller}", f"seed={args.seed}",
            f"mode={mode}"] + (["raw_steps=true"] if args.raw_steps else []) \
        + (["observer=true"] if args.observer else [])
    uncertainty = args.uncertainty
    if uncertainty is None:
        uncertainty = 0.2 if args.case == 2 else 0.0
    ctrl = f"{args.controller}_node"
    plant_extra, ctrl_extra, alloc = [], [], []
    faults = args.faults or ()
    if args.actuation == "thrusters":
        sc, plant_extra, layout = thruster_setup(args)
        faults = sc.faults
        ctrl_extra = ["-p", "actuation:=thrusters"]
        alloc = [("allocator", "thrust_allocator",
                  [executable("dps_control", "thrust_allocator"), *ros, *layout])]
        tags.append("actuation=thrusters")
    if faults:
        tags.append("faults=" + "; ".join(map(format_fault, faults)))
    if args.redundant:
        tags.append("redundant=true")
    recorded = []
    if args.lean:
        lean = lean_arguments()
        tags.append("lean=true")
        plant_extra += lean["plant"]
        ctrl_extra += lean["controller"]
        recorded = lean["recorder"]
    # the plant starts once `state` has these readers: recorder, waypoint, controller (or
    # the sensors, the controller reading state_estimate), or both members and the selector
    subscribers = 5 if args.redundant and not args.observer else 3
    nodes = [
        ("recorder", "recorder_node",
         [executable("dps_tools", "recorder_node"), *ros, "-p", f"output:={out / 'bag'}",
          "-p", f"custom_data:=[{', '.join(tags)}]", *recorded]),
        ("controller", ctrl,
         [executable("dps_control", ctrl), *ros, "-p", f"controller:={args.controller}",
          *ctrl_extra]),
        ("waypoint", "waypoint_node",
         # raw_steps only when asked: a --params file may set it too, and -p would override
         [executable("dps_control", "waypoint_node"), *ros, "-p", f"path:=case{args.case}",
          *(["-p", "raw_steps:=true"] if args.raw_steps else [])]),
        ("plant", "plant_node",
         [executable("dps_sim", "plant_node"), *ros, "-p", f"mode:={mode}",
          "-p", f"rate:={args.rate or 1.0}", "-p", f"seed:={args.seed}",
          "-p", f"duration_s:={args.duration}", "-p", f"uncertainty:={uncertainty}",
          "-p", f"wait_for_subscribers:={subscribers}", *plant_extra]),
    ]
    if args.controller == EXTERNAL:           # the user starts it
        nodes = [n for n in nodes if n[0] != "controller"]
    if args.redundant:                         # the pair and its selector instead
        nodes = (nodes[:1] + pair_commands(nodes[1][2], ctrl, args, faults, out)
                 + [selector_command(executable, ros, args, args.lean)] + nodes[2:])
    commands = nodes[:-1] + alloc + nodes[-1:]
    if args.observer:
        commands = observer_commands(commands, args, ros, executable,
                                     _fault_parameter(faults, "sensor"))
    return live.with_viewer(commands, args, ros, executable)


def process_commands(args, out):
    """[(label, ROS node names, command)] of the run's processes, the plant's last.

    One process per node, or with ``args.composed`` one ``composed`` process holding them all
    (each node keeps its own command line after ``--node <executable>``).
    """
    nodes = node_commands(args, out)
    if not args.composed:
        return [(label, (name,), cmd) for label, name, cmd in nodes]
    cmd = [executable("dps_tools", "composed")]
    for _, _, node_cmd in nodes:
        cmd += ["--node", Path(node_cmd[0]).name, *node_cmd[1:]]
    return [("composed", tuple(name for _, name, _ in nodes), cmd)]


def _exit_text(code):
    return f"signal {-code}" if code < 0 else f"code {code}"


def _last_error(log, node_names):
    """Return the '<node>: <error>' line one of ``node_names`` printed last on failure, or ''."""
    try:
        lines = [ln.strip() for ln in Path(log).read_text(errors="replace").splitlines()
                 if ln.strip()]
    except OSError:
        return ""
    for line in reversed(lines[-20:]):
        if any(line.startswith(f"{name}: ") for name in node_names):
            return line
    return ""


class Supervisor:
    """Starts and watches the node processes of one run (see the module docstring)."""

    def __init__(self, args, out):
        self.args, self.out = args, out
        self.procs = []          # (label, ROS node names, Popen, log path)
        self.interrupted = False
        self.held = None         # external controller: the plant, started once it is in
        self.sim_t = 0.0
        self.ros = None
        self.commands = {}       # label -> command (a restarted pair member's changes)
        self.pair = PairWatch(self, lambda text: print(f"{NAME}: {text}", flush=True)) \
            if args.redundant and not args.composed else None

    # -- processes
    def start_all(self, hold_plant=False):
        """Start every node process (each in its own log); ``hold_plant``: all but the plant."""
        commands = process_commands(self.args, self.out)
        self.held = commands[-1] if hold_plant else None
        for label, node_names, cmd in commands[:-1] if hold_plant else commands:
            self._start(label, node_names, cmd)

    def _start(self, label, node_names, cmd, append=False):
        log = self.out / "logs" / f"{label}.log"
        self.commands[label] = cmd
        with open(log, "ab" if append else "wb") as handle:
            proc = subprocess.Popen(cmd, stdout=handle, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL,
                                    env=run_record.node_environment(self.out))
        self.procs.append((label, node_names, proc, log))

    def recorder_takes_tau(self):
        """Return True once the recorder's tau subscription suits every tau publisher.

        The recorder asks for transient local first and re-subscribes volatile (best effort)
        when a publisher does not offer it (recorder_node); a user's default-QoS controller is
        such a publisher, so the plant starts only after the switch, and nothing is lost.
        """
        from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
        pubs = self.ros.get_publishers_info_by_topic(TAU_TOPIC)
        subs = [i for i in self.ros.get_subscriptions_info_by_topic(TAU_TOPIC)
                if i.node_name == "recorder_node"]
        if not pubs or not subs:
            return False
        volatile = any(p.qos_profile.durability != DurabilityPolicy.TRANSIENT_LOCAL for p in pubs)
        best_effort = any(p.qos_profile.reliability != ReliabilityPolicy.RELIABLE for p in pubs)
        return any((not volatile or q.durability == DurabilityPolicy.VOLATILE)
                   and (not best_effort or q.reliability == ReliabilityPolicy.BEST_EFFORT)
                   for q in (i.qos_profile for i in subs))

    def release_plant(self):
        """Start the held plant once the recorder takes the external controller's tau."""
        deadline = time.monotonic() + READY_TIMEOUT_S
        while not self.recorder_takes_tau():
            if self.interrupted or self.dead() is not None:
                return
            if time.monotonic() > deadline:
                raise RuntimeError(f"the recorder did not subscribe to your controller's tau "
                                   f"within {READY_TIMEOUT_S:g} s")
            self.spin(POLL_S)
        self._start(*self.held)
        self.held = None

    def stop_all(self, wait_first=0.0):
        """SIGINT every live node (the recorder closes its bag), SIGKILL after a grace.

        ``wait_first``: give the nodes this long to end by themselves first (a Ctrl-C in a terminal
        reaches them too; a second SIGINT would cut the recorder's drain short).
        """
        deadline = time.monotonic() + wait_first
        while time.monotonic() < deadline and any(p.poll() is None for _, _, p, _ in
                                                   self.procs):
            time.sleep(0.05)
        for _, _, proc, _ in self.procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + STOP_GRACE_S
        for _, _, proc, _ in self.procs:
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()

    # -- the graph and the clock
    def open_ros(self):
        """Open the supervisor's own node: graph queries and a best-effort /clock reader."""
        import rclpy
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions
        from rosgraph_msgs.msg import Clock
        self.context = rclpy.Context()
        rclpy.init(context=self.context, args=[],
                   signal_handler_options=SignalHandlerOptions.NO)
        self.ros = rclpy.create_node("run_case_supervisor", context=self.context,
                                     start_parameter_services=False)
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)

        def on_clock(msg):
            self.sim_t = stamps.seconds(msg.clock.sec, msg.clock.nanosec)
        self.ros.create_subscription(Clock, "/clock", on_clock, qos)
        if self.pair is not None:           # the selector's word on the members
            self.ros.create_subscription(SelectorStatus, "/" + SELECTOR_STATUS,
                                         self.pair.on_status, subscription_qos())
        from rclpy.executors import SingleThreadedExecutor
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.ros)

    def close_ros(self):
        """Destroy the supervisor's node."""
        import rclpy
        if self.ros is not None:
            self.executor.shutdown()
            self.ros.destroy_node()
            rclpy.shutdown(context=self.context)
            self.ros = None

    def spin(self, seconds):
        """Spin the supervisor's node for about ``seconds`` (clock samples, graph)."""
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            self.executor.spin_once(timeout_sec=min(left, 0.05))

    def missing_nodes(self):
        """Node names of the run not (yet) in the ROS graph (and, external: 'your controller')."""
        graph = self.ros.get_node_names_and_namespaces()
        present = {name for name, _ in graph} | {f"{ns.rstrip('/')}/{name}"
                                                 for name, ns in graph}
        missing = [n for _, names, _, _ in self.procs for n in names if n not in present]
        if self.args.controller == EXTERNAL and self.ros.count_publishers(TAU_TOPIC) == 0:
            missing.append(f"your controller (a node publishing {TAU_TOPIC[1:]})")
        return missing

    def dead(self):
        """(label, node names, exit code, log) of the first process that has exited, or None.

        A pair member the PairWatch gave up on (with the other one running) is not counted.
        """
        for label, node_names, proc, log in self.procs:
            if self.pair is not None and self.pair.pending(label):
                continue
            if proc.poll() is not None:
                return label, node_names, proc.returncode, log
        return None

    # -- the run
    def wait_ready(self, announce=True):
        """Until every node is in the graph; None, or the first node that exited with an error.

        (A node that exited cleanly is left to follow().) ``announce``: say so when they are.
        """
        wait = EXTERNAL_TIMEOUT_S if self.args.controller == EXTERNAL else READY_TIMEOUT_S
        deadline = time.monotonic() + wait
        shown = None
        while time.monotonic() < deadline and not self.interrupted:
            gone = self.dead()
            if gone is not None:
                # a clean exit goes to follow(), which knows the run's end: on a loaded
                # machine a short run can be over before every node was seen in the graph
                return None if gone[2] == 0 else gone
            missing = self.missing_nodes()
            if not missing:
                if announce:
                    print(f"{NAME}: every node is up (ROS graph); running", flush=True)
                return None
            if missing != shown and time.monotonic() > deadline - wait + 5:
                print(f"{NAME}: waiting for {', '.join(missing)} to join the ROS graph",
                      flush=True)
                shown = missing
            self.spin(POLL_S)
        if not self.interrupted:
            raise RuntimeError(f"nodes {', '.join(self.missing_nodes())} did not join the ROS "
                               f"graph within {wait:g} s")
        return None

    def follow(self, t0):
        """Show progress until the plant ends (None) or another node exits (its entry)."""
        duration = self.args.duration
        every = max(1.0, duration / 20.0)
        next_show = every
        label, names, plant, log = self.procs[-1]
        while not self.interrupted:
            if plant.poll() is not None:
                return None if plant.returncode == 0 else (label, names, plant.returncode,
                                                           log)
            if self.pair is not None:
                lost = self.pair.check()
                if lost is not None:
                    return lost
            gone = self.dead()
            if gone is not None and gone[2] == 0:
                # a node that ended cleanly: the run's end can reach it before the plant's
                # own exit is seen (a loaded machine); only a plant that then keeps running
                # makes it a failure
                try:
                    plant.wait(timeout=END_GRACE_S)
                except subprocess.TimeoutExpired:
                    return gone
                continue
            if gone is not None:
                return gone
            self.spin(POLL_S)
            if self.sim_t >= next_show:
                wall = time.monotonic() - t0
                frac = min(1.0, self.sim_t / duration)
                eta = wall * (1.0 - frac) / frac if frac > 0 else float("nan")
                print(f"{NAME}: t = {self.sim_t:.0f} s of {duration:.0f} s "
                      f"({100 * frac:.1f} %), wall {wall:.0f} s, ETA {eta:.0f} s", flush=True)
                next_show = (math.floor(self.sim_t / every) + 1) * every
        return None


def salvage_bag(bag):
    """Salvage the cut .mcap files of a bag and rebuild its metadata.yaml (dps_bag.reindex)."""
    if not bag.is_dir() or not complete_mcap_files(bag)[1]:
        return
    try:
        _, _, reports = reindex(bag)
    except (ValueError, OSError) as exc:
        print(f"{NAME}: cannot salvage the bag: {' '.join(str(exc).split())}",
              file=sys.stderr, flush=True)
        return
    for report in reports:
        print(f"{NAME}: {describe(report)}", file=sys.stderr, flush=True)


def _score(args, out, wall, partial):
    """Score the bag into out/ (metrics.json, metrics.md, figures); print the table.

    A run too short for any waypoint step to be scored prints why instead (one line).
    """
    try:
        metrics, table = score.score_bag(out / "bag", out, args.case, args.controller,
                                         args.seed, wall_time_s=round(wall, 3),
                                         partial=partial, thrusters_file=args.thrusters)
    except (ValueError, OSError) as exc:
        print(f"{NAME}: cannot score the run: {' '.join(str(exc).split())}", file=sys.stderr)
        return False
    print(f"{NAME}: {table}" if metrics["unscored"] else table, flush=True)
    return True


def _run_dir(args, command):
    """Check the run's parameters, create its directory and run.yaml; return the directory.

    Everything is checked before anything is created: a refused run leaves nothing behind.
    """
    name = f"case{args.case}_{args.controller}_seed{args.seed}"
    stamp = time.strftime("%Y%m%d-%H%M%S")
    out = Path(args.out) if args.out else repo_dir() / "runs" / f"{name}_{stamp}"
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise UsageError(f"--out '{out}' exists and is not empty; choose another directory")
    notes = check_run(node_commands(args, out.resolve()), args.params)
    (out / "logs").mkdir(parents=True, exist_ok=True)
    out = out.resolve()
    run_record.start(out, command)
    for note in notes:
        print(f"{NAME}: {note}", flush=True)
    return out


def run(args, command="scripts/run_case.sh"):
    """Run one case; the exit code (0, 1, 130). ``command``: the one run.yaml records."""
    mode = f"realtime x{args.rate:g}" if args.rate else "lockstep"
    out = _run_dir(args, command)
    print(f"{NAME}: case {args.case}, controller {args.controller}, seed {args.seed}, {mode}"
          f"{', raw waypoint steps' if args.raw_steps else ''}"
          f"{', composed (one process)' if args.composed else ''}"
          f"{', sensors and observer' if args.observer else ''}"
          f"{', thrusters' if args.actuation == 'thrusters' else ''}"
          f"{f', faults: {args.faults_text}' if args.faults_text else ''}, "
          f"{args.duration:g} s simulated", flush=True)
    domain = os.environ.get('ROS_DOMAIN_ID', '0')
    print(f"{NAME}: output {out} (ROS_DOMAIN_ID={domain})", flush=True)
    if args.controller == EXTERNAL:
        state, remap = ("state_estimate", " --ros-args -r state:=state_estimate") \
            if args.observer else ("state", "")
        print(f"{NAME}: start your controller in this domain (it subscribes {state} and "
              f"reference and answers each state with tau), e.g. in another shell: export "
              f"ROS_DOMAIN_ID={domain}; . scripts/env.sh; python "
              f"examples/user_pd_controller.py{remap}", flush=True)

    if args.live:
        print(f"{NAME}: {live.banner(args)}", flush=True)
    sup = Supervisor(args, out)

    def on_signal(signum, frame):
        sup.interrupted = True
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    t0 = time.monotonic()
    failure = None
    try:
        sup.open_ros()
        external = args.controller == EXTERNAL
        sup.start_all(hold_plant=external)
        gone = sup.wait_ready(announce=not external)
        if external and gone is None and not sup.interrupted:
            sup.release_plant()
            gone = sup.wait_ready()
        if gone is None and not sup.interrupted:
            gone = sup.follow(t0)
        if gone is not None:
            label, node_names, code, log = gone
            failure = f"{label} exited ({_exit_text(code)}) at t = {sup.sim_t:.1f} s"
            detail = _last_error(log, node_names)
            if detail:
                failure += f": {detail}"
    except RuntimeError as exc:
        failure = str(exc)
    finally:
        if sup.interrupted:
            print(f"{NAME}: interrupted; stopping every node and closing the bag",
                  file=sys.stderr, flush=True)
        sup.close_ros()
        sup.stop_all(wait_first=5.0 if sup.interrupted else 0.0)
    wall = time.monotonic() - t0
    outcome = ("interrupted" if sup.interrupted and failure is None else
               f"failed: {failure}" if failure is not None else "finished")
    run_record.finish(out, [name for _, name, _ in node_commands(args, out)], outcome)
    if failure is None and not sup.interrupted:
        print(f"{NAME}: simulation done in {wall:.3f} s wall; scoring", flush=True)
        ok = _score(args, out, wall, partial=False)
        print(f"{NAME}: results in {out}", flush=True)
        return 0 if ok else 1
    # a failed or interrupted run: keep and score what was recorded (a recorder that was
    # killed left a cut split: salvage its complete chunks first)
    salvage_bag(out / "bag")
    if (out / "bag" / "metadata.yaml").is_file():
        _score(args, out, wall, partial=True)
        print(f"{NAME}: partial run kept in {out}", file=sys.stderr, flush=True)
    if failure is not None:
        print(f"{NAME}: {failure} (logs: {out / 'logs'})", file=sys.stderr, flush=True)
        return 1
    return 130


def main(argv=None):
    """Entry point (scripts/run_case.sh)."""
    try:
        argv = sys.argv[1:] if argv is None else list(argv)
        args = parse_args(argv)
        return run(args, command_line("scripts/run_case.sh", argv))
    except UsageError as exc:
        print(f"run_case.sh: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

