"""Controller and waypoint nodes over DDS.

One answer per state step, independence from arrival order, the full lockstep loop equals the
in-memory core run, bad input refused.
"""
import numpy as np
import pytest
from dps_common.vessel import default_vessel
from rosutil import RosClient, executable, finish, fresh_domain, require_ros, run_once, start

VESSEL = default_vessel()


@pytest.fixture(scope="module", autouse=True)
def _ros():
    require_ros()


def _cmd(pkg, exe, *params):
    cmd = [executable(pkg, exe), "--ros-args"]
    for p in params:
        cmd += ["-p", p]
    return cmd


def _synthetic_inputs(n, seed=3):
    """States and references of n steps (a wandering vessel near a 10 m step)."""
    rng = np.random.default_rng(seed)
    eta = np.cumsum(rng.normal(0, 0.05, (n, 3)), axis=0) * [1, 1, 0.01]
    nu = rng.normal(0, 0.1, (n, 3)) * [1, 1, 0.01]
    eta_d = np.tile([10.0, -10.0, 0.349], (n, 1))
    eta_d_dot = np.zeros((n, 3))
    return eta, nu, eta_d, eta_d_dot


class Driver:
    """A user's own plant and path node: publishes states and references, collects the answers.

    States and references go out with rclpy's default QoS except a deeper history (volatile,
    reliable; depth 1000 so the bursts the tests send are not cut by the publisher's own
    history).
    """

    def __init__(self, ros, depth=1000):
        from dps_common import topics
        from dps_msgs.msg import ControlForce, ControllerStatus, Reference, VesselState
        self.VesselState, self.Reference = VesselState, Reference
        self.ros = ros
        self.pub_state = ros.node.create_publisher(VesselState, "state", depth)
        self.pub_ref = ros.node.create_publisher(Reference, "reference", depth)
        self.answers, self.status = [], []
        ros.node.create_subscription(ControlForce, "tau", self.answers.append, depth)
        ros.node.create_subscription(ControllerStatus, "controller/status",
                                     self.status.append, depth)
        self.topics = topics

    def state(self, k, eta, nu, dt=0.1):
        m = self.VesselState()
        self.topics.stamp_from_seconds(m.header.stamp, k * dt)
        m.step, m.eta, m.nu = k, list(map(float, eta)), list(map(float, nu))
        self.pub_state.publish(m)

    def reference(self, k, eta_d, eta_d_dot, dt=0.1):
        m = self.Reference()
        self.topics.stamp_from_seconds(m.header.stamp, k * dt)
        m.step, m.eta_d, m.eta_d_dot = k, list(map(float, eta_d)), list(map(float, eta_d_dot))
        self.pub_ref.publish(m)

    def answered(self):
        """{step: tau} of the answers so far (a repeated answer must repeat the tau)."""
        out = {}
        for m in self.answers:
            assert out.setdefault(m.step, list(m.tau)) == list(m.tau), "same step, other tau"
        return out

    def handshake(self, proc, eta, nu, eta_d, eta_d_dot, timeout=30):
        """Send step 0 until it is answered; then both sides have matched.

        The lockstep contract: a state sent before the controller's reader matched is simply
        sent again.
        """
        import time
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and 0 not in self.answered():
            self.reference(0, eta_d, eta_d_dot)
            self.state(0, eta, nu)
            self.ros.spin_until(lambda: 0 in self.answered(), 1.0, [proc])
        return 0 in self.answered()


def _wait_matched(ros, pub, count=1, timeout=20):
    return ros.spin_until(lambda: pub.get_subscription_count() >= count, timeout)


@pytest.mark.parametrize("controller", ["rafc", "afc", "fuzzy", "mcf", "pid"])
def test_each_step_computed_once_independent_of_arrival_order(controller):
    from dps_control.controllers import make_controller
    n = 200
    eta, nu, eta_d, eta_d_dot = _synthetic_inputs(n)
    domain = fresh_domain()
    with RosClient(domain) as ros:
        drv = Driver(ros)
        proc = start(_cmd("dps_control", f"{controller}_node"), domain)
        assert _wait_matched(ros, drv.pub_state) and _wait_matched(ros, drv.pub_ref)
        assert drv.handshake(proc, eta[0], nu[0], eta_d[0], eta_d_dot[0])
        for k in range(1, n):
            # alternate the arrival order: reference first on odd steps, state first on even
            if k % 2:
                drv.reference(k, eta_d[k], eta_d_dot[k])
                drv.state(k, eta[k], nu[k])
            else:
                drv.state(k, eta[k], nu[k])
                drv.reference(k, eta_d[k], eta_d_dot[k])
            ros.executor.spin_once(timeout_sec=0)
        ros.spin_until(lambda: len(drv.answered()) >= n, 60, [proc])
        before = len(drv.answers)
        drv.state(5, eta[5], nu[5])               # an old step: not answered again
        drv.state(n - 1, eta[n - 1], nu[n - 1])   # the last step: answered again, same tau
        # a sentinel step, answered after the two above (one subscription, in order): once
        # its answer is here, every answer the two could cause has come too; no fixed wait
        drv.reference(n, eta_d[n - 1], eta_d_dot[n - 1])
        drv.state(n, eta[n - 1], nu[n - 1])
        # the status of a step follows its tau: wait for the sentinel's status too
        ros.spin_until(lambda: n in drv.answered() and n in {m.step for m in drv.status},
                       60, [proc])
        rc, _, err = finish(proc, grace=0)
    assert rc == 0, err[-800:]
    got = drv.answered()
    assert sorted(got) == list(range(n + 1)), "every state step answered"
    repeats = [m.step for m in drv.answers[before:]]
    assert repeats == [n - 1, n], "only a repeat of the last answered step is answered again"
    core = make_controller(controller, VESSEL.M, VESSEL.D, VESSEL.tau_max, -VESSEL.tau_max, dt=0.1)
    expected = np.array([core.update(eta[k], nu[k], eta_d[k], eta_d_dot[k]).tau[0]
                         for k in range(n)])
    assert np.array_equal(np.array([got[k] for k in range(n)]), expected)
    assert sorted({m.step for m in drv.status}) == list(range(n + 1))
    assert drv.status[-1].controller == controller


def test_nan_state_is_rejected_held_then_zero():
    n = 40
    eta, nu, eta_d, eta_d_dot = _synthetic_inputs(n)
    bad = set(range(20, 40))
    domain = fresh_domain()
    with RosClient(domain) as ros:
        drv = Driver(ros)
        proc = start(_cmd("dps_control", "rafc_node", "hold_time_s:=0.5"), domain)
        assert _wait_matched(ros, drv.pub_state) and _wait_matched(ros, drv.pub_ref)
        assert drv.handshake(proc, eta[0], nu[0], eta_d[0], eta_d_dot[0])
        for k in range(1, n):
            drv.reference(k, eta_d[k], eta_d_dot[k])
            drv.state(k, [float("nan"), 0.0, 0.0] if k in bad else eta[k], nu[k])
        ros.spin_until(lambda: len(drv.answered()) >= n, 30, [proc])
        rc, _, err = finish(proc, grace=0)
    taus = drv.answered()
    assert sorted(taus) == list(range(n))
    held = taus[19]
    assert any(held)
    assert all(taus[k] == held for k in range(20, 25)), "held for hold_time_s = 0.5 s"
    assert all(taus[k] == [0.0, 0.0, 0.0] for k in range(26, 40)), "then zero"
    assert "rejected state" in err


def test_closed_loop_over_ros_equals_core_run():
    """Lockstep over ROS equals the in-memory core run bit for bit.

    plant_node + waypoint_node + rafc_node in lockstep, case 1 seas, 60 s: the recorded
    states equal the in-memory core run of the same scenario and seed, bit for bit.
    """
    from dps_loop.core import run_core
    from dps_loop.scenario import scenario
    n, seed = 600, 5
    domain = fresh_domain()
    with RosClient(domain) as ros:
        from dps_common import topics
        from dps_msgs.msg import ControlForce, Reference, VesselState
        states, taus, refs = [], [], []
        qos = topics.publisher_qos()   # a transient-local reader: gets the history too
        ros.node.create_subscription(VesselState, topics.STATE, states.append, qos)
        ros.node.create_subscription(ControlForce, topics.TAU, taus.append, qos)
        ros.node.create_subscription(Reference, topics.REFERENCE, refs.append, qos)
        procs = [start(_cmd("dps_control", "rafc_node"), domain),
                 start(_cmd("dps_control", "waypoint_node", "path:=case1"), domain),
                 start(_cmd("dps_sim", "plant_node", f"seed:={seed}", f"duration_s:={n * 0.1}",
                            "wait_for_subscribers:=3"), domain)]
        def steps(msgs):   # distinct steps: a lockstep resend repeats a message
            return len({m.step for m in msgs})
        def complete():
            return steps(states) >= n + 1 and steps(taus) >= n and steps(refs) >= n
        ros.spin_until(complete, 120, procs[2:])
        ros.spin_until(complete, 60)   # what DDS delivered before the plant ended, still queued
        results = [finish(p, grace=10 if i == 2 else 0) for i, p in enumerate(procs)]
    assert results[2][0] == 0, results[2][2][-800:]
    core = run_core(scenario(1), "rafc", [seed], n_steps=n)
    states, taus, refs = (_first_per_step(x) for x in (states, taus, refs))
    assert [m.step for m in states] == list(range(n + 1))
    eta = np.array([m.eta for m in states])
    nu = np.array([m.nu for m in states])
    assert np.array_equal(eta, core["eta"][0]) and np.array_equal(nu, core["nu"][0])
    tau = np.array([m.tau for m in taus[:n]])
    assert np.array_equal(tau, core["tau"][0])
    assert np.array_equal(np.array([m.eta_d for m in refs[:n]]), core["eta_d"])


def _first_per_step(msgs):
    """Messages in step order, the first of each step (a resent state's answers repeat)."""
    seen = {}
    for m in msgs:
        seen.setdefault(m.step, m)
    return [seen[k] for k in sorted(seen)]


@pytest.mark.parametrize("param, needle", [
    ("controller:=lqr", "lqr"),
    ("gamma_factor:=-1.0", "gamma_factor"),
    ("kappa:=.nan", "kappa"),
    ("delta_min:=[1.0e7, -1.0, -1.0]", "delta_min"),
    ("wn:=[0.2, 0.2]", "wn"),
    ("tau_min:=[3.0e6, -1.0, -1.0]", "tau_min"),
])
def test_controller_bad_parameters_refuse_to_start(param, needle):
    rc, _, err = run_once(_cmd("dps_control", "rafc_node", param), fresh_domain())
    lines = [line for line in err.strip().splitlines() if line.strip()]
    assert rc == 2 and len(lines) == 1 and needle in lines[0] and "Traceback" not in err, err


@pytest.mark.parametrize("content, needle", [
    ("", "empty"),
    ("time_s,x_m,y_m,psi_deg\n0,0,0,0\n300,ten,0,20\n", ":3"),
    ("time_s,x_m,y_m,psi_deg\n0,0,0,0\n300,10,0,20\n200,10,10,20\n", ":4"),
    ("time_s,x_m,y_m,psi_deg\n0,0,0,0\n300,nan,0,20\n", ":3"),
])
def test_waypoint_node_refuses_bad_path_files(tmp_path, content, needle):
    f = tmp_path / "path.csv"
    f.write_text(content)
    rc, _, err = run_once(_cmd("dps_control", "waypoint_node", "path:=file",
                               f"path_file:={f}"), fresh_domain())
    lines = [line for line in err.strip().splitlines() if line.strip()]
    assert rc == 2 and len(lines) == 1, err
    assert str(f) in lines[0] and needle in lines[0], lines[0]


@pytest.mark.parametrize("ahead", [True, False])
def test_waypoint_node_answers_each_state_once_and_a_repeat_again(ahead):
    """One reference per state step (and step k+1's with it when send_ahead).

    A repeat of the last state is answered again with the same references, an older state
    not at all.
    """
    domain = fresh_domain()
    with RosClient(domain) as ros:
        from dps_common import topics
        from dps_msgs.msg import Reference
        drv = Driver(ros)
        refs = []
        ros.node.create_subscription(Reference, topics.REFERENCE, refs.append, 1000)
        proc = start(_cmd("dps_control", "waypoint_node", f"send_ahead:={str(ahead).lower()}"),
                     domain)
        assert _wait_matched(ros, drv.pub_state)
        for _ in range(30):                    # until the node's reader has matched ours
            drv.state(0, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
            if ros.spin_until(lambda: refs, 1.0, [proc]):
                break
        for k in range(1, 10):
            drv.state(k, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        newest = 10 if ahead else 9
        ros.spin_until(lambda: newest in {m.step for m in refs}, 30, [proc])
        before = len(refs)
        drv.state(3, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])    # old: not answered
        drv.state(9, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])    # the last: answered again
        drv.state(10, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])   # a sentinel, answered after both
        last = 11 if ahead else 10
        ros.spin_until(lambda: last in {m.step for m in refs[before:]}, 30, [proc])
        rc, _, err = finish(proc, grace=0)
    served = _first_per_step(refs[:before])
    assert [m.step for m in served] == list(range(11 if ahead else 10))
    again = [m.step for m in refs[before:]]
    assert again == ([9, 10, 11] if ahead else [9, 10]), again
    first = {m.step: m for m in served}
    for m in refs[before:]:
        if m.step in first:
            assert m.eta_d.tolist() == first[m.step].eta_d.tolist()


def test_waypoint_node_streams_path_and_signals_finished(tmp_path):
    f = tmp_path / "short.yaml"
    f.write_text("waypoints:\n  - {time_s: 0, x_m: 0, y_m: 0, psi_deg: 0}\n"
                 "  - {time_s: 2, x_m: 5, y_m: 0, psi_deg: 10}\n")
    domain = fresh_domain()
    with RosClient(domain) as ros:
        from dps_common import topics
        from dps_msgs.msg import Reference
        from nav_msgs.msg import Path
        drv = Driver(ros)
        refs, paths = [], []
        ros.node.create_subscription(Reference, topics.REFERENCE, refs.append,
                                     topics.subscription_qos())
        ros.node.create_subscription(Path, topics.PATH, paths.append, topics.latched_qos())
        proc = start(_cmd("dps_control", "waypoint_node", "path:=file", f"path_file:={f}",
                          "tail_s:=1.0"), domain)
        assert _wait_matched(ros, drv.pub_state)
        for _ in range(30):                    # until the node's reader has matched ours
            drv.state(0, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
            if ros.spin_until(lambda: refs, 1.0, [proc]):
                break
        for k in range(1, 40):
            drv.state(k, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        ros.spin_until(lambda: len({m.step for m in refs}) >= 41 and paths, 20, [proc])
        rc, _, err = finish(proc, grace=0)
    refs = _first_per_step(refs)
    assert [m.step for m in refs] == list(range(41)), "each step's, and step 40's ahead"
    for m in refs:
        assert m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec == pytest.approx(0.1 * m.step)
    assert paths and len(paths[0].poses) == 2 and paths[0].poses[1].pose.position.x == 5.0
    assert paths[0].poses[1].header.stamp.sec == 2
    finished = [m.step for m in refs if m.finished]
    assert finished and finished[0] == 30, "finished from t = 2 s + 1 s tail"
    assert refs[25].waypoint_index == 1 and refs[5].waypoint_index == 0
    assert "path finished at t = 3.0 s" in err
