"""Case 3 through ROS: thrust_allocator and plant_node actuation:=thrusters in lockstep.

A short case-3 run by scripts/run_case.sh (controller, waypoint, thrust_allocator, plant,
recorder as separate processes; the worst thruster fails at 10 s) equals the in-memory core
run (dps_loop.core.run_core, actuation "thrusters") bit for bit: states, thrusters'
state and commands; after the failure the failed thruster gives no thrust and the others
re-allocate; metrics.json has the failure keys.
"""
import json
import subprocess
from dataclasses import replace

import numpy as np
import pytest
from rosutil import REPO, executable, fresh_domain, require_ros, ros_env, run_once

RUN_CASE = str(REPO / "scripts" / "run_case.sh")
SEED = 2
DURATION = 30.0
FAIL_AT = 10.0


@pytest.fixture(scope="module", autouse=True)
def _ros():
    require_ros()


@pytest.fixture(scope="module", params=[False, True], ids=["processes", "composed"])
def case3_run(request, tmp_path_factory):
    """Run the short case 3, one process per node and composed (one process, --composed)."""
    out = tmp_path_factory.mktemp("case3") / "run"
    composed = ["--composed"] if request.param else []
    res = subprocess.run([RUN_CASE, "--case", "3", "--controller", "rafc", "--seed",
                          str(SEED), "--duration", str(DURATION), "--fail-at", str(FAIL_AT),
                          "--out", str(out), *composed], env=ros_env(fresh_domain()),
                         capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    return out


def _first(arrays):
    _, first = np.unique(arrays["step"], return_index=True)
    return {k: v[first] for k, v in arrays.items() if hasattr(v, "__len__")
            and len(v) == len(arrays["step"])}


def test_case3_ros_lockstep_equals_the_core_run_bit_for_bit(case3_run):
    from dps_bag import read_topic_arrays
    from dps_common.thrusters import load_layout
    from dps_loop.core import run_core
    from dps_loop.scenario import scenario
    bag = case3_run / "bag"
    base = scenario(3)
    sc = replace(base, faults=tuple(replace(f, time_s=FAIL_AT) for f in base.faults))
    n = int(round(DURATION / sc.dt))
    core = run_core(sc, "rafc", [SEED], n_steps=n)
    state = _first(read_topic_arrays(bag, "state"))
    assert state["step"].tolist() == list(range(n + 1))
    assert np.array_equal(state["eta"], core["eta"][0]), "states bit-identical to the core"
    ts = _first(read_topic_arrays(bag, "thrusters/state"))
    assert np.array_equal(ts["thrust"][:n], core["thrust"][0])
    assert np.array_equal(ts["available"][:n].astype(bool), core["available"][0])
    cmd = _first(read_topic_arrays(bag, "thrusters/command"))
    assert cmd["step"].tolist()[:n] == list(range(n))
    assert np.array_equal(cmd["rpm"][:n], core["rpm_cmd"][0])
    al = _first(read_topic_arrays(bag, "thrusters/allocation"))
    assert np.array_equal(al["tau_allocated"][:n], core["tau_allocated"][0])
    # the failure: the worst thruster gives nothing from FAIL_AT on, the others take over
    worst = sc.faults[0].thruster
    lay = load_layout(None)
    k = int(round(FAIL_AT / sc.dt))
    assert np.all(ts["available"][:k, worst]) and not np.any(ts["available"][k:, worst])
    assert np.all(ts["thrust"][k:, worst] == 0.0) and np.any(ts["thrust"][:k, worst] != 0.0)
    assert np.all(cmd["thrust"][k:n, worst] == 0.0), "the allocator leaves it out"
    others = [i for i in range(lay.m) if i != worst]
    before = np.abs(cmd["thrust"][k - 20:k, others]).mean(axis=0)
    after = np.abs(cmd["thrust"][k + 20:k + 40, others]).mean(axis=0)
    assert np.max(np.abs(after - before)) > 0.01 * lay.T_max[others].min(), "re-allocated"
    late = al["tau_unattained"][k + 50:n]
    assert np.all(np.abs(late) < 1e-2 * lay.capacity()), "the demand is still attained"


def test_case3_metrics_and_plots(case3_run):
    m = json.loads((case3_run / "metrics.json").read_text())
    f = m["failure"]
    for key in ("thruster", "time_s", "max_deviation_m", "time_outside_m"):
        assert key in f, key
    assert f["time_s"] == pytest.approx(FAIL_AT) and f["max_thrust_after_failure_N"] == 0.0
    assert 0.0 < f["max_deviation_m"] < 5.0
    th = m["thrusters"]
    assert len(th["utilisation"]["per_thruster"]) == 6 and th["power_proxy"] > 0
    assert th["thrust_variation_N"]["total"] > 0
    for name in ("thrusters.png", "allocation.png", "pose.png", "error.png", "xy.png",
                 "metrics.md"):
        assert (case3_run / name).stat().st_size > 0, name
    assert "failed thruster" in (case3_run / "metrics.md").read_text()


@pytest.mark.parametrize("param, needle", [
    ("solver:=cplex", "cplex"), ("priority:=[1.0, 0.0, 1.0]", "priority"),
    ("thrusters_file:=/nonexistent.yaml", "nonexistent.yaml")])
def test_thrust_allocator_refuses_bad_parameters(param, needle):
    rc, out, err = run_once([executable("dps_control", "thrust_allocator"), "--ros-args",
                             "-p", param], fresh_domain())
    assert rc != 0
    last = [ln for ln in (out + err).splitlines() if ln.strip()][-1]
    assert needle in last and "Traceback" not in out + err, out + err


def test_thrust_allocator_answers_each_step_once_and_a_repeat_again():
    """Step k is answered once tau and thrusters/state of k are both in (either order).

    A repeat of the last answered step gets the same answer again, an older one nothing.
    """
    import time

    from dps_common import topics
    from dps_common.thrusters import load_layout
    from dps_control.allocation import Allocator
    from dps_msgs.msg import ControlForce, ThrusterCommand, ThrusterState
    from rosutil import RosClient, finish, start
    lay = load_layout(None)
    domain = fresh_domain()
    rng = np.random.default_rng(4)
    taus = rng.normal(0, 3e5, (6, 3)) * [1, 1, 30]
    with RosClient(domain) as ros:
        pub_tau = ros.node.create_publisher(ControlForce, "tau", 100)
        pub_st = ros.node.create_publisher(ThrusterState, "thrusters/state", 100)
        got = []
        ros.node.create_subscription(ThrusterCommand, "thrusters/command", got.append, 100)
        proc = start([executable("dps_control", "thrust_allocator")], domain)

        def send_tau(k):
            m = ControlForce()
            topics.stamp_from_seconds(m.header.stamp, k * 0.1)
            m.step, m.tau = k, [float(v) for v in taus[k]]
            pub_tau.publish(m)

        def send_state(k, thrust):
            m = ThrusterState()
            topics.stamp_from_seconds(m.header.stamp, k * 0.1)
            m.step, m.name = k, list(lay.names)
            m.thrust, m.rpm = [float(v) for v in thrust], [0.0] * lay.m
            m.angle = [float(v) for v in lay.alpha0]
            m.available = [True] * lay.m
            pub_st.publish(m)
        assert ros.spin_until(lambda: pub_tau.get_subscription_count() >= 1
                              and pub_st.get_subscription_count() >= 1, 60, [proc])
        deadline = time.monotonic() + 60
        while not got and time.monotonic() < deadline:     # handshake: resend step 0
            send_tau(0)
            send_state(0, np.zeros(lay.m))
            ros.spin_until(lambda: bool(got), 1.0, [proc])
        assert got, "step 0 answered"
        core = Allocator(lay, 0.1)
        want = [core.allocate(taus[0], np.zeros(lay.m), lay.alpha0, np.ones(lay.m, bool))]
        thrust = np.zeros(lay.m)
        for k in range(1, 5):
            thrust = np.array(want[-1].thrust)          # the plant followed the command
            if k % 2:
                send_state(k, thrust)
                send_tau(k)
            else:
                send_tau(k)
                send_state(k, thrust)
            want.append(core.allocate(taus[k], thrust, lay.alpha0, np.ones(lay.m, bool)))
            assert ros.spin_until(lambda: got[-1].step == k, 60, [proc]), k
        n_before = len(got)
        send_state(2, thrust)                 # older step: not answered
        send_tau(4)                           # repeat of the last answered step
        send_tau(5)                           # sentinel: answered after the two above
        send_state(5, thrust)
        assert ros.spin_until(lambda: got[-1].step == 5, 60, [proc])
        rc, _, err = finish(proc, grace=0)
    steps = [m.step for m in got]
    assert sorted(set(steps[:n_before])) == [0, 1, 2, 3, 4]
    assert steps[n_before:] == [4, 5], steps[n_before:]
    assert list(got[n_before].rpm) == list(got[n_before - 1].rpm), "the same answer again"
    first = {}
    for m in got:
        first.setdefault(m.step, m)
    for k in range(5):
        assert np.array_equal(first[k].rpm, want[k].rpm), k
