"""Sensors and observer through ROS: scripts/run_case.sh --observer equals the core bit for bit.

One short lockstep run of case 1 with RAFC on the observer (sensor_node, observer_node,
the controller remapped to state_estimate) and a DGNSS dropout from a parameter file; the
recorded states, estimates and commands must equal dps_loop.core.run_core with
measurement "observer" and the same fault, and the bag and metrics.json must hold what
the issue asks for.
"""
import json
import subprocess

import numpy as np
import pytest
from rosutil import REPO, fresh_domain, require_ros, ros_env

RUN_CASE = str(REPO / "scripts" / "run_case.sh")
SEED = 2
DURATION = 150.0
DROP = (40.0, 70.0)


@pytest.fixture(scope="module", autouse=True)
def _ros():
    require_ros()


@pytest.fixture(scope="module", params=[False, True], ids=["processes", "composed"])
def observer_run(request, tmp_path_factory):
    """Run case 1 with sensors and observer, one process per node and composed."""
    base = tmp_path_factory.mktemp("obs")
    params = base / "faults.yaml"
    params.write_text("sensor_node:\n  ros__parameters:\n    faults: ['time_s=%g until_s=%g "
                      "sensor=gnss mode=dropout']\n" % DROP)
    out = base / "run"
    res = subprocess.run([RUN_CASE, "--out", str(out), "--observer", "--seed", str(SEED),
                          "--duration", str(DURATION), "--params", str(params),
                          *(["--composed"] if request.param else [])],
                         env=ros_env(fresh_domain()), capture_output=True, text=True,
                         timeout=900)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return out


def test_lockstep_run_with_the_observer_equals_the_core_bit_for_bit(observer_run):
    from dps_bag import read_topic_arrays
    from dps_common.faults import Fault
    from dps_loop.core import run_core
    from dps_loop.scenario import scenario
    bag = observer_run / "bag"
    n = int(round(DURATION / 0.1))
    sc = scenario("case1", measurement="observer",
                  faults=(Fault(time_s=DROP[0], until_s=DROP[1], sensor="gnss",
                                mode="dropout"),))
    core = run_core(sc, "rafc", [SEED], n_steps=n)

    def first(arrays, key):
        _, idx = np.unique(arrays["step"], return_index=True)
        return arrays["step"][idx], arrays[key][idx]

    steps, eta = first(read_topic_arrays(bag, "state"), "eta")
    assert steps[0] == 0 and len(steps) >= n
    np.testing.assert_array_equal(eta[:n + 1], core["eta"][0])
    steps, eta_hat = first(read_topic_arrays(bag, "state_estimate"), "eta")
    np.testing.assert_array_equal(steps[:n], np.arange(n))
    np.testing.assert_array_equal(eta_hat[:n], core["eta_hat"][0])
    _, nu_hat = first(read_topic_arrays(bag, "state_estimate"), "nu")
    np.testing.assert_array_equal(nu_hat[:n], core["nu_hat"][0])
    _, tau = first(read_topic_arrays(bag, "tau"), "tau")
    np.testing.assert_array_equal(tau[:n], core["tau"][0])
    # the estimated slowly varying load, earth frame, on state_estimate/bias
    bias = read_topic_arrays(bag, "state_estimate/bias")
    steps_b = np.round(bias["t"] / 0.1).astype(int)
    _, idx = np.unique(steps_b, return_index=True)
    np.testing.assert_array_equal(steps_b[idx][:n], np.arange(n))
    b = np.stack([bias[f"wrench.{k}"][idx] for k in ("force.x", "force.y", "torque.z")], 1)
    np.testing.assert_array_equal(b[:n], core["bias"][0][:n])
    meas = read_topic_arrays(bag, "sensors/measurement")
    _, valid = first(meas, "gnss_valid")
    np.testing.assert_array_equal(valid[:n], core["gnss_valid"])
    _, drop = first(meas, "gnss_dropout")
    np.testing.assert_array_equal(drop[:n], core["gnss_dropout"])
    assert drop[:n].sum() == int(round((DROP[1] - DROP[0]) / 0.1))
    # the standard messages: a fix each second outside the dropout, a heading each step
    gnss = read_topic_arrays(bag, "sensors/gnss")
    fixes = np.unique(gnss["t"])
    assert len(fixes[fixes < n * 0.1 - 1e-6]) == int(core["gnss_valid"].sum())
    cov = gnss["pose.covariance"][0]
    assert cov[0] == pytest.approx(0.02 ** 2 + 0.035 ** 2) and cov[7] == cov[0]
    gyro = read_topic_arrays(bag, "sensors/gyro")
    assert len(gyro["t"]) >= n


def test_metrics_hold_estimation_errors_dropouts_and_thrust_variation(observer_run):
    m = json.loads((observer_run / "metrics.json").read_text())
    est = m["estimation"]
    whole = est["whole_run"]
    assert whole["n"] >= int(round(DURATION / 0.1))
    assert 0.0 < whole["position_m"]["rms"] < 0.5
    assert 0.0 < whole["heading_deg"]["rms"] < 1.0
    assert whole["position_m"]["max"] >= whole["position_m"]["rms"]
    (drop,) = est["dropouts"]
    assert drop["sensor"] == "gnss"
    assert drop["start_s"] == pytest.approx(DROP[0]) and drop["end_s"] == pytest.approx(DROP[1])
    assert drop["n"] == int(round((DROP[1] - DROP[0]) / 0.1))
    tv = m["thrust_variation"]["sum_abs_dtau"]
    assert len(tv) == 3 and all(v > 0 for v in tv)
    assert (observer_run / "estimate.png").is_file()
    assert "Estimation error" in (observer_run / "metrics.md").read_text()
