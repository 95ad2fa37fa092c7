"""The redundant controller pair over DDS: bumpless changeover and rejoin, bit for bit.

controller_a, controller_b (rafc_node in their namespaces), command_selector, waypoint_node
and plant_node in lockstep on case 1's seas. The first test crashes a at a known step (the
member's own fault ``crash``: it SIGKILLs itself on the state of step k, before answering),
so the changeover's step is exact; the second SIGKILLs the members from outside at whatever
point of their cycle the kill lands (the lockstep protocol makes the trajectory independent
of it, as long as the selector forwards the standby's answer of the step). Both compare every
recorded state with the in-memory core run of the same scenario and seed, which is the run
of one controller (tests/test_control_node.py shows the ROS loop of one controller equal to
it). A broken changeover (a step answered twice or not at all, the standby's state not the
online one's, a restarted controller starting from theta(0)) changes the states after the
kill.
"""
import os
import signal
import time

import numpy as np
import pytest
from rosutil import RosClient, executable, finish, fresh_domain, require_ros, start

SEED = 5


@pytest.fixture(scope="module", autouse=True)
def _ros():
    require_ros()


def member(name, *params):
    """Command of pair member ``name`` (rafc_node in controller_<name>)."""
    cmd = [executable("dps_control", "rafc_node"), "--ros-args", "-r",
           f"__ns:=/controller_{name}", "-r", "state:=/state", "-r", "reference:=/reference",
           "-p", f"pair_name:={name}", "-p", "wrench_every:=0"]
    for p in params:
        cmd += ["-p", p]
    return cmd


def others(duration_s):
    """Commands of the selector, the waypoint node and the plant (it waits for 5 readers).

    The selector's is run_case's lockstep command (pair.selector_command: its
    LOCKSTEP_DEADLINES): with the realtime 0.3 s a stalled process of a loaded machine can
    change over with no fault.
    """
    from types import SimpleNamespace

    from dps_tools.pair import selector_command
    lockstep = SimpleNamespace(observer=False, rate=None)
    return [selector_command(executable, ["--ros-args"], lockstep, False)[2],
            [executable("dps_control", "waypoint_node"), "--ros-args", "-p", "path:=case1"],
            [executable("dps_sim", "plant_node"), "--ros-args", "-p", f"seed:={SEED}",
             "-p", f"duration_s:={duration_s}", "-p", "wait_for_subscribers:=5"]]


class Watch:
    """The test's node: every state (transient local: the history too), tau, selector status."""

    def __init__(self, ros):
        from dps_common import topics
        from dps_msgs.msg import ControlForce, SelectorStatus, VesselState
        qos = topics.publisher_qos()
        self.states, self.taus, self.events = {}, {}, []
        ros.node.create_subscription(VesselState, "/state",
                                     lambda m: self.states.setdefault(m.step, m), qos)
        ros.node.create_subscription(ControlForce, "/tau",
                                     lambda m: self.taus.setdefault(m.step, m), qos)
        ros.node.create_subscription(SelectorStatus, "/selector/status", self.events.append,
                                     qos)
        self.ros = ros

    @property
    def step(self):
        return max(self.taus, default=-1)

    def until(self, predicate, procs, what, idle=120.0):
        """Spin until predicate(); fail when nothing progressed for ``idle`` s."""
        ok = self.ros.spin_while_progress(predicate, lambda: (len(self.states),
                                                              len(self.events)),
                                          idle_timeout=idle, procs=procs)
        assert ok, f"{what}: stuck at step {self.step}; events " + \
            str([(e.event, e.reason, e.online) for e in self.events])

    def changeovers(self):
        return [(e.subject, e.online, e.reason, e.step) for e in self.events
                if e.event == "changeover"]


def core_states(n):
    """eta, nu of states 0..n of the core run (one controller) of case 1, seed SEED."""
    from dps_loop.core import run_core
    from dps_loop.scenario import scenario
    core = run_core(scenario(1), "rafc", [SEED], n_steps=n)
    return core["eta"][0], core["nu"][0], core["tau"][0]


def assert_equal_to_core(watch, n):
    eta, nu, tau = core_states(n)
    got = [watch.states[k] for k in range(n + 1)]
    assert np.array_equal(np.array([m.eta for m in got]), eta), "not one controller's states"
    assert np.array_equal(np.array([m.nu for m in got]), nu)
    assert np.array_equal(np.array([watch.taus[k].tau for k in range(n)]), tau)


def stop(procs):
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    return [finish(p, grace=0) for p in procs]


def test_a_controller_crashing_at_step_k_is_a_changeover_at_k_and_changes_nothing():
    """Fault crash of a at time_s = 19.95 s: a dies on state 200; b's answer of 200 is used.

    The step of the changeover is checked exactly: it does not depend on when the test's node
    sees the messages (an outside kill's step does, so the second test checks only the
    trajectory after one).
    """
    n, k = 600, 200
    domain = fresh_domain()
    with RosClient(domain) as ros:
        watch = Watch(ros)
        a = start(member("a", "faults:=['time_s=19.95 controller=a mode=crash']"), domain)
        b = start(member("b"), domain)
        procs = [a, b] + [start(c, domain) for c in others(n * 0.1)]
        try:
            watch.until(lambda: watch.step >= n - 1 and len(watch.states) >= n + 1,
                        procs[2:], "the run")
            ros.spin_until(lambda: False, 1.0)
        finally:
            results = stop(procs)
    assert a.returncode == -signal.SIGKILL, results[0][2][-800:]
    assert f"fault: crash at step {k}" in results[0][2]
    assert results[-1][0] == 0, results[-1][2][-800:]
    assert_equal_to_core(watch, n)
    changes = watch.changeovers()
    assert len(changes) == 1 and changes[0][:2] == ("a", "b"), changes
    assert changes[0][2] in ("heartbeat", "missed"), changes
    assert changes[0][3] == k, f"changeover at step {changes[0][3]}, a crashed at {k}"
    assert not [e for e in watch.events if e.event == "diverged"]


def test_a_restarted_controller_rejoins_and_takes_over_with_no_jump():
    """Kill a, restart a (rejoin), kill b: the run goes on on a, equal to one controller's."""
    k1, lead = 150, 300
    domain = fresh_domain()
    with RosClient(domain) as ros:
        watch = Watch(ros)
        a, b = start(member("a"), domain), start(member("b"), domain)
        procs = [a, b] + [start(c, domain) for c in others(100000.0)]
        try:
            watch.until(lambda: watch.step >= k1, procs[2:], "before killing a")
            a.send_signal(signal.SIGKILL)
            watch.until(lambda: watch.changeovers(), procs[2:], "changeover to b")
            a2 = start(member("a", "rejoin:=true"), domain)
            procs.append(a2)
            watch.until(lambda: any(e.event == "standby_ready" and e.reason == "rejoined"
                                    for e in watch.events), procs[2:], "a rejoining")
            k2 = watch.step + 50
            watch.until(lambda: watch.step >= k2, procs[2:], "before killing b")
            b.send_signal(signal.SIGKILL)
            watch.until(lambda: len(watch.changeovers()) >= 2, procs[2:], "changeover to a")
            end = watch.step + lead
            watch.until(lambda: watch.step >= end, procs[2:], "a online")
            plant = procs[4]
            plant.send_signal(signal.SIGSTOP)       # the loop stops at some step
            ros.spin_until(lambda: False, 2.0)
            plant.send_signal(signal.SIGCONT)
        finally:
            results = stop(procs)
            out_a2 = results[-1][2]
    changes = watch.changeovers()
    assert [c[:2] for c in changes] == [("a", "b"), ("b", "a")], changes
    assert "rejoined: took the state of step" in out_a2
    assert not [e for e in watch.events if e.event == "diverged"]
    n = 0           # states 0..n and their taus 0..n-1 arrived
    while n + 1 in watch.states and n in watch.taus:
        n += 1
    assert n >= end
    assert_equal_to_core(watch, n)


def test_a_sigkilled_recorder_loses_about_a_second_of_states_and_reindex_keeps_the_rest(
        tmp_path):
    """SIGKILL the recorder mid-run; reindex salvages the cut split; count what is missing.

    Realtime at 5 x (50 states/s, so the recorder keeps up). Claimed bound: the messages
    received in the last reorder_window_s + chunk_interval_s + one 50 ms tick before the
    kill (1.3 s); checked with SLACK_S for the delivery to this test's node and scheduling.
    """
    import re

    from dps_bag import read_bag, verify
    from rosutil import run_once
    slack_s, claimed_s = 1.0, 1.3
    bag = tmp_path / "bag"
    domain = fresh_domain()
    with RosClient(domain) as ros:
        from dps_common import topics
        from dps_msgs.msg import VesselState
        arrived = {}
        ros.node.create_subscription(VesselState, "/state",
                                     lambda m: arrived.setdefault(m.step, time.monotonic()),
                                     topics.subscription_qos())
        rec = start([executable("dps_tools", "recorder_node"), "--ros-args",
                     "-p", f"output:={bag}"], domain)
        procs = [rec, start([executable("dps_control", "rafc_node")], domain),
                 start([executable("dps_control", "waypoint_node")], domain),
                 start([executable("dps_sim", "plant_node"), "--ros-args",
                        "-p", "mode:=realtime", "-p", "rate:=5.0", "-p", "duration_s:=600.0",
                        "-p", "wait_for_subscribers:=3"], domain)]
        try:
            ros.spin_while_progress(lambda: len(arrived) >= 800, lambda: len(arrived),
                                    procs=procs)
            rec.send_signal(signal.SIGKILL)
            killed = time.monotonic()
            ros.spin_until(lambda: False, 1.0)
        finally:
            stop(procs)
    assert rec.returncode == -signal.SIGKILL
    assert not (bag / "metadata.yaml").exists(), "killed inside its first split"
    rc, out, err = run_once([executable("dps_bag", "reindex"), str(bag)], domain)
    assert rc == 0, err
    m = re.search(r"salvaged bag_0.mcap: kept (\d+) messages, ([0-9.]+) s", out)
    assert m, out
    assert verify(bag)["problems"] == []
    steps = [msg.step for _, msg in read_bag(bag, ["state"])["/state"]]
    assert steps == list(range(len(steps))), "a gap-free prefix of the states"
    last = steps[-1]
    missing = [k for k, t in arrived.items() if k > last and t < killed]
    lost_s = killed - arrived[last + 1] if missing else 0.0
    print(f"recorder SIGKILLed after state {max(k for k, t in arrived.items() if t < killed)}"
          f": the bag keeps states 0..{last}; {len(missing)} states lost, received in the "
          f"last {lost_s:.2f} s before the kill (claimed at most {claimed_s} s)")
    assert lost_s <= claimed_s + slack_s, (lost_s, len(missing))
    assert os.path.isfile(bag / "bag_0.mcap.cut")


@pytest.mark.parametrize("composed", [False, True])
def test_case4_runs_through_run_case_and_is_scored_like_the_core(tmp_path, composed):
    """Case 4 (the online controller crashing at --fail-at) through run_case, scored.

    The recorded run equals the in-memory core run of case 4, so metrics.json's changeover
    is the core's (but for the standby at the end: run_case restarts the crashed one). In
    a composed run the crash leaves the graph instead of killing the shared process.
    """
    import json
    import subprocess

    from dps_common.faults import Fault
    from dps_eval.score import score_core_run
    from dps_loop.core import run_core
    from dps_loop.scenario import scenario
    from rosutil import REPO, ros_env
    out = tmp_path / "case4"
    res = subprocess.run([str(REPO / "scripts" / "run_case.sh"), "--case", "4", "--duration",
                          "150", "--fail-at", "75", "--out", str(out),
                          *(["--composed"] if composed else [])],
                         env=ros_env(fresh_domain()), capture_output=True, text=True,
                         timeout=900)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    assert "| changeover | a -> b at t = 75 s" in res.stdout
    got = json.loads((out / "metrics.json").read_text())["changeover"]
    sc = scenario(4, duration_s=150.0, faults=(Fault(time_s=75.0, mode="crash",
                                                      controller="a"),))
    want = score_core_run(run_core(sc, "rafc", [0]), 0, sc, case=4)["changeover"]
    got.pop("standby_at_end"), want.pop("standby_at_end")
    assert got == want
    if not composed:
        assert "controller_a exited (signal 9) at t = 75.0 s; the pair goes on" in res.stdout


def test_default_qos_nodes_talk_to_the_selector_and_its_topics_remap():
    """A user's plain rclpy nodes (default QoS) as the plant and as member b, remapped.

    The selector takes `state` and the members' answers from default-QoS publishers (b's
    remapped to /my_b/tau: b becomes the standby only if its answers arrive there), a
    default-QoS subscriber gets its `tau` and `selector/status`; when b's answers stop, the
    standby is lost and a's answers keep going out.
    """
    from dps_msgs.msg import ControlForce, SelectorStatus, VesselState
    domain = fresh_domain()
    sel = start([executable("dps_control", "command_selector"), "--ros-args",
                 "-r", "controller_b/tau:=/my_b/tau", "-p", "startup_timeout_s:=0.0"], domain)
    with RosClient(domain) as ros:
        node = ros.node
        pub_state = node.create_publisher(VesselState, "state", 10)
        pub_a = node.create_publisher(ControlForce, "controller_a/tau", 10)
        pub_b = node.create_publisher(ControlForce, "my_b/tau", 10)
        taus, events = {}, []
        node.create_subscription(ControlForce, "tau", lambda m: taus.setdefault(m.step, m), 10)
        node.create_subscription(SelectorStatus, "selector/status", events.append, 10)
        assert ros.spin_until(lambda: pub_b.get_subscription_count() and
                              pub_state.get_subscription_count(), 30, [sel])

        def step(k, members):
            s, t = VesselState(), ControlForce()
            for m in (s, t):
                m.header.stamp.sec, m.header.stamp.nanosec = k // 10, (k % 10) * 100_000_000
                m.step = k
            t.tau = [float(k), 0.0, 0.0]
            pub_state.publish(s)
            for pub in members:
                pub.publish(t)
            return ros.spin_until(lambda: k in taus, 10, [sel])
        for k in range(5):          # a and b answer; the answer goes out (a's, the same)
            assert step(k, (pub_a, pub_b)), k
        assert ros.spin_until(lambda: any(e.event == "standby_ready" for e in events), 10)
        for k in range(5, 8):       # b stops: a's answers go out, b is lost as standby
            assert step(k, (pub_a,)), k
        assert ros.spin_until(lambda: any(e.event == "standby_lost" and e.subject == "b"
                                          for e in events), 10, [sel])
        assert [taus[k].tau[0] for k in range(8)] == [float(k) for k in range(8)]
    rc, _, err = finish(sel, grace=0)
    assert rc == 0, err[-500:]
