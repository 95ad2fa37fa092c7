"""The compiled allocation (solver active_set) against quadprog and the KKT conditions.

Random demands, random failed thrusters, random previous commands (so the rate limit cuts
the box), on the Northern Clipper (fixed thrusters) and on the example azimuth layout
(whose direction QP has polygon constraints): the compiled allocation gives quadprog's
thrusts to 1e-9 of T_max and its objective to 1e-9 relative, step after step with the
same state. The box QP itself meets the KKT conditions (dps_control.allocation.
kkt_residual) on random problems; a negative control (a perturbed solution) fails them.
"""
import numpy as np
import pytest
from dps_common.thrusters import load_layout
from dps_control import qp_kernels as qk
from dps_control.allocation import Allocator, AllocatorConfig, QPProblem, kkt_residual
from dps_control.allocation import make_backend

DT = 0.1
LAYOUTS = {"northern_clipper": load_layout(None),
           "azimuths": load_layout(str(load_layout(None).source).replace(
               "northern_clipper.yaml", "example_azimuth_thrusters.yaml"))}


def _sequence(lay, seed, steps):
    """(tau, thrust, angle, available) of random steps: demands, failures, measured state."""
    rng = np.random.default_rng(seed)
    cap = lay.capacity()
    out = []
    for _ in range(steps):
        tau = rng.uniform(-1.3, 1.3, 3) * cap * np.array([0.6, 0.6, 0.4])
        available = rng.random(lay.m) > 0.25
        thrust = rng.uniform(-1.0, 1.0, lay.m) * lay.T_max
        thrust[lay.azimuth] = np.abs(thrust[lay.azimuth])
        angle = np.where(lay.azimuth, rng.uniform(-np.pi, np.pi, lay.m), lay.alpha0)
        out.append((tau, thrust, angle, available))
    return out


@pytest.mark.parametrize("name", sorted(LAYOUTS))
@pytest.mark.parametrize("rate", [0.0, 1.0])
def test_compiled_allocation_equals_quadprog_with_failures(name, rate):
    lay = LAYOUTS[name]
    ours = Allocator(lay, DT, AllocatorConfig(rate_factor=rate))
    ref = Allocator(lay, DT, AllocatorConfig(solver="quadprog", rate_factor=rate))
    assert ours.config.solver == "active_set"
    worst_T = worst_obj = 0.0
    for tau, thrust, angle, available in _sequence(lay, 7, 200):
        a = ours.allocate(tau, thrust, angle, available)
        b = ref.allocate(tau, thrust, angle, available)
        assert a.status == "solved" and b.status == "solved"
        worst_T = max(worst_T, float(np.max(np.abs(a.thrust - b.thrust) / lay.T_max)))
        worst_obj = max(worst_obj, abs(a.objective - b.objective) / max(b.objective, 1e-300))
        assert np.array_equal(a.thrust[~available], np.zeros((~available).sum()))
        assert np.allclose(a.angle, b.angle, rtol=0, atol=1e-9)
    assert worst_T < 1e-9 and worst_obj < 1e-9, (worst_T, worst_obj)


def _random_box_qp(rng, n):
    M = rng.normal(size=(n, n))
    H = M @ M.T + 0.1 * np.eye(n)
    g = rng.normal(size=n) * 3.0
    lo = rng.uniform(-1.0, 0.2, n)
    return QPProblem(H, g, lo, lo + rng.uniform(0.05, 1.5, n))


def test_box_qp_meets_kkt_and_equals_quadprog_on_random_problems():
    rng = np.random.default_rng(11)
    quadprog = make_backend("quadprog")
    active = 0
    for _ in range(300):
        n = int(rng.integers(1, 13))
        p = _random_box_qp(rng, n)
        x = np.zeros(n)
        code = qk.box_qp(p.H, p.g, p.lo, p.hi, n, x, np.zeros((n + 3, n + 1)),
                         np.zeros(n, dtype=np.int64))
        assert code == qk.SOLVED
        assert kkt_residual(p, x) < 1e-9
        xq, _ = quadprog.solve(p)
        assert np.allclose(x, xq, rtol=0, atol=1e-9)
        active += int(np.any((x == p.lo) | (x == p.hi)))
        # negative control: a solution moved off the optimum violates the KKT conditions
        bad = np.clip(x + 0.05 * (p.hi - p.lo), p.lo, p.hi)
        if not np.allclose(bad, x):
            assert kkt_residual(p, bad) > 1e-6
    assert active > 200, "most random problems have active bounds"


def test_polygon_qp_equals_quadprog():
    """The direction QP's form: boxes on some variables, half-planes (A x <= b) on others."""
    rng = np.random.default_rng(12)
    ours, ref = make_backend("active_set"), make_backend("quadprog")
    for _ in range(100):
        n = 2 + 2 * int(rng.integers(1, 4))
        p = _random_box_qp(rng, n)
        p.lo[2:], p.hi[2:] = -np.inf, np.inf
        p.lo[:2], p.hi[:2] = np.minimum(p.lo[:2], 0.0), np.maximum(p.hi[:2], 0.0)
        th = (np.arange(16) + 0.5) * 2 * np.pi / 16
        rows = []
        for q in range(2, n, 2):
            for t in th:
                r = np.zeros(n)
                r[q], r[q + 1] = np.cos(t), np.sin(t)
                rows.append(r)
        p.A, p.b = np.array(rows), np.full(len(rows), np.cos(np.pi / 16))
        x, status = ours.solve(p)
        xq, _ = ref.solve(p)
        assert status == "solved" and np.allclose(x, xq, rtol=0, atol=1e-8), (x, xq)
        assert np.all(p.A @ x <= p.b + 1e-12)
