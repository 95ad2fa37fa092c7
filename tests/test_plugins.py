"""Controller plugins: a law of your own runs wherever a built-in one does.

The example plugin (examples/dps_example_law, a saturated PD) through the in-memory loop
against an independent numpy oracle, by module:Class and by its entry point; through
compare's core_results, a campaign and a Level 3 direction; as a ROS node (control_node
``controller:=module:Class``) in lockstep giving the in-memory tau bit for bit, with its
gains declared from its dataclass (live, validated). Bad plugin paths: one line naming them.
"""
import os
import sys

import numpy as np
import pytest
from dps_common.vessel import default_vessel
from srcpath import REPO

EXAMPLE = REPO / "examples" / "dps_example_law"
PLUGIN = "dps_example_law.saturated_pd:SaturatedPD"
VESSEL = default_vessel()

if str(EXAMPLE) not in sys.path:
    sys.path.insert(0, str(EXAMPLE))


def _oracle_pd(eta, nu, eta_d, eta_d_dot, wn, zeta, frac):
    """Saturated PD written out per step with math only (the test's own formula)."""
    import math
    m = [VESSEL.M[i][i] for i in range(3)]
    d = [VESSEL.D[i][i] for i in range(3)]
    c, s = math.cos(eta[2]), math.sin(eta[2])
    dx, dy = eta[0] - eta_d[0], eta[1] - eta_d[1]
    dpsi = math.remainder(eta[2] - eta_d[2], 2.0 * math.pi)
    e = (c * dx + s * dy, -s * dx + c * dy, dpsi)
    vd = (c * eta_d_dot[0] + s * eta_d_dot[1], -s * eta_d_dot[0] + c * eta_d_dot[1],
          eta_d_dot[2])
    out = []
    for i in range(3):
        u = -m[i] * wn[i] ** 2 * e[i] - (2 * zeta[i] * wn[i] * m[i] - d[i]) * (nu[i] - vd[i])
        out.append(min(max(u, -frac * VESSEL.tau_max[i]), frac * VESSEL.tau_max[i]))
    return np.array(out)


def test_plugin_in_the_core_loop_matches_an_independent_oracle():
    from dps_loop.core import run_core
    from dps_loop.scenario import scenario
    n = 400
    run = run_core(scenario(2), PLUGIN, [1, 2], n_steps=n,
                   controller_params={"limit_fraction": 0.2})
    for b in range(2):
        expected = np.array([_oracle_pd(run["eta"][b, k], run["nu"][b, k], run["eta_d"][k],
                                        run["eta_d_dot"][k], (0.08,) * 3, (1.0,) * 3, 0.2)
                             for k in range(n)])
        np.testing.assert_allclose(run["tau"][b], expected, rtol=1e-9, atol=1e-3)
    assert run["saturated"].any(), "limit 0.2 tau_max must bind somewhere in case 2"
    lim = 0.2 * np.array(VESSEL.tau_max)
    assert np.all(np.abs(run["tau"]) <= lim * (1 + 1e-12))
    assert not np.array_equal(run["tau"][0], run["tau"][1]), "seeds see different seas"


def test_entry_point_name_resolves_to_the_same_law(tmp_path, monkeypatch):
    from dps_control import plugins
    from dps_example_law.saturated_pd import SaturatedPD
    from dps_loop.core import run_core
    from dps_loop.scenario import scenario
    dist = tmp_path / "dps_example_law-0.1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: dps-example-law\n"
                                   "Version: 0.1.0\n")
    (dist / "entry_points.txt").write_text(f"[dps.controllers]\nsaturated_pd = {PLUGIN}\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert plugins.law_class("saturated_pd") is SaturatedPD
    assert "saturated_pd" in plugins.law_names()
    a = run_core(scenario(1), "saturated_pd", [0], n_steps=50)
    b = run_core(scenario(1), PLUGIN, [0], n_steps=50)
    assert np.array_equal(a["tau"], b["tau"])


@pytest.mark.parametrize("spec, needle", [
    ("no_such_pkg.mod:Law", "no_such_pkg"),
    ("dps_example_law.saturated_pd:NoSuchLaw", "NoSuchLaw"),
    ("dps_example_law.saturated_pd:SaturatedPDGains", "not a controller class"),
    ("no_such_law", "no_such_law"),
])
def test_a_bad_plugin_is_one_line_naming_it(spec, needle):
    from dps_control.controllers import make_controller
    from dps_control.plugins import law_class
    with pytest.raises(ValueError) as exc:
        law_class(spec)
    msg = str(exc.value)
    assert needle in msg and spec in msg and "\n" not in msg, msg
    with pytest.raises(ValueError, match=needle):
        make_controller(spec, VESSEL.M, VESSEL.D, VESSEL.tau_max)


def test_plugin_gains_are_validated_from_its_dataclass():
    from dps_common.schema import SettingError
    from dps_control.controllers import make_controller
    ctrl = make_controller(PLUGIN, VESSEL.M, VESSEL.D, VESSEL.tau_max, limit_fraction=0.5)
    assert ctrl.gains.limit_fraction == 0.5
    with pytest.raises(SettingError, match="limit_fraction"):
        make_controller(PLUGIN, VESSEL.M, VESSEL.D, VESSEL.tau_max, limit_fraction=1.5)
    with pytest.raises(ValueError, match="kappa"):
        make_controller(PLUGIN, VESSEL.M, VESSEL.D, VESSEL.tau_max, kappa=0.5)


def test_plugin_through_compare_core_results_beside_a_baseline():
    from dps_eval.metrics import compared_values
    from dps_eval.paired import paired_differences
    from dps_studies.compare import core_results
    results, traces = core_results(1, [PLUGIN, "pid"], [0, 1], n_steps=7000)
    assert set(results) == {PLUGIN, "pid"} and all(len(r) == 2 for r in results.values())
    assert [m["seed"] for m in results[PLUGIN]] == [0, 1]
    assert results[PLUGIN][0]["controller"] == PLUGIN
    # no integral action: the PD settles far off station in case 1's current, PID does not
    for mine, pid in zip(results[PLUGIN], results["pid"]):
        e_mine = compared_values(mine)["steady_state_error_m"]
        e_pid = compared_values(pid)["steady_state_error_m"]
        assert e_mine > 0.5 and e_mine > 10 * e_pid, (e_mine, e_pid)
    rows = paired_differences(results, None)["metrics"]["steady_state_error_m"]
    assert [(r["a"], r["b"], r["n"]) for r in rows] == [("pid", PLUGIN, 2)]
    assert rows[0]["mean"] < 0 and rows[0]["a_better"] == 2
    assert traces[PLUGIN][1].shape == (7001, 3)


def test_compare_cli_takes_a_plugin_in_memory_only():
    from dps_common.cli import UsageError
    from dps_tools.compare_runs import parse_args
    args = parse_args(["--core", "--case", "1", "--controllers", f"pid {PLUGIN}"])
    assert args.controllers == ["pid", PLUGIN]
    with pytest.raises(UsageError, match="runs with --core"):
        parse_args(["--case", "1", "--controllers", f"pid {PLUGIN}"])
    with pytest.raises(UsageError, match="no_such_pkg"):
        parse_args(["--core", "--case", "1", "--controllers", "no_such_pkg.m:L"])


def test_plugin_in_a_campaign_and_a_level3_direction(tmp_path):
    from dps_studies.campaign import run_campaign
    from dps_studies.campaign_file import CampaignError, parse_campaign
    from dps_studies.dnv_level3 import Level3Criteria, direction_level3
    camp = parse_campaign({"name": "plug", "cases": [{"case": "case1", "duration_s": 30}],
                           "controllers": [PLUGIN, "pid"], "seeds": [0, 1]}, "plug.yaml")
    total, done = run_campaign(camp, tmp_path / "camp", serial=True)
    assert (total, done) == (4, 4)
    import pyarrow.parquet as pq
    rows = [pq.read_table(p).to_pylist() for p in (tmp_path / "camp" / "rows").glob("*.parquet")]
    assert {r["controller"] for t in rows for r in t} == {PLUGIN, "pid"}
    with pytest.raises(CampaignError, match="nope.mod:X"):
        parse_campaign({"cases": [{"case": "case1", "duration_s": 30}],
                        "controllers": ["nope.mod:X"], "seeds": [0]}, "bad.yaml")
    row = direction_level3(0.0, PLUGIN, Level3Criteria(duration_s=120.0))
    assert row["theta_deg"] == 0.0 and row["intact"]["runs"] and row["failure"]["runs"]
    assert row["intact"]["dp_number"] >= row["failure"]["dp_number"]


def _ros_env(domain):
    from rosutil import ros_env
    env = ros_env(domain)
    env["PYTHONPATH"] = os.pathsep.join([str(EXAMPLE), env.get("PYTHONPATH", "")])
    return env


def _start(cmd, domain):
    import subprocess
    return subprocess.Popen(cmd, env=_ros_env(domain), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def test_plugin_as_a_ros_node_gives_the_core_tau_bit_for_bit_with_live_gains():
    """control_node with controller:=module:Class in lockstep equals the in-memory law.

    Until the live change at step 150 the whole loop equals run_core bit for bit; from step
    151 the node's tau is the in-memory law's with limit_fraction = 0.05 (so it binds);
    limit_fraction = 2 is refused with its reason; the gains are declared from the plugin's
    dataclass (wn, zeta, limit_fraction) and not those of another law (kappa).
    """
    from dps_common import schema
    from dps_control.controllers import make_controller
    from dps_control.paths import ReferenceGenerator
    from dps_loop.core import run_core
    from dps_loop.scenario import scenario
    from rclpy.parameter_client import AsyncParameterClient
    from rosutil import RosClient, executable, finish, fresh_domain, require_ros
    from test_interop import UserPlant, _set
    require_ros()
    n, seed, change = 300, 3, 150
    domain = fresh_domain()
    replies = {}
    with RosClient(domain) as ros:
        user = UserPlant(ros, seed, n)
        proc = _start([executable("dps_control", "control_node"), "--ros-args",
                       "-p", f"controller:={PLUGIN}"], domain)
        client = AsyncParameterClient(ros.node, "control_node")
        assert client.wait_for_services(timeout_sec=30)

        def on_step(k):
            if k == change:
                replies["bad"] = _set(ros, client, limit_fraction=2.0)
                replies["good"] = _set(ros, client, limit_fraction=0.05)
        user.run([proc], on_step)
        future = client.list_parameters([], 0)
        assert ros.spin_until(future.done, 20)
        names = set(future.result().result.names)
        rc, _, err = finish(proc, grace=0)
    assert rc == 0, err[-800:]
    assert {"wn", "zeta", "limit_fraction", "controller"} <= names and "kappa" not in names
    assert replies["good"] == [(True, "")]
    ok, reason = replies["bad"][0]
    assert not ok and "limit_fraction" in reason and "2.0" in reason, reason
    core = run_core(scenario(1), PLUGIN, [seed], n_steps=change + 1)
    assert np.array_equal(np.array(user.eta[:change + 1]), core["eta"][0][:change + 1])
    assert np.array_equal(np.array(user.tau[:change + 1]), core["tau"][0])
    law = make_controller(PLUGIN, VESSEL.M, VESSEL.D, VESSEL.tau_max, -VESSEL.tau_max)
    gen = ReferenceGenerator(scenario(1).path, 0.1)
    expected, saturated = [], []
    for k in range(n):
        if k == change + 1:
            law.set_gains(schema.updated(law.gains, {"limit_fraction": 0.05}))
        ref = gen.advance_to(k)
        out = law.update(user.eta[k], user.nu[k], ref.eta_d, ref.eta_d_dot)
        expected.append(out.tau[0])
        saturated.append(out.saturated[0])
    np.testing.assert_array_equal(np.array(user.tau), np.array(expected))
    assert np.any(saturated[change + 1:]), "the live limit must bind after the change"


@pytest.mark.parametrize("param, needle", [
    ("controller:=no_such_pkg.mod:Law", "no_such_pkg"),
    ("limit_fraction:=0.0", "limit_fraction"),
])
def test_control_node_refuses_a_bad_plugin_or_gain_in_one_line(param, needle):
    import subprocess

    from rosutil import executable, fresh_domain, require_ros
    require_ros()
    cmd = [executable("dps_control", "control_node"), "--ros-args",
           "-p", f"controller:={PLUGIN}", "-p", param]
    res = subprocess.run(cmd, env=_ros_env(fresh_domain()), capture_output=True, text=True,
                         timeout=60)
    lines = [line for line in res.stderr.strip().splitlines() if line.strip()]
    assert res.returncode == 2 and len(lines) == 1 and needle in lines[0], res.stderr
    assert "Traceback" not in res.stderr
