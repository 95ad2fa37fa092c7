"""Thrust allocation (dps_control.allocation) against independent checks.

Oracles: the allocation problem written out here from its definition (power proxy plus
weighted force error), its global minimum by brute-force enumeration of the active sets of
the box (3^m candidates: every thruster free, at its lower or at its upper bound), the
first-order (KKT) conditions evaluated here, and the geometry of the attainable set (linear
programs of dps_studies.capability are not used: the bounds are written out).
"""
import itertools

import numpy as np
import pytest
from dps_common.thrusters import layout_from_mapping, load_layout
from dps_common.vessel import default_vessel
from dps_control.allocation import SOLVERS, Allocator, AllocatorConfig, make_backend
from dps_control.controllers import make_controller, saturate

VESSEL = default_vessel()

LAY = load_layout(None)
DT = 0.1
NO_RATE = AllocatorConfig(rate_factor=0.0)


def cost(cfg, lay, T, tau, idx):
    """Return the allocation cost from its definition (dps_control.allocation docstring)."""
    S = lay.capacity()
    e = (tau - lay.force_matrix(lay.alpha0)[:, idx] @ T[idx]) / S
    return float(np.sum((T[idx] / lay.T_max[idx]) ** 2)
                 + cfg.error_weight * np.sum(np.array(cfg.priority) * e * e))


def brute_force(cfg, lay, tau, lo, hi, idx):
    """Global minimum of the cost over lo <= T <= hi by enumerating active sets."""
    S = lay.capacity()
    Bn = lay.force_matrix(lay.alpha0)[:, idx] * lay.T_max[idx] / S[:, None]
    W = cfg.error_weight * np.diag(cfg.priority)
    H = np.eye(len(idx)) + Bn.T @ W @ Bn            # 1/2 gradient: H x - Bn^T W tau_n
    g = Bn.T @ W @ (tau / S)
    xl, xh = lo[idx] / lay.T_max[idx], hi[idx] / lay.T_max[idx]
    best, best_x = np.inf, None
    for pattern in itertools.product((0, 1, 2), repeat=len(idx)):
        x = np.zeros(len(idx))
        free = [i for i, p in enumerate(pattern) if p == 0]
        for i, p in enumerate(pattern):
            if p == 1:
                x[i] = xl[i]
            elif p == 2:
                x[i] = xh[i]
        fixed = [i for i in range(len(idx)) if i not in free]
        if free:
            rhs = g[free] - H[np.ix_(free, fixed)] @ x[fixed]
            x[free] = np.linalg.solve(H[np.ix_(free, free)], rhs)
        if np.any(x < xl - 1e-12) or np.any(x > xh + 1e-12):
            continue
        T = np.zeros(lay.m)
        T[idx] = x * lay.T_max[idx]
        c = cost(cfg, lay, T, tau, idx)
        if c < best:
            best, best_x = c, T
    return best, best_x


def kkt_violation(cfg, lay, T, tau, lo, hi, idx):
    """Largest violation of the KKT conditions of the box problem at T (gradient units)."""
    S = lay.capacity()
    Bn = lay.force_matrix(lay.alpha0)[:, idx] * lay.T_max[idx] / S[:, None]
    x = T[idx] / lay.T_max[idx]
    xl, xh = lo[idx] / lay.T_max[idx], hi[idx] / lay.T_max[idx]
    e = tau / S - Bn @ x
    grad = 2 * x - 2 * Bn.T @ (cfg.error_weight * np.array(cfg.priority) * e)
    tol = 1e-9
    v = np.where(x <= xl + tol, np.maximum(0, -grad),
                 np.where(x >= xh - tol, np.maximum(0, grad), np.abs(grad)))
    return float(np.max(v) / max(1.0, np.max(np.abs(grad))))


DEMANDS = [np.array(v) for v in (
    (3.0e5, -2.0e5, 1.0e7),            # inside the attainable set
    (1.2e6, 5.0e5, -2.0e7),            # inside, near the surge limit
    (3.0e6, 0.0, 0.0),                 # surge beyond 2 x 799 kN
    (0.0, 1.0e6, 3.0e7),               # sway beyond 4 x 200 kN, yaw inside
    (-1.0e6, -9.0e5, 5.0e7))]          # everything beyond


@pytest.mark.parametrize("solver", [s for s in SOLVERS if s not in ("pinv", "osqp")])
@pytest.mark.parametrize("k", range(len(DEMANDS)))
def test_allocation_is_the_brute_force_minimum_and_meets_kkt(solver, k):
    try:
        make_backend(solver)
    except ValueError as exc:
        pytest.skip(str(exc))
    cfg = AllocatorConfig(solver=solver, rate_factor=0.0)
    tau = DEMANDS[k]
    a = Allocator(LAY, DT, cfg).allocate(tau, np.zeros(6), LAY.alpha0, np.ones(6, bool))
    idx = np.arange(6)
    lo, hi = -LAY.T_max, LAY.T_max
    best, T_best = brute_force(cfg, LAY, tau, lo, hi, idx)
    got = cost(cfg, LAY, a.thrust, tau, idx)
    assert got <= best * (1 + 1e-9) + 1e-12, (got, best)
    assert np.allclose(a.thrust, T_best, rtol=0, atol=1e-6 * LAY.T_max.max())
    assert kkt_violation(cfg, LAY, a.thrust, tau, lo, hi, idx) < 1e-7
    assert a.objective == pytest.approx(got, rel=1e-9)
    # the reported force is what the command gives
    B = LAY.force_matrix(LAY.alpha0)
    assert np.allclose(a.tau_allocated, B @ a.thrust, rtol=1e-12, atol=1e-6)
    assert np.allclose(a.tau_unattained, tau - a.tau_allocated, atol=1e-6)
    assert np.allclose(a.rpm, np.sign(a.thrust) * np.sqrt(np.abs(a.thrust) / LAY.K))


def test_attainable_demand_is_attained_and_unattainable_one_is_reported():
    al = Allocator(LAY, DT, NO_RATE)
    ok = al.allocate(DEMANDS[0], np.zeros(6), LAY.alpha0, np.ones(6, bool))
    cap = LAY.capacity()
    assert np.all(np.abs(ok.tau_unattained) < 1e-3 * cap)
    big = al.allocate(DEMANDS[2], np.zeros(6), LAY.alpha0, np.ones(6, bool))
    # both mains at full thrust: 2 x 798.72 kN; the rest of the 3 MN is reported unattained
    assert big.thrust[4:] == pytest.approx(LAY.T_max[4:], rel=1e-9)
    assert big.tau_unattained[0] == pytest.approx(3.0e6 - 2 * LAY.T_max[4], rel=1e-6)
    assert abs(big.tau_unattained[1]) < 1e-3 * cap[1]
    assert abs(big.tau_unattained[2]) < 1e-3 * cap[2]


def test_priority_position_yields_before_heading():
    """Sway beyond the tunnels' 800 kN with a yaw demand they can also give: heading kept."""
    tau = np.array([0.0, 1.0e6, 3.0e7])
    a = Allocator(LAY, DT, NO_RATE).allocate(tau, np.zeros(6), LAY.alpha0, np.ones(6, bool))
    rel = np.abs(a.tau_unattained) / np.abs(np.where(tau == 0, 1, tau))
    # yaw needs nearly every tunnel and both mains (33.6 MN m at most): sway gives way
    assert rel[2] < 0.05 and rel[1] > 10 * rel[2], a.tau_unattained
    flipped = AllocatorConfig(rate_factor=0.0, priority=(100.0, 100.0, 1.0))
    b = Allocator(LAY, DT, flipped).allocate(tau, np.zeros(6), LAY.alpha0, np.ones(6, bool))
    assert abs(b.tau_unattained[1]) < abs(a.tau_unattained[1]) / 3
    assert abs(b.tau_unattained[2]) > 5 * abs(a.tau_unattained[2])


RATE_STEP = DT / (2 * LAY.T_n) * LAY.T_max     # the default rate limit per step (N)


def rate_limited_sequence(n, seed, scale):
    """Allocate n random demands (+-scale x capacity) in turn with the default allocator.

    Yields (tau, previous command, Allocation) per step; each step starts from the last
    command, so the rate limit |T_k - T_k-1| <= RATE_STEP applies.
    """
    cfg = AllocatorConfig()
    al = Allocator(LAY, DT, cfg)
    rng = np.random.default_rng(seed)
    prev = np.zeros(6)
    for _ in range(n):
        tau = rng.uniform(-scale, scale, 3) * LAY.capacity()
        a = al.allocate(tau, prev, LAY.alpha0, np.ones(6, bool))
        yield tau, prev, a
        prev = a.thrust


def test_thrust_and_rate_limits_hold_over_a_sequence():
    hit = 0
    for _, prev, a in rate_limited_sequence(300, 1, 1.5):
        assert np.all(np.abs(a.thrust) <= LAY.T_max * (1 + 1e-12))
        assert np.all(np.abs(a.thrust - prev) <= RATE_STEP * (1 + 1e-9) + 1e-6)
        hit += int(np.any(np.abs(a.thrust - prev) >= RATE_STEP * (1 - 1e-6)))
    assert hit > 50, "the rate limit was active (the test exercises it)"


def test_rate_limited_allocation_is_the_brute_force_minimum_of_its_box_at_every_step():
    """The default (rate-limited) QP, step by step, against the oracles of its cut box.

    The box of step k is the thrust limits cut by |T_k - T_k-1| <= T_max dt / (2 T_n),
    written out here; on a sequence of demands that moves the rate limit in and out, every
    step's command is the brute-force minimum over that box and meets its KKT conditions.
    """
    cfg = AllocatorConfig()
    idx = np.arange(6)
    cut = 0
    for k, (tau, prev, a) in enumerate(rate_limited_sequence(40, 7, 1.2)):
        lo = np.maximum(-LAY.T_max, prev - RATE_STEP)
        hi = np.minimum(LAY.T_max, prev + RATE_STEP)
        best, T_best = brute_force(cfg, LAY, tau, lo, hi, idx)
        got = cost(cfg, LAY, a.thrust, tau, idx)
        assert got <= best * (1 + 1e-9) + 1e-12, (k, got, best)
        assert np.allclose(a.thrust, T_best, rtol=0, atol=1e-6 * LAY.T_max.max()), k
        assert kkt_violation(cfg, LAY, a.thrust, tau, lo, hi, idx) < 1e-7, k
        cut += int(np.any((lo > -LAY.T_max) & (np.abs(a.thrust - lo) < 1e-6 * LAY.T_max))
                   | np.any((hi < LAY.T_max) & (np.abs(a.thrust - hi) < 1e-6 * LAY.T_max)))
    assert cut > 10, "the rate limit bound the solution on many steps"


def test_reallocation_after_a_failure_and_a_stuck_thruster():
    tau = np.array([5.0e5, 1.0e5, 5.0e6])
    al = Allocator(LAY, DT, NO_RATE)
    down = np.ones(6, bool)
    down[4] = False
    a = al.allocate(tau, np.zeros(6), LAY.alpha0, down)
    assert a.thrust[4] == 0.0 and not a.available[4]
    assert a.thrust[5] > 4.9e5, "the other main propeller takes the surge"
    assert np.all(np.abs(a.tau_unattained) < 1e-3 * LAY.capacity()), a.tau_unattained
    # thruster 0 stuck at +150 kN: counted as given, the others allocate the rest
    stuck = np.zeros(6)
    stuck[0] = 1.5e5
    av = np.ones(6, bool)
    av[0] = False
    b = al.allocate(tau, stuck, LAY.alpha0, av)
    assert b.tau_fixed == pytest.approx([0.0, 1.5e5, 30 * 1.5e5])
    assert b.thrust[0] == 0.0
    B = LAY.force_matrix(LAY.alpha0)
    assert np.allclose(b.tau_allocated, B @ b.thrust + b.tau_fixed, atol=1e-6)
    assert np.all(np.abs(b.tau_unattained) < 1e-3 * LAY.capacity())


def test_pinv_baseline_is_worse_on_the_same_problem():
    tau = DEMANDS[1]
    qp = Allocator(LAY, DT, NO_RATE).allocate(tau, np.zeros(6), LAY.alpha0, np.ones(6, bool))
    pv = Allocator(LAY, DT, AllocatorConfig(solver="pinv", rate_factor=0.0)).allocate(
        tau, np.zeros(6), LAY.alpha0, np.ones(6, bool))
    assert pv.objective > qp.objective


def test_azimuths_turn_within_their_limits_and_reach_the_demand():
    lay = layout_from_mapping({"thrusters": [
        {"name": "a1", "type": "azimuth", "x": -30.0, "y": 5.0, "K": 20.0, "n_max": 150.0,
         "slew_deg_s": 10.0},
        {"name": "a2", "type": "azimuth", "x": -30.0, "y": -5.0, "K": 20.0, "n_max": 150.0,
         "slew_deg_s": 10.0},
        {"name": "bow", "type": "tunnel", "x": 30.0, "y": 0.0, "K": 3.2, "n_max": 250.0}]})
    al = Allocator(lay, DT)
    tau = np.array([-2.0e5, 1.5e5, 0.0])           # astern and to starboard: azimuths turn
    angle, thrust = lay.alpha0.copy(), np.zeros(3)
    for _ in range(400):
        a = al.allocate(tau, thrust, angle, np.ones(3, bool))
        turn = np.abs(np.angle(np.exp(1j * (a.angle - angle))))
        assert np.all(turn[:2] <= lay.slew[:2] * DT + 1e-12)
        assert np.all(a.thrust[:2] >= 0.0)
        angle, thrust = a.angle, a.thrust
    assert np.all(np.abs(a.tau_unattained) < 1e-3 * lay.capacity()), a.tau_unattained


def test_bad_settings_give_one_line_errors():
    with pytest.raises(ValueError, match="unknown QP solver 'cplex'"):
        make_backend("cplex")
    with pytest.raises(ValueError, match="dt"):
        Allocator(LAY, 0.0)


def test_anti_windup_uses_the_attained_force():
    """AFC with use_applied_force: the adaptation sees the force really applied.

    It is frozen in a DOF whose attained force fell short of the command in the direction
    the update pushes; with the attained force equal to the box-saturated command it adapts
    exactly as the box rule does.
    """
    rng = np.random.default_rng(2)
    eta = rng.normal(0, [3.0, 3.0, 0.05], 3)
    nu = rng.normal(0, [0.2, 0.2, 0.003], 3)
    zero = np.zeros(3)

    def afc(feedback):
        c = make_controller("afc", VESSEL.M, VESSEL.D, VESSEL.tau_max, -VESSEL.tau_max, dt=DT)
        c.use_applied_force(feedback)
        return c, c.update(eta, nu, zero, zero)
    box, ob = afc(False)
    fed, of = afc(True)
    assert np.array_equal(ob.tau, of.tau)
    assert not ob.saturated.any(), "a command inside the box: the box rule never blocks"
    with pytest.raises(ValueError, match="applied"):
        fed.update(eta, nu, zero, zero)
    fed.applied(saturate(of.tau_cmd, -VESSEL.tau_max, VESSEL.tau_max)[0])
    assert np.array_equal(box.theta, fed.theta) and not box.n_blocked.any()
    s = of.status["s"].reshape(3)
    push_up = s < 0                       # the update raises tau where s < 0
    short_by = np.where(push_up, 1.0, -1.0) * 0.1 * VESSEL.tau_max
    short, _ = afc(True)
    short.applied(of.tau_cmd.reshape(3) - short_by)       # fell short where it pushes
    assert short.n_blocked.reshape(3).tolist() == [1, 1, 1]
    assert not np.array_equal(short.theta, box.theta)
    assert np.array_equal(short.theta, make_controller(
        "afc", VESSEL.M, VESSEL.D, VESSEL.tau_max, -VESSEL.tau_max, dt=DT).theta), \
        "frozen at theta(0)"
    over, _ = afc(True)
    over.applied(of.tau_cmd.reshape(3) + short_by)        # more than asked: no windup
    assert not over.n_blocked.any() and np.array_equal(over.theta, box.theta)
