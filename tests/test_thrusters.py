"""The thruster model (dps_common.thrusters layouts, dps_sim.thrusters.ThrusterPlant).

Oracles: the analytic first-order propeller response, the analytic surge response of the
hull to that thrust (a linear ODE with exponential forcing), the published configuration
matrix of the Northern Clipper layout, the slew-rate geometry of an azimuth.
"""
import math
from dataclasses import replace

import numpy as np
import pytest
from dps_common.faults import Fault
from dps_common.thrusters import layout_from_mapping, load_layout
from dps_common.vessel import default_vessel
from dps_sim.environment import EnvironmentConfig
from dps_sim.plant import PlantConfig
from dps_sim.thrusters import ThrusterPlant

VESSEL = default_vessel()

CALM = PlantConfig(environment=EnvironmentConfig(enabled=False))


def test_default_layout_is_the_published_northern_clipper():
    lay = load_layout(None)
    # Fossen's supply.py: K, n_max, T_max = 200 kN per tunnel, 799 kN per main propeller
    assert lay.K.tolist() == [3.2, 3.2, 3.2, 3.2, 31.2, 31.2]
    assert lay.n_max.tolist() == [250.0] * 4 + [160.0] * 2
    assert lay.T_max.round(-2).tolist() == [200000.0] * 4 + [798700.0] * 2
    assert lay.T_n.tolist() == [1.0] * 6
    # the published configuration matrix (rows X, Y, N)
    published = np.array([[0, 0, 0, 0, 1, 1], [1, 1, 1, 1, 0, 0],
                          [30, 22, -22, -30, -8, 8]], dtype=float)
    assert np.array_equal(lay.force_matrix(lay.alpha0), published)


def test_bad_layout_entries_give_one_line_errors():
    good = {"name": "a", "type": "tunnel", "x": 1.0, "y": 0.0, "K": 1.0, "n_max": 10.0}
    cases = [({"thrusters": []}, "non-empty"),
             ({"thrusters": [dict(good, K=-1.0)]}, "K"),
             ({"thrusters": [dict(good, type="jet")]}, "jet"),
             ({"thrusters": [good, good]}, "used twice"),
             ({"thrusters": [dict(good, type="azimuth", alpha_min_deg=-100.0,
                                  alpha_max_deg=100.0)]}, "180 deg"),
             ({"thrusters": [good], "colour": 1}, "colour")]
    for data, word in cases:
        with pytest.raises(ValueError) as err:
            layout_from_mapping(data, "my.yaml")
        text = str(err.value)
        assert "\n" not in text and "my.yaml" in text and word in text, text
    with pytest.raises(ValueError, match="cannot read"):
        load_layout("/nonexistent/thrusters.yaml")


def test_propeller_speed_and_surge_follow_the_analytic_first_order_response():
    """From rest, both mains at n_c: n_k = n_c (1 - exp(-t/T_n)) exactly.

    The surge speed matches the closed-form solution of M11 u' + D11 u = 2 K n(t)^2 to RK4
    accuracy.
    """
    lay = load_layout(None)
    p = ThrusterPlant(CALM, [0], layout=lay)
    n_c, T = 120.0, 1.0
    cmd = np.array([0, 0, 0, 0, n_c, n_c], dtype=float)
    dt, steps = p.dt, 200
    us, ns = [], []
    for _ in range(steps):
        p.step_thrusters(cmd)
        us.append(p.nu[0, 0])
        ns.append(p.rpm[0, 4])
    t = dt * np.arange(1, steps + 1)
    assert np.allclose(ns, n_c * (1 - np.exp(-t / T)), rtol=0, atol=1e-9)
    F = 2 * 31.2 * n_c ** 2
    a, b = VESSEL.D[0, 0] / VESSEL.M[0, 0], 1.0 / VESSEL.M[0, 0]

    def part(c):  # response to e^{-c t} from rest
        return (np.exp(-c * t) - np.exp(-a * t)) / (a - c)
    u_exact = b * F * (part(0.0) - 2 * part(1 / T) + part(2 / T))
    err = np.max(np.abs(np.array(us) - u_exact))
    # a force held over each step at its start value (zero-order hold) would be off by
    # about F dt / (2 M11) per step of the thrust's rise: the stage forces matter
    zoh = np.zeros(steps)
    u = 0.0
    for k in range(steps):
        Fk = F * (1 - math.exp(-k * dt / T)) ** 2
        u = (u - Fk / VESSEL.D[0, 0]) * math.exp(-a * dt) + Fk / VESSEL.D[0, 0]
        zoh[k] = u
    assert err < 1e-7 * np.max(u_exact), err
    assert np.max(np.abs(zoh - u_exact)) > 100 * err
    assert abs(p.nu[0, 1]) < 1e-15 and abs(p.nu[0, 2]) < 1e-15, "pure surge"


def test_commands_are_clipped_to_the_speed_limits_and_faults_act():
    lay = load_layout(None)
    faults = (Fault(time_s=1.0, mode="zero", thruster=0),
              Fault(time_s=1.0, until_s=2.0, mode="stuck", thruster=4))
    p = ThrusterPlant(CALM, [0], layout=lay, faults=faults)
    cmd = np.array([400.0, -400.0, 100.0, 100.0, 500.0, 100.0])
    for _ in range(10):                       # t = 0 .. 1 s
        p.step_thrusters(cmd)
    assert np.all(np.abs(p.rpm_cmd[0]) <= lay.n_max)
    assert p.rpm_cmd[0, 0] == 250.0 and p.rpm_cmd[0, 1] == -250.0 and p.rpm_cmd[0, 4] == 160.0
    assert p.available[0].tolist() == [False, True, True, True, False, True]
    assert p.thrust[0, 0] == 0.0, "failed to zero: no thrust at once"
    stuck = p.rpm[0, 4]
    for _ in range(10):                       # t = 1 .. 2 s
        p.step_thrusters(-cmd)
        assert p.rpm[0, 0] == 0.0
    assert p.rpm[0, 4] == stuck, "stuck: keeps the speed it had when it failed"
    assert p.available[0, 4], "the stuck fault ends at 2 s"
    p.step_thrusters(-cmd)
    assert p.rpm[0, 4] < stuck, "recovered: follows its command again"
    with pytest.raises(ValueError, match="thruster 9 does not exist"):
        ThrusterPlant(CALM, [0], layout=lay, faults=(Fault(0.0, "zero", thruster=9),))


def test_azimuth_turns_at_its_slew_rate_the_short_way():
    lay = layout_from_mapping({"thrusters": [
        {"name": "az", "type": "azimuth", "x": -30.0, "y": 0.0, "K": 10.0, "n_max": 100.0,
         "slew_deg_s": 10.0, "alpha0_deg": 170.0},
        {"name": "sector", "type": "azimuth", "x": 30.0, "y": 0.0, "K": 10.0, "n_max": 100.0,
         "alpha_min_deg": -45.0, "alpha_max_deg": 45.0, "slew_deg_s": 5.0}]})
    p = ThrusterPlant(CALM, [0], layout=lay)
    target = np.radians([-170.0, 90.0])          # full turn: 20 deg the short way; sector: 45
    for k in range(1, 31):
        p.step_thrusters([50.0, 50.0], target)
        want0 = 170.0 + min(10.0 * 0.1 * k, 20.0)
        got0 = math.degrees(p.alpha[0, 0]) % 360.0
        assert got0 == pytest.approx(want0 % 360.0, abs=1e-9)
        assert math.degrees(p.alpha[0, 1]) == pytest.approx(min(0.5 * k, 45.0), abs=1e-9)
    assert p.rpm_cmd[0].tolist() == [50.0, 50.0]
    # the force follows the angle: B(alpha) T
    tau = p.applied_force()[0]
    a = p.alpha[0]
    T = p.thrust[0]
    want = sum(T[i] * np.array([math.cos(a[i]), math.sin(a[i]),
                                lay.x[i] * math.sin(a[i]) - lay.y[i] * math.cos(a[i])])
               for i in range(2))
    assert np.allclose(tau, want, rtol=1e-12, atol=1e-6)


def test_thruster_plant_refuses_a_generalized_force_and_bad_commands():
    p = ThrusterPlant(CALM, [0])
    with pytest.raises(TypeError, match="step_thrusters"):
        p.step(np.zeros(3))
    with pytest.raises(ValueError, match="rpm_cmd must have shape"):
        p.step_thrusters(np.zeros(5))
    with pytest.raises(ValueError, match="finite"):
        p.step_thrusters([np.nan] * 6)


def test_batch_of_vessels_is_independent_of_its_neighbours():
    cfg = replace(CALM, environment=EnvironmentConfig())
    one = ThrusterPlant(cfg, [3])
    two = ThrusterPlant(cfg, [5, 3])
    cmd = np.array([50.0, -50.0, 30.0, 0.0, 100.0, 90.0])
    for _ in range(50):
        one.step_thrusters(cmd)
        two.step_thrusters(cmd)
    assert np.array_equal(one.eta[0], two.eta[1])
