"""Tests of the dps_control pure core: fuzzy basis, controllers, reference model, paths.

Closed-loop tests run the controllers against dps_sim.plant.Plant (RK4, spec section 2).
Each test is written so that it fails when the behaviour it names breaks.
"""
import math

import numpy as np
import pytest
from dps_common import schema
from dps_common.marine import rotation, wrap_angle
from dps_control import fuzzy
from dps_control.plugins import gains_class
from dps_control.controllers import (
    CONTROLLERS,
    PAPER_DELTA_MAX,
    ControlOutput,
    make_controller,
)
from dps_control.paths import (
    PathError,
    PathSchedule,
    ReferenceGenerator,
    case1_path,
    case2_path,
    case_duration,
    load_path,
    reference_trajectory,
    save_path,
)
from dps_control.reference import ReferenceModel

NC_M = np.diag([5.3122e6, 8.2831e6, 3.7454e9])
NC_D = np.array([[5.0242e4, 0.0, 0.0], [0.0, 2.7229e5, -4.3933e6], [0.0, -4.3933e6, 4.1894e8]])
NC_TAU_MAX = np.array([2.268e6, 2.272e6, 3.674e6])
DT = 0.1


def ctrl(name, **kw):
    return make_controller(name, NC_M, NC_D, NC_TAU_MAX, **kw)


# ----------------------------------------------------------------------------- fuzzy basis
def test_memberships_partition_of_unity():
    x = np.linspace(-1.5, 1.5, 30001)
    mu = fuzzy.memberships(x)
    assert mu.shape == (x.size, 5)
    assert np.all(mu >= 0) and np.all(mu <= 1)
    np.testing.assert_allclose(mu.sum(axis=-1), 1.0, atol=1e-12)
    assert np.all((mu > 0).sum(axis=-1) <= 2)
    np.testing.assert_allclose(fuzzy.memberships(fuzzy.CENTRES), np.eye(5), atol=1e-15)
    # shoulders: beyond the ends the outer sets stay at 1
    np.testing.assert_array_equal(fuzzy.memberships([-7.0, 3.0]),
                                  [[1, 0, 0, 0, 0], [0, 0, 0, 0, 1]])
    # triangles: half-width 0.5
    np.testing.assert_allclose(fuzzy.memberships(0.25), [0, 0, 0.5, 0.5, 0])
    np.testing.assert_allclose(fuzzy.memberships(-0.1), [0, 0.2, 0.8, 0, 0])
    # arbitrary batch dims
    assert fuzzy.memberships(np.zeros((4, 3, 2))).shape == (4, 3, 2, 5)


def test_basis_normalised_on_grid():
    g = np.linspace(-1.2, 1.2, 241)
    E, Ed = np.meshgrid(g, g, indexing="ij")
    xi = fuzzy.basis(E, Ed)
    assert xi.shape == (241, 241, 25)
    assert np.all(xi >= 0)
    np.testing.assert_allclose(xi.sum(axis=-1), 1.0, atol=1e-12)
    # product t-norm: rule 5 j + k is mu_j(e) mu_k(edot)
    me, md = fuzzy.memberships(0.3), fuzzy.memberships(-0.8)
    np.testing.assert_allclose(fuzzy.basis(0.3, -0.8), np.outer(me, md).ravel(), atol=1e-15)


def test_rule_table_symmetry_and_values():
    o = fuzzy.consequent_table()
    assert o.shape == (25,)
    T = o.reshape(5, 5)
    np.testing.assert_array_equal(T, -T[::-1, ::-1])          # (j,k) -> (4-j, 4-k)
    np.testing.assert_array_equal(T, T.T)                     # e and edot enter alike
    c = fuzzy.CENTRES
    for j in range(5):
        for k in range(5):
            assert T[j, k] == np.clip(c[j] + c[k], -1, 1)
    assert T[2, 2] == 0 and T[4, 4] == 1 and T[0, 0] == -1 and T[3, 3] == 1 and T[0, 4] == 0
    assert 3 * (5 + 5 + 5) == 45                               # MFs: 5 e + 5 edot + 5 out, 3 DOF


def test_defuzzifier_hand_cases():
    o = fuzzy.consequent_table()
    c = fuzzy.CENTRES
    for j in range(5):                                         # at centres: exact consequents
        for k in range(5):
            assert fuzzy.defuzzify(o, fuzzy.basis(c[j], c[k])) == pytest.approx(o[5 * j + k])
    # midpoint between (0,0)->0 and (0.5,0)->0.5
    assert fuzzy.defuzzify(o, fuzzy.basis(0.25, 0.0)) == pytest.approx(0.25)
    # centre of the cell (0,0),(0,.5),(.5,0),(.5,.5): (0 + .5 + .5 + 1)/4
    assert fuzzy.defuzzify(o, fuzzy.basis(0.25, 0.25)) == pytest.approx(0.5)
    # saturated cell: all four corners clip to 1
    assert fuzzy.defuzzify(o, fuzzy.basis(0.75, 0.75)) == pytest.approx(1.0)
    # (0.75, -0.75): corners o(.5,-.5)=0, o(.5,-1)=-.5, o(1,-.5)=.5, o(1,-1)=0
    assert fuzzy.defuzzify(o, fuzzy.basis(0.75, -0.75)) == pytest.approx(0.0)
    # inside the unclipped region the fuzzy system is exactly linear: e_n + edot_n
    assert fuzzy.defuzzify(o, fuzzy.basis(0.1, -0.35)) == pytest.approx(-0.25)


def test_fuzzy_controller_is_pd_near_origin():
    c = ctrl("fuzzy")
    Kp, Kd = c.Kp, c.Kd
    np.testing.assert_allclose(Kp, NC_M.diagonal() * np.array([0.2, 0.2, 0.1]) ** 2)
    np.testing.assert_allclose(Kd, 2 * np.array([0.9, 0.9, 1.0]) * np.array([0.2, 0.2, 0.1])
                               * NC_M.diagonal() - NC_D.diagonal())
    np.testing.assert_allclose(c.lam, Kp / Kd)
    e = np.array([0.5, -0.3, 0.004])
    nu = np.array([0.05, 0.02, -0.0005])
    out = c.update(e, nu, np.zeros(3), np.zeros(3))        # heading 0.004 rad: J ~ I
    e_b = rotation(0.004).T @ e
    np.testing.assert_allclose(out.tau[0], -(Kp * e_b + Kd * nu), rtol=1e-9)
    assert out.tau.shape == (1, 3) and out.saturated.dtype == bool
    # far away: saturates at U
    out = c.update([100.0, 0, 0], np.zeros(3), np.zeros(3), np.zeros(3))
    assert out.tau[0, 0] == -NC_TAU_MAX[0] and out.saturated[0, 0]


def test_errors_use_body_frame_and_wrapped_heading():
    for name in CONTROLLERS:
        c = ctrl(name)
        # vessel heading east (90 deg), 1 m north of the target: target lies to starboard
        out = c.update([1.0, 0.0, math.pi / 2], np.zeros(3), np.zeros(3), np.zeros(3))
        assert out.tau[0, 1] > 0 and abs(out.tau[0, 0]) < 1e-6 * NC_TAU_MAX[0], name
        c.reset()
        # heading 179 deg, target -179 deg: error is -2 deg, push to +yaw (short way)
        out = c.update([0, 0, math.radians(179)], np.zeros(3), [0, 0, math.radians(-179)],
                       np.zeros(3))
        assert out.tau[0, 2] > 0, name
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(0.3) == 0.3 and wrap_angle(-3.0) == -3.0       # in range: unchanged


# ----------------------------------------------------------------------------- adaptation
def test_projection_keeps_consequents_in_bounds_million_updates():
    B, steps = 1000, 1000
    c = make_controller("afc", NC_M, NC_D, NC_TAU_MAX, batch=B, t_leak_s=0.0)
    lo = -np.array(PAPER_DELTA_MAX)[None, :, None]
    hi = np.array(PAPER_DELTA_MAX)[None, :, None]
    rng = np.random.default_rng(7)
    hit_lo = hit_hi = False
    n_proj = 0
    for _ in range(steps):
        eta = rng.normal(0, 30.0, (B, 3))
        nu = rng.normal(0, 1.0, (B, 3)) * rng.choice([1.0, 1e3], (B, 1))
        out = c.update(eta, nu, np.zeros(3), np.zeros(3))
        th = c.theta
        assert np.all(th >= lo) and np.all(th <= hi)
        assert np.all(out.status["theta_min"] >= lo[..., 0])
        assert np.all(out.status["theta_max"] <= hi[..., 0])
        n_proj += int(out.status["projection_active"].sum())
        hit_lo |= bool(np.any(th == lo))
        hit_hi |= bool(np.any(th == hi))
    # the updates really were adversarial: the box was hit on both sides
    assert hit_lo and hit_hi and n_proj > 1000
    assert np.all(np.isfinite(out.tau)) and np.all(np.abs(out.tau) <= NC_TAU_MAX)


def test_projection_active_flag_is_per_dof():
    c = ctrl("afc", delta_max=(PAPER_DELTA_MAX[0], PAPER_DELTA_MAX[1], 3.7e6),
             delta_min=(-PAPER_DELTA_MAX[0], -PAPER_DELTA_MAX[1], -3.7e6), t_leak_s=0.0)
    nu = [0.0, 0.0, 0.6 * c.Edot[2]]     # edot_n = 0.6: rules (0, 0.5) and (0, 1), unsaturated
    out = c.update(np.zeros(3), nu, np.zeros(3), np.zeros(3))
    assert out.status["projection_active"].tolist() == [[False, False, False]]
    for _ in range(100):   # s > 0: those yaw rules are pushed down onto delta_min_yaw
        out = c.update(np.zeros(3), nu, np.zeros(3), np.zeros(3))
    assert not out.saturated.any()
    assert out.status["projection_active"].tolist() == [[False, False, True]]
    assert c.theta[0, 2].min() == -3.7e6 and out.status["theta_min"][0, 2] == -3.7e6


def test_anti_windup_freezes_adaptation_only_in_the_pushing_direction():
    for name in ("afc", "rafc"):
        c = ctrl(name, t_leak_s=0.0)
        c.theta[:] = 5e6                     # every rule commands +5e6 > tau_max: saturated high
        before = c.theta.copy()
        # vessel short of the target (e < 0, s < 0): the update would push tau further up
        for _ in range(100):
            out = c.update([-5.0, -5.0, -0.05], np.zeros(3), np.zeros(3), np.zeros(3))
        assert out.saturated.all()
        np.testing.assert_array_equal(c.theta, before)
        assert np.all(c.n_blocked == 100)
        # vessel beyond the target (s > 0): the update pulls tau back and must run
        out = c.update([5.0, 5.0, 0.05], np.zeros(3), np.zeros(3), np.zeros(3))
        assert np.all(out.saturated) and np.all(c.theta <= before) and np.any(c.theta < before)
        assert np.all(c.theta.sum(axis=-1) < before.sum(axis=-1))
    # integral controllers: no integration while saturated in the pushing direction
    for name in ("pid", "mcf"):
        c = ctrl(name)
        for _ in range(200):
            out = c.update([-50.0, 0.0, 0.0], np.zeros(3), np.zeros(3), np.zeros(3))
        assert out.saturated[0, 0]
        state = c.z if name == "pid" else c.integral
        assert state[0, 0] == 0.0, name
        for _ in range(10):                  # unsaturated small error: integrates
            c.update([-0.5, 0.0, 0.0], np.zeros(3), np.zeros(3), np.zeros(3))
        state = c.z if name == "pid" else c.integral
        assert state[0, 0] != 0.0, name


def test_leakage_pulls_theta_back_to_theta0():
    c = ctrl("afc", t_leak_s=100.0)
    c.theta[:] = c.theta0 + 1e5
    for _ in range(1000):                    # 100 s at zero error: no adaptation, only leakage
        c.update(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    dev = (c.theta - c.theta0)[0]
    np.testing.assert_allclose(dev, 1e5 * (1 - 0.1 / 100.0) ** 1000, rtol=1e-9)
    c2 = ctrl("afc", t_leak_s=0.0)
    c2.theta[:] = c2.theta0 + 1e5
    for _ in range(100):
        c2.update(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(c2.theta - c2.theta0, 1e5)


def test_rafc_gains_and_robust_term():
    c = ctrl("rafc")
    np.testing.assert_allclose(c.k_rc, 0.3 * c.U / c.Edot)            # g = 1
    np.testing.assert_allclose(c.gamma, 0.3 * c.Kp * c.wn / c.lam)   # spec default
    c2 = ctrl("rafc", hinf_gamma=(2.0, 1.0, 0.5), kappa=0.6)
    np.testing.assert_allclose(c2.k_rc, 0.6 * np.array([5 / 8, 1.0, 2.5]) * c2.U / c2.Edot)
    e, nu = np.array([0.4, -0.2, 0.003]), np.array([0.01, 0.02, 0.0001])
    a = ctrl("afc").update(e, nu, np.zeros(3), np.zeros(3))
    r = ctrl("rafc").update(e, nu, np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(r.status["delta_rc"], c.k_rc * r.status["s"])
    np.testing.assert_allclose(r.tau_cmd, a.tau_cmd - r.status["delta_rc"])
    assert np.all(a.status["delta_rc"] == 0)


def test_batch_matches_single():
    rng = np.random.default_rng(3)
    states = rng.normal(0, [5, 5, 0.1], (20, 4, 3))
    nus = rng.normal(0, [0.2, 0.2, 0.002], (20, 4, 3))
    for name in CONTROLLERS:
        cb = ctrl(name, batch=4)
        cs = [ctrl(name) for _ in range(4)]
        for k in range(20):
            ob = cb.update(states[k], nus[k], np.zeros(3), np.zeros(3))
            for b in range(4):
                o1 = cs[b].update(states[k, b], nus[k, b], np.zeros(3), np.zeros(3))
                np.testing.assert_allclose(ob.tau[b], o1.tau[0], rtol=1e-12, atol=1e-6)
        assert set(ob.status) == {"s", "delta_rc", "theta_min", "theta_max", "theta_norm",
                                  "projection_active"}
        for v in ob.status.values():
            assert v.shape == (4, 3)
        assert isinstance(ob, ControlOutput)


def test_reset_restores_initial_state():
    for name in CONTROLLERS:
        c = ctrl(name)
        first = c.update([3.0, -2.0, 0.02], [0.1, 0, 0], np.zeros(3), np.zeros(3)).tau.copy()
        for _ in range(50):
            c.update([3.0, -2.0, 0.02], [0.1, 0, 0], np.zeros(3), np.zeros(3))
        c.reset()
        again = c.update([3.0, -2.0, 0.02], [0.1, 0, 0], np.zeros(3), np.zeros(3)).tau
        np.testing.assert_array_equal(first, again)


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("name,kw,needle", [
    ("lqr", {}, "lqr"),
    ("afc", {"gamma_factor": float("nan")}, "gamma_factor"),
    ("afc", {"gamma_factor": -0.1}, "gamma_factor"),
    ("rafc", {"kappa": float("inf")}, "kappa"),
    ("rafc", {"kappa": -1.0}, "kappa"),
    ("pid", {"ki_factor": -1.0}, "ki_factor"),
    ("fuzzy", {"wn": (0.0, 0.2, 0.1)}, "fuzzy.wn = [0.0, 0.2, 0.1]: surge must be >= 0.0001"),
    ("fuzzy", {"wn": (0.2, float("nan"), 0.1)}, "sway must be finite"),
    ("mcf", {"zeta": (0.9, 0.9, -1.0)}, "yaw must be >= 0.001"),
    ("fuzzy", {"wn_surge": 0.2}, "wn_surge"),
    ("afc", {"delta_min": (-9e6, 1e7, -1e7)}, "afc.delta_min"),
    ("afc", {"delta_max": (9e6, 8e6, -2e7)}, "yaw must be < delta_max yaw"),
    ("afc", {"t_leak_s": -5.0}, "t_leak_s"),
    ("afc", {"no_such_gain": 1.0}, "no_such_gain"),
    ("afc", {"kappa": 0.3}, "kappa"),                  # only rafc has kappa
    ("rafc", {"hinf_gamma": (1.0, 1.0, "big")}, "hinf_gamma"),
])
def test_bad_parameters_raise_one_line(name, kw, needle):
    with pytest.raises(ValueError) as exc:
        make_controller(name, NC_M, NC_D, NC_TAU_MAX, **kw)
    msg = str(exc.value)
    assert needle in msg and "\n" not in msg


@pytest.mark.parametrize("kw,needle", [
    ({"tau_min": NC_TAU_MAX}, "tau_min = [2268000.0, 2272000.0, 3674000.0]: surge"),
    ({"tau_min": [-1.0, 3e6, -1.0]}, "tau_min = [-1.0, 3000000.0, -1.0]: sway must be <"),
    ({"tau_max": [1.0, float("nan"), 1.0]}, "sway"),
    ({"dt": 0.0}, "dt"),
    ({"batch": 0}, "batch"),
    ({"t_leak_s": 0.05}, "t_leak_s"),
])
def test_bad_limits_raise_one_line(kw, needle):
    args = dict(M=NC_M, D=NC_D, tau_max=NC_TAU_MAX)
    args.update(kw)
    with pytest.raises(ValueError) as exc:
        make_controller("rafc", **args)
    assert needle in str(exc.value) and "\n" not in str(exc.value)


def test_non_finite_state_is_rejected_without_touching_the_state():
    for name in CONTROLLERS:
        c = ctrl(name)
        c.update([1.0, 2.0, 0.1], [0.1, 0.0, 0.0], np.zeros(3), np.zeros(3))
        snap = {k: np.copy(v) for k, v in vars(c).items() if isinstance(v, np.ndarray)}
        for bad in ([np.nan, 0, 0], [0, np.inf, 0]):
            with pytest.raises(ValueError) as exc:
                c.update(bad, np.zeros(3), np.zeros(3), np.zeros(3))
            assert "eta" in str(exc.value) and "\n" not in str(exc.value)
            with pytest.raises(ValueError):
                c.update(np.zeros(3), np.zeros(3), np.zeros(3), bad)
        for k, v in snap.items():
            np.testing.assert_array_equal(getattr(c, k), v, err_msg=f"{name}.{k}")


def test_gain_schemas_are_complete():
    for name in CONTROLLERS:
        rows = schema.settings(gains_class(name))
        c = ctrl(name)
        assert c.name == name and type(c.gains) is gains_class(name)
        for row in rows:
            s = row.spec
            assert s.min < s.max and row.spec.description and isinstance(s.unit, str), row
            for v in np.atleast_1d(row.default):
                assert s.min <= v <= s.max, row
            assert s.live, f"{name}.{row.name}: every gain may change while running"
            assert getattr(c.gains, row.name) == row.default
    assert gains_class("rafc")().kappa == 0.3
    assert gains_class("rafc")().delta_max[2] == 1.5025e7
    assert gains_class("afc")().delta_min[0] == -9.3435e6
    c = ctrl("rafc", wn=(0.1, 0.15, 0.08), kappa=0.5)
    assert c.gains.wn[1] == 0.15 and c.gains.kappa == 0.5
    out = c.update(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError):
        c.update(np.zeros((2, 3)), np.zeros(3), np.zeros(3), np.zeros(3))
    assert out.tau.shape == (1, 3)


# ----------------------------------------------------------------------------- closed loop
def _plant(env, seeds, uncertainty=0.0):
    from dps_sim.environment import EnvironmentConfig
    from dps_sim.plant import Plant, PlantConfig
    cfg = PlantConfig(dt=DT, M=NC_M, D=NC_D, tau_min=-NC_TAU_MAX, tau_max=NC_TAU_MAX,
                      uncertainty=uncertainty, environment=EnvironmentConfig(enabled=env))
    return Plant(cfg, seeds=list(seeds))


def _closed_loop(controllers, table, T, env, seed=0):
    """Run each controller (B = 1) on its own copy of the same plant.

    One batched Plant with identical seeds, so every vessel sees the same waves and current.
    """
    n = int(round(T / DT))
    p = _plant(env, [seed] * len(controllers))
    eta_d, eta_d_dot, _ = reference_trajectory(table, DT, n)
    etas = np.empty((n, len(controllers), 3))
    sats = np.zeros((len(controllers), 3))
    tau = np.zeros((len(controllers), 3))
    for k in range(n):
        eta, nu = p.eta, p.nu
        etas[k] = eta
        for b, c in enumerate(controllers):
            out = c.update(eta[b], nu[b], eta_d[k], eta_d_dot[k])
            tau[b] = out.tau[0]
            sats[b] += out.saturated[0]
        p.step(tau)
    return etas, sats / n


def _overshoot(etas, table, T):
    """Per step and axis with |step| >= 1 m: max(0, max sign(step)(eta - r_k)) (spec sec. 6)."""
    rows = []
    for k in range(1, table.shape[0]):
        t0 = table[k, 0]
        t1 = table[k + 1, 0] if k + 1 < table.shape[0] else T
        if t0 >= T:
            break
        w = etas[int(round(t0 / DT)):int(round(t1 / DT))]
        for a in (0, 1):
            st = table[k, 1 + a] - table[k - 1, 1 + a]
            if abs(st) >= 1.0:
                rows.append(np.maximum(0.0, (np.sign(st) * (w[..., a] - table[k, 1 + a])).max(0)))
    return np.array(rows)                                   # (pairs, controllers)


def test_closed_loop_10m_step_all_controllers_settle():
    table = np.array([[0.0, 0.0, 0.0, 0.0], [10.0, 10.0, 0.0, 0.0]])
    T = 420.0
    controllers = [ctrl(n) for n in CONTROLLERS]
    etas, sats = _closed_loop(controllers, table, T, env=False)
    t = np.arange(etas.shape[0]) * DT
    late = t >= 60.0          # measured: inside 0.5 m from t = 34-35 s (step at t = 10 s)
    for b, name in enumerate(CONTROLLERS):
        x, y, psi = etas[:, b, 0], etas[:, b, 1], etas[:, b, 2]
        assert np.all(np.abs(x[late] - 10.0) < 0.5), name        # settled 50 s after the step
        assert abs(x[-1] - 10.0) < 0.02, name                    # and converged
        assert np.all(np.abs(y) < 0.05) and np.all(np.abs(psi) < 1e-3), name
        assert x.max() < 10.5, name          # measured overshoot 0.11 (rafc) ... 0.40 m (pid)
        assert np.all(np.isfinite(etas[:, b])), name


def test_adaptive_controllers_reduce_overshoot_with_environment():
    """Adaptive controllers overshoot less than the fixed fuzzy one in the case-1 environment.

    Case-1 environment (waves + wind + current ramp over 900 s, seed 0): first 7 waypoint
    steps of Table 3 (40 min). Measured (seed 0) overshoot mean / max over the 14 step-axis
    pairs: fuzzy 0.256 / 0.577 m, AFC 0.162 / 0.264 m, RAFC 0.112 / 0.179 m (MCF 0.300 / 0.379,
    PID 0.311 / 0.394; full-path numbers in docs/departures.md).
    """
    table = case1_path()[:8]
    T = float(table[-1, 0] + 300.0)
    names = ("fuzzy", "afc", "rafc")
    controllers = [ctrl(n) for n in names]
    etas, sats = _closed_loop(controllers, table, T, env=True)
    ov = _overshoot(etas, table, T)
    mean, peak = ov.mean(axis=0), ov.max(axis=0)
    fz, afc, rafc = mean
    assert afc < 0.8 * fz and rafc < 0.8 * fz, mean
    assert rafc < afc, mean
    assert peak[1] < peak[0] and peak[2] < peak[0], peak
    assert np.all(np.isfinite(etas)) and np.all(sats[:, :2] < 0.01)
    # every controller really arrives (zero overshoot must not come from never arriving):
    # mean position over the last 60 s of each waypoint window within 0.8 m for fuzzy
    # (measured: its current-induced offset is 0.56-0.60 m), 0.1 m for AFC and RAFC
    # (measured 0.016-0.026 m)
    for k in range(2, table.shape[0]):
        t1 = table[k + 1, 0] if k + 1 < table.shape[0] else T
        w = etas[int(round((t1 - 60.0) / DT)):int(round(t1 / DT)), :, :2].mean(axis=0)
        err = np.hypot(*(w - table[k, 1:3]).T)
        assert err[0] < 0.8 and np.all(err[1:] < 0.1), (k, err)


def test_disturbance_gain_negative_control_broken_laws_are_clearly_worse():
    """Negative control of the measured disturbance attenuation (spec section 4).

    The empirical L2 gain from the load the plant applied to the body-frame error over the
    settled windows (dps_eval.metrics.disturbance_gain) must rank a deliberately broken law
    clearly worse than the intact one, on identical seas. Three vessels, same seed (same
    waves, wind and current), case 1 for 1500 s (4 waypoint steps), one RAFC whose
    adaptation rate is per vessel: +gamma (intact), -gamma (wrong sign: positive feedback,
    the sign of the paper's eq. 16) and 0 (adaptation off: a fuzzy PD plus the robust term,
    no integral action against the current). Measured (seed 0): intact 0.246 / 0.149 m/MN,
    1.04 mrad/(MN m) (surge / sway / yaw); wrong sign 493 / 224 m/MN, 244 mrad/(MN m);
    adaptation off 1.66 / 1.35 m/MN, 6.1 mrad/(MN m).
    """
    from dps_eval.metrics import compute_metrics
    from dps_loop.core import run_core
    from dps_loop.scenario import scenario
    sc = scenario(1)
    n = 15000
    c = ctrl("rafc", batch=3)
    g = np.asarray(c.gamma, dtype=float)
    c.gamma = np.stack([g, -g, 0.0 * g])          # (B, 3): broadcast in the update
    run = run_core(sc, c, seeds=[0, 0, 0], n_steps=n)
    # identical seas: at step 0 every vessel is at rest at the origin and feels the same load
    assert np.array_equal(run["disturbance"][0, 0], run["disturbance"][1, 0])
    assert np.array_equal(run["disturbance"][0, 0], run["disturbance"][2, 0])
    gains = []
    for b in range(3):
        d = np.full((n + 1, 3), np.nan)
        d[:-1] = run["disturbance"][b]
        m = compute_metrics(run["t"], run["eta"][b], sc.path, disturbance=d)
        gd = m["disturbance_gain"]
        assert gd["n_samples"] == 4 * 1800        # [t_k + 120 s, t_k + 300 s), k = 1 .. 4
        gains.append(np.array([gd["surge"], gd["sway"], gd["yaw"]]))
    intact, wrong_sign, frozen = gains
    assert np.all(np.isfinite(intact)) and np.all(intact > 0)
    assert np.all(wrong_sign > 10.0 * intact), (intact, wrong_sign)
    assert np.all(frozen > 3.0 * intact), (intact, frozen)


def test_kernel_parameters_follow_a_replaced_gain():
    """A replaced gain (or set_gains) reaches the very next update despite the cached P.

    The result equals that of a law whose parameters are laid out afresh with that gain.
    """
    eta, nu, z = np.array([3.0, -2.0, 0.1]), np.array([0.2, 0.1, 0.0]), np.zeros(3)
    c, ref = ctrl("rafc"), ctrl("rafc")
    for law in (c, ref):
        law.update(eta, nu, z, z)
    c.k_rc = 4.0 * np.asarray(c.k_rc)
    ref.k_rc = 4.0 * np.asarray(ref.k_rc)
    ref._params = None                      # the uncached layout, as at the first update
    assert np.array_equal(c.params(), ref._layout_params())
    kept = ctrl("rafc")
    kept.update(eta, nu, z, z)
    a, b, k = (law.update(eta, nu, z, z) for law in (c, ref, kept))
    assert np.array_equal(a.tau, b.tau)
    assert np.array_equal(a.status["delta_rc"], b.status["delta_rc"])
    assert not np.array_equal(a.status["delta_rc"], k.status["delta_rc"])
    before = c.params().copy()
    c.set_gains(gains_class("rafc")(kappa=0.5))     # default 0.3: k_rc scales by 5/3
    assert np.allclose(c.k_rc, 0.5 / 0.3 * kept.k_rc)
    assert np.array_equal(c.params(), c._layout_params())
    assert not np.array_equal(c.params(), before)


# ----------------------------------------------------------------------------- reference
def test_reference_model_speed_limits_and_convergence():
    ref = ReferenceModel(dt=DT)
    target = np.array([60.0, -80.0, math.radians(45.0)])
    vmax = rmax = 0.0
    for k in range(6000):
        eta_d, eta_d_dot = ref.step(target)
        vmax = max(vmax, math.hypot(eta_d_dot[0], eta_d_dot[1]))
        rmax = max(rmax, abs(eta_d_dot[2]))
    assert vmax <= 0.5 + 1e-12 and vmax > 0.49               # the limit is reached, not exceeded
    assert rmax <= math.radians(0.4) + 1e-15 and rmax > math.radians(0.39)
    np.testing.assert_allclose(eta_d, target, atol=1e-3)
    assert np.all(np.abs(eta_d_dot) < 1e-4)


def test_reference_model_no_overshoot_and_deterministic():
    a, b = ReferenceModel(), ReferenceModel()
    xs = []
    for k in range(3000):
        ea, va = a.step([10.0, -10.0, math.radians(20)])
        eb, vb = b.step([10.0, -10.0, math.radians(20)])
        assert np.array_equal(ea, eb) and np.array_equal(va, vb)
        xs.append(ea)
    xs = np.array(xs)
    assert xs[:, 0].max() <= 10.0 + 1e-9 and xs[:, 1].min() >= -10.0 - 1e-9
    assert abs(xs[-1, 0] - 10.0) < 1e-6


def test_reference_model_heading_wraps_short_way():
    ref = ReferenceModel(eta0=(0.0, 0.0, math.radians(170.0)))
    psis = []
    for _ in range(3000):
        eta_d, _ = ref.step([0.0, 0.0, math.radians(-170.0)])
        psis.append(eta_d[2])
    psis = np.degrees(np.array(psis))
    assert np.all(np.abs(psis) > 160.0)                       # never swings through 0
    assert np.all(psis <= 180.0) and np.all(psis > -180.0)   # output wrapped
    assert abs(psis[-1] + 170.0) < 0.01


def test_reference_raw_steps_and_trajectory_is_function_of_k():
    ref = ReferenceModel(raw_steps=True)
    eta_d, eta_d_dot = ref.step([5.0, 6.0, 0.3])
    np.testing.assert_array_equal(eta_d, [5.0, 6.0, 0.3])
    np.testing.assert_array_equal(eta_d_dot, 0.0)
    table = case1_path()
    a = reference_trajectory(table, DT, 4000)
    b = reference_trajectory(table, DT, 6000)
    np.testing.assert_array_equal(a[0], b[0][:4000])
    np.testing.assert_array_equal(a[1], b[1][:4000])
    np.testing.assert_array_equal(a[2], b[2][:4000])
    assert a[2][2999] == 0 and a[2][3000] == 1                 # waypoint 1 from t = 300 s
    with pytest.raises(ValueError):
        ReferenceModel(v_max=-1.0)


def test_reference_generator_is_pure_function_of_k():
    table = case1_path()[:3]
    eta_d, eta_d_dot, idx = reference_trajectory(table, DT, 9000)
    gen = ReferenceGenerator(table, DT)
    assert gen.end_time == 900.0
    for k in (0, 1, 2, 500, 2999, 3000, 8999):             # skipping ahead is allowed
        smp = gen.advance_to(k)
        np.testing.assert_array_equal(smp.eta_d, eta_d[k])
        np.testing.assert_array_equal(smp.eta_d_dot, eta_d_dot[k])
        assert smp.index == idx[k] and smp.finished is False
        np.testing.assert_array_equal(smp.eta_target, table[idx[k], 1:4])
    assert gen.advance_to(8999) is smp                       # repeated step: same sample
    assert gen.advance_to(9000).finished                     # t = 900 s = end_time
    with pytest.raises(ValueError):
        gen.advance_to(10)


# ----------------------------------------------------------------------------- paths
def test_case1_table3():
    p = case1_path()
    assert p.shape == (29, 4)
    np.testing.assert_array_equal(p[0], [0, 0, 0, 0])
    np.testing.assert_array_equal(p[:, 0], 300.0 * np.arange(29))
    np.testing.assert_allclose(p[1:, 3], math.radians(20.0))
    expect = {5: (10, -10), 35: (70, -70), 40: (60, -80), 70: (0, -140), 75: (-10, -130),
              105: (-70, -70), 110: (-60, -60), 140: (0, 0)}
    for minute, xy in expect.items():
        np.testing.assert_array_equal(p[minute // 5, 1:3], xy)
    steps = np.abs(np.diff(p[:, 1:3], axis=0))
    assert np.all(steps == 10.0)
    assert case_duration("case1") == 8700.0


def test_case2_table5_deduplicated():
    p = case2_path()
    assert p.shape == (37, 4)                                  # 36 waypoint steps
    np.testing.assert_array_equal(p[:, 0], 300.0 * np.arange(37))
    np.testing.assert_array_equal(p[0], [0, 0, 0, 0])
    row = {int(t // 60): (x, y) for t, x, y, _ in p}
    assert row[5] == (5, 0) and row[10] == (15, 0) and row[55] == (105, 0)
    assert row[60] == (120, 0)                                 # later duplicate wins
    assert row[65] == (115, 5) and row[115] == (15, 105)
    assert row[120] == (0, 120)                                # later duplicate wins
    assert row[125] == (5, 120) and row[180] == (115, 120)
    np.testing.assert_allclose(p[1:, 3], math.radians(20.0))
    assert case_duration("case2") == 11100.0


def test_path_schedule_targets():
    s = PathSchedule(case1_path())
    assert s.end_time == 8700.0
    tgt, i = s.target(0.0)
    assert i == 0 and np.array_equal(tgt, [0, 0, 0])
    tgt, i = s.target(299.9)
    assert i == 0
    tgt, i = s.target(300.0)
    assert i == 1 and np.allclose(tgt, [10, -10, math.radians(20)])
    assert s.target(3000 * 0.1)[1] == 1                       # k * dt on the boundary
    assert s.target(1e6)[1] == 28 and s.target(-5.0)[1] == 0


def _write(tmp_path, name, text):
    f = tmp_path / name
    f.write_text(text)
    return f


@pytest.mark.parametrize("name,text,line,what", [
    ("empty.csv", "", 1, "empty"),
    ("header_only.csv", "time_s,x_m,y_m,psi_deg\n", 1, "no waypoints"),
    ("bad_header.csv", "t,x,y,psi\n0,0,0,0\n", 1, "header"),
    ("text.csv", "time_s,x_m,y_m,psi_deg\n0,0,0,0\n300,ten,0,20\n", 3, "x_m"),
    ("nan.csv", "time_s,x_m,y_m,psi_deg\n0,0,0,0\n# c\n300,1,nan,20\n", 4, "y_m"),
    ("order.csv", "time_s,x_m,y_m,psi_deg\n0,0,0,0\n300,1,1,20\n\n300,2,2,20\n", 5, "increase"),
    ("cols.csv", "time_s,x_m,y_m,psi_deg\n0,0,0,0\n300,1,1\n", 3, "4 values"),
    ("start.csv", "time_s,x_m,y_m,psi_deg\n10,0,0,0\n", 2, "time_s = 0"),
    ("empty.yaml", "", 1, "empty"),
    ("empty_list.yaml", "waypoints: []\n", 1, "no waypoints"),
    ("text.yaml", "- {time_s: 0, x_m: 0, y_m: 0, psi_deg: 0}\n- time_s: 300\n  x_m: 1\n"
                  "  y_m: abc\n  psi_deg: 20\n", 4, "y_m"),
    ("nan.yaml", "waypoints:\n  - {time_s: 0, x_m: 0, y_m: 0, psi_deg: 0}\n"
                 "  - {time_s: 300, x_m: .nan, y_m: 0, psi_deg: 20}\n", 3, "x_m"),
    ("order.yaml", "waypoints:\n  - {time_s: 0, x_m: 0, y_m: 0, psi_deg: 0}\n"
                   "  - {time_s: 300, x_m: 1, y_m: 0, psi_deg: 20}\n"
                   "  - {time_s: 200, x_m: 2, y_m: 0, psi_deg: 20}\n", 4, "increase"),
    ("missing.yaml", "- {time_s: 0, x_m: 0, y_m: 0}\n", 1, "psi_deg"),
    ("syntax.yaml", "- {time_s: 0, x_m: 0\n- [\n", 2, ""),
])
def test_loader_errors_name_file_and_line(tmp_path, name, text, line, what):
    f = _write(tmp_path, name, text)
    with pytest.raises(PathError) as exc:
        load_path(f)
    msg = str(exc.value)
    assert msg.startswith(f"{f}:{line}: "), msg
    assert what in msg and "\n" not in msg
    assert isinstance(exc.value, ValueError)


def test_loader_reads_documented_formats(tmp_path):
    f = _write(tmp_path, "p.csv", "time_s,x_m,y_m,psi_deg\n0,0,0,0\n300, 10 ,-10,20\n")
    np.testing.assert_allclose(load_path(f), [[0, 0, 0, 0], [300, 10, -10, math.radians(20)]])
    g = _write(tmp_path, "p.yaml", "- {time_s: 0, x_m: 0, y_m: 0, psi_deg: 0}\n"
                                   "- {time_s: 300, x_m: 10, y_m: -10, psi_deg: 20}\n")
    np.testing.assert_allclose(load_path(g), load_path(f))


@pytest.mark.parametrize("ext", [".csv", ".yaml"])
def test_path_round_trip(tmp_path, ext):
    for table in (case1_path(), case2_path()):
        f = tmp_path / f"path{ext}"
        save_path(table, f)
        np.testing.assert_allclose(load_path(f), table, rtol=0, atol=1e-12)
