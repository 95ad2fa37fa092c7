"""Bring your own node: plain rclpy nodes with rclpy's default QoS work with the suite's nodes.

A user's plain rclpy node with rclpy's default QoS drives the suite's controller in lockstep;
live gains take effect through rclpy's parameter services, bad and read-only ones are refused;
a state stamped with another dt stops a node with one line; the ament index of scripts/env.sh
resolves every interface the suite's messages nest.
"""
import re
import subprocess
import time

import numpy as np
import pytest
from dps_common.vessel import default_vessel
from rosutil import REPO, RosClient, executable, finish, fresh_domain, require_ros, start

VESSEL = default_vessel()


@pytest.fixture(scope="module", autouse=True)
def _ros():
    require_ros()


class UserPlant:
    """A user's own plant as a tutorial would write it.

    The in-memory core plant and the reference generator of case 1, `state` and `reference`
    published with rclpy's default QoS (depth 10), `tau` taken with the default QoS too.
    Lockstep contract: publish state k and reference k, wait for the ControlForce answering
    step k, then integrate; a step whose answer does not come is sent again (the suite's
    controller answers a repeat).
    """

    def __init__(self, ros, seed, n):
        from dps_control.paths import ReferenceGenerator
        from dps_loop.scenario import scenario
        from dps_msgs.msg import ControlForce, Reference, VesselState
        from dps_sim.plant import Plant
        sc = scenario(1)
        self.ros, self.n = ros, n
        self.plant = Plant(sc.plant_config(), [seed])
        self.gen = ReferenceGenerator(sc.path, sc.dt)
        self.VesselState, self.Reference = VesselState, Reference
        self.pub_state = ros.node.create_publisher(VesselState, "state", 10)
        self.pub_ref = ros.node.create_publisher(Reference, "reference", 10)
        self.taus = {}
        ros.node.create_subscription(ControlForce, "tau", self.on_tau, 10)
        self.eta, self.nu, self.tau = [], [], []

    def on_tau(self, msg):
        self.taus.setdefault(msg.step, np.array(msg.tau))

    def send(self, k):
        from dps_common import topics
        from dps_common.marine import observed_eta
        s, r = self.VesselState(), self.Reference()
        for m in (s, r):
            topics.stamp_from_seconds(m.header.stamp, k * 0.1)
            m.step = k
        s.eta = observed_eta(self.plant.eta[0]).tolist()
        s.nu = self.plant.nu[0].tolist()
        ref = self.gen.advance_to(k)
        r.eta_d, r.eta_d_dot = ref.eta_d.tolist(), ref.eta_d_dot.tolist()
        self.pub_ref.publish(r)
        self.pub_state.publish(s)

    def run(self, procs, on_step=None):
        from dps_common.marine import observed_eta
        for k in range(self.n):
            self.eta.append(observed_eta(self.plant.eta[0]))
            self.nu.append(self.plant.nu[0].copy())
            for _ in range(60):
                self.send(k)
                if self.ros.spin_until(lambda: k in self.taus, 1.0, procs):
                    break
            assert k in self.taus, f"no answer for step {k}"
            self.tau.append(self.taus[k])
            if on_step is not None:
                on_step(k)
            self.plant.step(self.taus[k])


def test_a_default_qos_user_plant_drives_rafc_node_bit_for_bit_like_the_core():
    from dps_loop.core import run_core
    from dps_loop.scenario import scenario
    n, seed = 300, 2
    domain = fresh_domain()
    with RosClient(domain) as ros:
        user = UserPlant(ros, seed, n)
        proc = start([executable("dps_control", "rafc_node")], domain)
        user.run([proc])
        rc, _, err = finish(proc, grace=0)
    assert rc == 0, err[-800:]
    core = run_core(scenario(1), "rafc", [seed], n_steps=n)
    assert np.array_equal(np.array(user.eta), core["eta"][0][:n])
    assert np.array_equal(np.array(user.tau), core["tau"][0])


def _set(ros, client, **values):
    """Set parameters through rclpy's parameter services; [(successful, reason)]."""
    from rclpy.parameter import Parameter
    future = client.set_parameters([Parameter(k, value=v) for k, v in values.items()])
    assert ros.spin_until(future.done, 20), "parameter service did not answer"
    return [(r.successful, r.reason) for r in future.result().results]


def test_live_gain_takes_effect_next_step_and_bad_or_read_only_sets_are_refused():
    """A live gain takes effect at the next step; bad and read-only sets are refused.

    Kappa set to 0.9 at step 100 changes tau from step 101 exactly as the core law with
    set_gains at that step; kappa = -1 is refused with its reason and changes nothing;
    controller, dt and M are read-only (refused, descriptor says so).
    """
    from dps_common import schema
    from dps_control.controllers import make_controller
    from dps_control.paths import ReferenceGenerator
    from dps_loop.scenario import scenario
    from rclpy.parameter_client import AsyncParameterClient
    n, seed, change = 200, 4, 100
    domain = fresh_domain()
    replies = {}
    with RosClient(domain) as ros:
        user = UserPlant(ros, seed, n)
        proc = start([executable("dps_control", "rafc_node")], domain)
        client = AsyncParameterClient(ros.node, "rafc_node")
        assert client.wait_for_services(timeout_sec=30)

        def on_step(k):
            if k == change:
                replies["bad"] = _set(ros, client, kappa=-1.0)
                replies["bad_vector"] = _set(ros, client, wn=[0.2, 0.0, 0.1])
                replies["good"] = _set(ros, client, kappa=0.9)
                replies["controller"] = _set(ros, client, controller="pid")
                replies["dt"] = _set(ros, client, dt=0.2)
                replies["M"] = _set(ros, client, M=[1.0] * 9)
                replies["string"] = _set(ros, client, zeta="high")
        user.run([proc], on_step)
        future = client.describe_parameters(["kappa", "wn", "dt", "controller", "M"])
        assert ros.spin_until(future.done, 20)
        described = {d.name: d for d in future.result().descriptors}
        rc, _, err = finish(proc, grace=0)
    assert rc == 0, err[-800:]
    assert replies["good"] == [(True, "")]
    ok, reason = replies["bad"][0]
    assert not ok and "kappa" in reason and "-1.0" in reason
    ok, reason = replies["bad_vector"][0]                     # refused by the schema itself
    assert not ok and reason == "parameter 'wn' = [0.2, 0.0, 0.1]: sway must be >= 0.0001 " \
        "(allowed [0.0001, 10])", reason
    for key in ("controller", "dt", "M"):
        ok, reason = replies[key][0]
        assert not ok and "read-only" in reason, (key, reason)
    assert not replies["string"][0][0] and "zeta" in replies["string"][0][1]
    assert not described["kappa"].read_only and not described["wn"].read_only
    assert all(described[k].read_only for k in ("dt", "controller", "M"))
    # the law the node ran: defaults, then kappa = 0.9 from step change + 1 on
    core = make_controller("rafc", VESSEL.M, VESSEL.D, VESSEL.tau_max, -VESSEL.tau_max, dt=0.1)
    sc = scenario(1)
    gen = ReferenceGenerator(sc.path, sc.dt)
    expected = []
    for k in range(n):
        if k == change + 1:
            core.set_gains(schema.updated(core.gains, {"kappa": 0.9}))
        ref = gen.advance_to(k)
        expected.append(core.update(user.eta[k], user.nu[k], ref.eta_d, ref.eta_d_dot).tau[0])
    np.testing.assert_array_equal(np.array(user.tau), np.array(expected))
    assert "gains changed" in err


def test_a_state_stamped_with_another_dt_stops_the_node_with_one_line():
    from dps_common import topics
    from dps_msgs.msg import VesselState
    domain = fresh_domain()
    with RosClient(domain) as ros:
        pub = ros.node.create_publisher(VesselState, "state", 10)
        proc = start([executable("dps_control", "waypoint_node")], domain)
        assert ros.spin_until(lambda: pub.get_subscription_count() >= 1, 30, [proc])
        k, deadline = 0, time.monotonic() + 300     # a safety net, not a timing assertion
        while proc.poll() is None and time.monotonic() < deadline:
            m = VesselState()
            topics.stamp_from_seconds(m.header.stamp, 0.2 * (k % 3))   # a plant with dt 0.2
            m.step = k % 3
            pub.publish(m)      # resent until the node has matched and stopped
            ros.spin_until(lambda: proc.poll() is not None, 0.1)
            k += 1
        rc, _, err = finish(proc, grace=10)
    last = err.strip().splitlines()[-1]
    assert rc == 1, err[-800:]
    assert re.search(r"dt = 0\.2 s.*dt = 0\.1 s", last), last


def test_env_sh_exposes_the_venv_to_the_ament_index():
    """After `. scripts/env.sh` the ament index finds every interface dps_msgs nests.

    ament_index_python finds std_msgs and every package whose interfaces dps_msgs nests, and
    each nested .msg file exists where a real ros2cli would read it (`ros2 interface show
    dps_msgs/msg/VesselState`).
    """
    script = r"""
import re, sys
from ament_index_python.packages import get_package_share_directory as share
from pathlib import Path
todo, seen = [("dps_msgs", n) for n in ("VesselState", "ControlForce", "Reference",
                                       "ControllerStatus", "EnvironmentForce",
                                       "ThrusterCommand", "ThrusterState",
                                       "ThrustAllocation")], set()
while todo:
    pkg, name = todo.pop()
    if (pkg, name) in seen:
        continue
    seen.add((pkg, name))
    f = Path(share(pkg)) / "msg" / f"{name}.msg"
    text = f.read_text()
    for typ in re.findall(r"^\s*([A-Za-z_][\w/]*)(?:\[[^\]]*\])?\s+\w+", text, re.M):
        if "/" in typ:
            p, n = typ.split("/")[0], typ.split("/")[-1]
            todo.append((p, n))
        elif typ[0].isupper():
            todo.append((pkg, typ))
print(len(seen), sorted({p for p, _ in seen}))
"""
    cmd = f". scripts/env.sh && python -c '{script}'"
    env = {"PATH": "/usr/bin:/bin", "HOME": "/tmp"}
    res = subprocess.run(["bash", "-c", cmd], cwd=REPO, env=env, capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-1500:]
    count, packages = res.stdout.split(" ", 1)
    assert "std_msgs" in packages and "builtin_interfaces" in packages and int(count) >= 7
