"""plant_node over DDS.

Lockstep stepping, bit-for-bit agreement with the core, rejection of bad commands, the
realtime watchdog, and refusal of bad parameters.
"""
import numpy as np
import pytest
from rosutil import RosClient, executable, finish, fresh_domain, require_ros, run_once, start


@pytest.fixture(scope="module", autouse=True)
def _ros():
    require_ros()


TAU = [4.0e5, -2.0e5, 1.0e6]


def _plant_cmd(*params):
    cmd = [executable("dps_sim", "plant_node"), "--ros-args"]
    for p in params:
        cmd += ["-p", p]
    return cmd


class Echo:
    """A user's own controller as a tutorial would write it.

    rclpy's default QoS (reliable, volatile, depth 10) on `state` and `tau`; answers each
    state with a fixed tau (or a scripted one per step), a repeated state again (the lockstep
    contract).
    """

    def __init__(self, ros, tau_for_step, answer=lambda step: True):
        from dps_msgs.msg import ControlForce, VesselState
        self.states = []
        self.tau_for_step = tau_for_step
        self.answer = answer
        self.pub = ros.node.create_publisher(ControlForce, "tau", 10)
        ros.node.create_subscription(VesselState, "state", self.on_state, 10)
        self.msg_cls = ControlForce

    def first_of_each_step(self):
        """Return the states in step order, a resent one counted once."""
        seen = {}
        for m in self.states:
            seen.setdefault(m.step, m)
        return [seen[k] for k in sorted(seen)]

    def on_state(self, msg):
        self.states.append(msg)
        if self.answer(msg.step):
            out = self.msg_cls()
            out.header.stamp = msg.header.stamp
            out.step, out.tau = self.tau_for_step(msg.step)
            self.pub.publish(out)


def _core_trajectory(n, tau_for_step, seed, **env):
    from dps_common.marine import observed_eta
    from dps_sim.environment import EnvironmentConfig
    from dps_sim.plant import Plant, PlantConfig
    plant = Plant(PlantConfig(environment=EnvironmentConfig(**env)), [seed])
    etas, nus = [observed_eta(plant.eta[0])], [plant.nu[0].copy()]
    for k in range(n):
        plant.step(np.array(tau_for_step(k)[1]))
        etas.append(observed_eta(plant.eta[0]))
        nus.append(plant.nu[0].copy())
    return np.array(etas), np.array(nus)


def test_lockstep_one_step_per_command_and_bit_for_bit_with_core():
    domain = fresh_domain()
    n = 300
    with RosClient(domain) as ros:
        echo = Echo(ros, lambda k: (k, TAU))
        proc = start(_plant_cmd("seed:=7", f"duration_s:={n * 0.1}", "wait_for_subscribers:=1"),
                     domain)
        ros.spin_until(lambda: len(echo.states) >= n + 1, 60, [proc])
        rc, out, err = finish(proc)
    assert rc == 0, err[-800:]
    states = echo.first_of_each_step()
    arrived = [m.step for m in echo.states]
    assert [m.step for m in states] == list(range(n + 1)), (
        f"one step per ControlForce: states arrived for steps {arrived[:40]} ...; "
        f"plant log: {err[-1500:]}")
    resent = [m.step for m in echo.states[len(states):]]
    assert len(echo.states) == len(states) + len(resent)
    eta = np.array([m.eta for m in states])
    nu = np.array([m.nu for m in states])
    core_eta, core_nu = _core_trajectory(n, lambda k: (k, TAU), 7)
    assert np.array_equal(eta, core_eta) and np.array_equal(nu, core_nu)
    # applied force reported with the state it produced; stamps are k * dt
    assert list(states[5].tau) == TAU and list(states[0].tau) == [0.0, 0.0, 0.0]
    assert states[10].header.stamp.sec == 1 and states[10].header.stamp.nanosec == 0
    assert "run complete: 300 steps" in err


def test_odom_mirror_every_n_steps_and_never_with_zero():
    """odom_every:=4: odom at the steps 0, 4, 8, ... only; 0: none; state at every step."""
    from nav_msgs.msg import Odometry
    n = 30
    for every, want in ((4, list(range(0, n + 1, 4))), (0, [])):
        domain = fresh_domain()
        with RosClient(domain) as ros:
            echo = Echo(ros, lambda k: (k, TAU))
            odom = []
            ros.node.create_subscription(
                Odometry, "odom", lambda m: odom.append(
                    round((m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec) / 0.1)), 100)
            proc = start(_plant_cmd(f"duration_s:={n * 0.1}", "wait_for_subscribers:=1",
                                    f"odom_every:={every}"), domain)
            ros.spin_until(lambda: len(echo.first_of_each_step()) >= n + 1, 60, [proc])
            rc, out, err = finish(proc)
            ros.spin_until(lambda: False, 0.5)      # what is still queued
        assert rc == 0, err[-800:]
        assert [m.step for m in echo.first_of_each_step()] == list(range(n + 1))
        assert sorted(set(odom)) == want, (every, odom)
        assert f"'/odom': {len(want)}," in err, err[-400:]     # the count the node logs


def test_odom_every_set_live_takes_effect_at_the_next_step_and_a_bad_value_is_refused():
    """odom_every 2 -> 3 while the plant waits at step 10: odom at 0, 2, .., 10, then 12, 15 .."""
    from nav_msgs.msg import Odometry
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    n, hold = 30, 10
    domain = fresh_domain()
    with RosClient(domain) as ros:
        echo = Echo(ros, lambda k: (k, TAU), answer=lambda step: step < hold)
        odom = []
        ros.node.create_subscription(
            Odometry, "odom", lambda m: odom.append(
                round((m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec) / 0.1)), 100)
        proc = start(_plant_cmd(f"duration_s:={n * 0.1}", "wait_for_subscribers:=1",
                                "odom_every:=2", "lockstep_timeout_s:=120"), domain)
        assert ros.spin_until(lambda: hold in {m.step for m in echo.states}, 60, [proc])
        client = AsyncParameterClient(ros.node, "plant_node")
        assert client.wait_for_services(timeout_sec=30)
        replies = []
        for value in (-1, 3):
            future = client.set_parameters([Parameter("odom_every", value=value)])
            assert ros.spin_until(future.done, 20), "parameter service did not answer"
            replies.append(future.result().results[0])
        echo.answer = lambda step: True          # the resent state 10 is answered now
        ros.spin_until(lambda: len(echo.first_of_each_step()) >= n + 1, 60, [proc])
        rc, out, err = finish(proc)
        ros.spin_until(lambda: False, 0.5)
    assert rc == 0, err[-800:]
    bad, good = replies
    assert not bad.successful and "odom_every" in bad.reason and "-1" in bad.reason, bad.reason
    assert good.successful, good.reason
    want = list(range(0, hold + 1, 2)) + [k for k in range(hold + 1, n + 1) if k % 3 == 0]
    assert sorted(set(odom)) == want, odom


def test_bad_commands_are_rejected_counted_and_the_previous_tau_held():
    domain = fresh_domain()
    n = 40
    other = [1.0e5, 1.0e5, 0.0]

    def script(k):
        if k == 10:
            return k, [float("nan"), 0.0, 0.0]
        return k, (TAU if k < 10 else other)

    wrong_sent = []

    def answer(step):
        return True

    with RosClient(domain) as ros:
        echo = Echo(ros, script, answer)

        # additionally send one answer for a wrong step when step 20 arrives
        def wrong(msg):
            if msg.step == 20 and not wrong_sent:
                bad = echo.msg_cls()
                bad.step, bad.tau = 999, other
                wrong_sent.append(1)
                echo.pub.publish(bad)
        from dps_common import topics
        from dps_msgs.msg import VesselState
        ros.node.create_subscription(VesselState, topics.STATE, wrong, topics.subscription_qos())
        proc = start(_plant_cmd("seed:=1", f"duration_s:={n * 0.1}", "wait_for_subscribers:=2"),
                     domain)
        ros.spin_until(lambda: len(echo.states) >= n + 1, 60, [proc])
        rc, out, err = finish(proc)
    assert rc == 0, err[-800:]
    by_step = {m.step: m for m in echo.states}
    assert sorted(by_step) == list(range(n + 1))
    # the NaN command for step 10 was replaced by the previous valid tau
    assert list(by_step[11].tau) == TAU
    assert list(by_step[12].tau) == other
    assert "non-finite tau" in err and "answering step 999" in err
    assert "'nonfinite': 1" in err and "'wrong_step': 1" in err


def test_lockstep_timeout_stops_the_run_with_an_error():
    domain = fresh_domain()
    rc, out, err = run_once(_plant_cmd("startup_timeout_s:=0.5"), domain, timeout=60)
    assert rc == 1
    assert "no ControlForce for step 0" in err.strip().splitlines()[-1]


def test_realtime_watchdog_zeroes_tau_when_the_controller_goes_silent():
    domain = fresh_domain()
    silent_after = 30
    # realtime is wall-clock paced by design; the margins make the test insensitive to a
    # loaded machine: at rate 1 an answer may be up to tau_timeout_s = 1 s (wall) late
    # before the watchdog acts, and the silence is checked 2 s after the timeout
    with RosClient(domain) as ros:
        echo = Echo(ros, lambda k: (k, TAU), answer=lambda step: step < silent_after)
        proc = start(_plant_cmd("mode:=realtime", "rate:=1.0", "tau_timeout_s:=1.0",
                                "duration_s:=8.0", "wait_for_subscribers:=1"), domain)
        ros.spin_until(lambda: len(echo.states) >= 81, 120, [proc])
        rc, out, err = finish(proc)
    assert rc == 0, err[-800:]
    applied = {m.step: list(m.tau) for m in echo.states}
    early = [applied[k] for k in range(5, silent_after) if k in applied]
    late = [applied[k] for k in range(silent_after + 30, 80) if k in applied]
    assert early and all(t == TAU for t in early[3:]), early
    assert late and all(t == [0.0, 0.0, 0.0] for t in late), late
    assert err.count("watchdog:") == 1, "the watchdog warns once per episode"


def test_realtime_start_waits_for_the_readers_and_a_tau_publisher():
    """With wait_for_subscribers, step 0 waits for a tau publisher too (not only lockstep).

    The test's reader of `state` is there from the start, its tau publisher (which never
    publishes) only 3 s after the reader matched the plant's `state`. The plant's start is
    read from its own log: the watchdog's warning of step 0 (no tau yet) is stamped with the
    wall time of the start, which must come after the publisher's creation (a plant that
    starts on its readers alone starts as soon as it sees the test's reader: 2.9 s before,
    seen with that rule). The run must then complete.
    """
    import re
    import time

    from dps_msgs.msg import ControlForce, VesselState
    domain = fresh_domain()
    with RosClient(domain) as ros:
        states = []
        sub = ros.node.create_subscription(VesselState, "state", states.append, 10)
        proc = start(_plant_cmd("mode:=realtime", "rate:=10.0", "duration_s:=2.0",
                                "wait_for_subscribers:=1"), domain)
        assert ros.spin_until(lambda: sub.get_publisher_count() >= 1, 120, [proc])
        ros.spin_until(lambda: False, 3.0, [proc])      # the plant sees the reader too
        created = time.time()
        ros.node.create_publisher(ControlForce, "tau", 10)
        ros.spin_until(lambda: len(states) >= 21, 120, [proc])
        rc, out, err = finish(proc)
    assert rc == 0 and "run complete: 20 steps" in err, err[-800:]
    started = re.search(r"\[WARN\] \[(\d+\.\d+)\] \[plant_node\]: watchdog: tau is inf s old "
                        r"at t = 0\.0 s", err)
    assert started, err[-800:]
    assert float(started.group(1)) >= created, \
        f"started {created - float(started.group(1)):.2f} s before a tau publisher existed"


@pytest.mark.parametrize("param, needle", [
    ("dt:=-0.1", "dt"),
    ("M:=[1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0]", "M"),
    ("tau_min:=[3.0e6, -1.0, -1.0]", "tau_min"),
    ("environment.hs:=-0.8", "hs"),
    ("environment.wave_drift_slowly_varying:=true", "needs wave_drift_enabled"),
    ("rate:=.nan", "rate"),
    ("mode:=fast", "mode"),
])
def test_bad_parameters_refuse_to_start_with_one_line(param, needle):
    rc, out, err = run_once(_plant_cmd(param), fresh_domain(), timeout=60)
    lines = [line for line in err.strip().splitlines() if line.strip()]
    assert rc == 2, err
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in err, err
