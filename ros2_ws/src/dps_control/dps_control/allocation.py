"""Thrust allocation: the generalized force tau -> one command per thruster (pure: numpy).

``Allocator`` solves, every step, for the m thrusters of a dps_common.thrusters layout
(body FSD frame; tau in N, N, N*m, thrusts T in N)::

    minimise   sum_i (T_i / T_max,i)^2  +  w sum_j p_j (e_j / S_j)^2
    over T     with  e = tau - tau_fixed - B(alpha) T          (the force error: the slack)
    subject to T_lo,i <= T_i <= T_hi,i

- the first sum is a quadratic proxy of the power: a fixed-pitch propeller's power is
  P_i = P_max,i (|T_i| / T_max,i)^(3/2) (P ~ n^3, T ~ n^2), and the proxy replaces the
  exponent 3/2 by 2 (convex, smooth; both grow with each thruster's share of its own
  capacity, so load is spread by capacity);
- the second is the force error e (the slack of the equality B T = tau, eliminated: the
  problem keeps only the m thrusts as variables and box bounds), in units of the layout's
  per-DOF capacity S_j, weighted by ``error_weight`` w and the DOF ``priority`` p_j
  (default (1, 1, 100): heading first, see below);
- T_lo, T_hi: the thrust limits (-T_max .. T_max; azimuths 0 .. T_max), cut by the rate
  limit ``|T_k - T_k-1| <= rate_factor T_max dt / (2 T_n)`` per step (T_k-1: the previous
  command; the propeller dynamics n_dot = (n_cmd - n)/T_n rise from rest to full thrust
  with a largest slope T_max / (2 T_n), so this is the fastest the thruster follows);
- unavailable thrusters (thrusters/state available = false: failed to zero, or stuck) are
  no variables; the force they still give (a stuck thrust) is tau_fixed, taken from their
  measured thrust and angle, so the others allocate tau - tau_fixed;
- azimuths: each step first picks a direction (a QP over the force components (F_x, F_y)
  of every azimuth within its angle range, a convex polygon), then turns towards it by at
  most slew * dt (within its limits; full-turn azimuths the short way) and allocates along
  that angle like a fixed thruster, with thrust 0 .. T_max.

Priority: when tau is outside the attainable set the error is spread by the weights; yaw
weighs 100 times surge and sway, so the position yields first and the heading is kept (DP
practice: losing heading turns the beam to the weather; for this hull the sway current load
per m/s is D22 / D11 = 5.4 times the surge one). Surge and sway yield together (equal weights).
With the default weights the error left on an attainable demand is about 1e-4 of the
capacity (the proxy's gradient against w), so "attained" is judged with a tolerance.

Solvers (``solver``): active_set (the default: the compiled primal active-set methods of
dps_control.qp_kernels, the whole step in dps_control.allocation_kernels), quadprog
(Goldfarb-Idnani dual active set, dense; the check of the default, tests/
test_allocation_kernel.py), daqp (dual active set), osqp (ADMM, sparse), proxsuite
(proximal augmented Lagrangian), and ``pinv``, the closed-form baseline: the minimum-norm
pseudo-inverse T = B^+ tau clipped to the limits. bench/bench_alloc.py compares them.
quadprog and daqp are pinned; the others are optional imports.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from dps_common.jit import kernel_array
from dps_common.marine import DOFS
from dps_common.schema import setting
from dps_common.thruster_kernels import layout_table
from dps_common.thrusters import ThrusterLayout

from dps_control import allocation_kernels as ak
from dps_control import qp_kernels as qk

__all__ = ["SOLVERS", "DEFAULT_SOLVER", "AllocatorConfig", "Allocation", "Allocator",
           "QPProblem", "solve_qp", "kkt_residual", "force_polygon", "make_backend"]

SOLVERS = ("active_set", "quadprog", "daqp", "osqp", "proxsuite", "pinv")
DEFAULT_SOLVER = "active_set"
#: Sides of the polygon that stands for a full-turn azimuth's disc |F| <= T_max.
_DISC_SIDES = 16
#: Largest angle of one chord of a sector polygon (rad).
_CHORD = math.radians(22.5)


@dataclass
class AllocatorConfig:
    """Settings of the thrust allocation (the problem in the module docstring)."""

    solver: str = setting(DEFAULT_SOLVER, "QP solver (pinv: the closed-form pseudo-inverse "
                          "baseline, clipped)", choices=SOLVERS)
    error_weight: float = setting(1.0e4, "weight w of the squared force error (in units of "
                                  "the per-DOF capacity) against the power proxy",
                                  above=0.0, max=1.0e9)
    priority: tuple = setting((1.0, 1.0, 100.0), "relative weight of the force error per "
                              "DOF: the smallest yields first", min=1e-6, max=1e6,
                              elements=DOFS)
    rate_factor: float = setting(1.0, "thrust rate limit per step = rate_factor T_max dt / "
                                 "(2 T_n); 0: no rate limit", min=0.0, max=1000.0)


@dataclass
class Allocation:
    """One step's allocation (one vessel; m thrusters; body frame, SI)."""

    thrust: np.ndarray          # (m,) commanded thrust T_i (N); 0 for unavailable ones
    rpm: np.ndarray             # (m,) commanded propeller speed sign(T) sqrt(|T|/K) (rpm)
    angle: np.ndarray           # (m,) commanded angle (rad; fixed ones: their direction)
    tau_demand: np.ndarray      # (3,) the tau asked for (N, N, N*m)
    tau_allocated: np.ndarray   # (3,) B(angle) thrust + tau_fixed: what the command gives
    tau_unattained: np.ndarray  # (3,) tau_demand - tau_allocated
    tau_fixed: np.ndarray       # (3,) force of the unavailable thrusters (stuck thrust)
    available: np.ndarray       # (m,) bool: thrusters allocated this step
    status: str = "solved"      # "solved" or the solver's complaint (then pinv fallback)
    objective: float = 0.0      # the cost above at the solution
    info: dict = field(default_factory=dict)


# ------------------------------------------------------------------------------- QPs
@dataclass
class QPProblem:
    """minimise 1/2 x^T H x + g^T x  s.t.  lo <= x <= hi,  A x <= b (A, b optional)."""

    H: np.ndarray
    g: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    A: np.ndarray | None = None
    b: np.ndarray | None = None

    def objective(self, x):
        """Value of the quadratic objective at x."""
        return float(0.5 * x @ self.H @ x + self.g @ x)


def kkt_residual(p: QPProblem, x, multipliers=None):
    """Largest violation of the KKT conditions of a box-constrained QP at x (no A rows).

    Stationarity with complementarity for bounds: the gradient H x + g must vanish where
    lo < x < hi, be >= 0 at a lower bound and <= 0 at an upper one; primal feasibility.
    Returns max(|violation|) in gradient units (and bound units for feasibility).
    """
    if p.A is not None and len(p.A):
        raise ValueError("kkt_residual: general constraints need their multipliers")
    grad = p.H @ x + p.g
    scale = max(1.0, float(np.max(np.abs(p.hi - p.lo))))
    tol = 1e-9 * scale
    at_lo = x <= p.lo + tol
    at_hi = x >= p.hi - tol
    viol = np.where(at_lo & ~at_hi, np.maximum(0.0, -grad),
                    np.where(at_hi & ~at_lo, np.maximum(0.0, grad),
                             np.where(at_lo & at_hi, 0.0, np.abs(grad))))
    feas = np.maximum(0.0, np.maximum(p.lo - x, x - p.hi))
    return float(max(np.max(viol), np.max(feas)))


class _Backend:
    """One QP solver behind ``solve(problem) -> (x, status)`` (status "solved" when it is)."""

    name = ""

    def solve(self, p: QPProblem):  # pragma: no cover - abstract
        raise NotImplementedError


class _ActiveSet(_Backend):
    """The compiled active-set solvers (dps_control.qp_kernels) behind the backend API."""

    name = "active_set"

    def solve(self, p):
        n = len(p.g)
        H, g = kernel_array(p.H), kernel_array(p.g)
        x = np.zeros(n)
        if p.A is None or not len(p.A):
            if np.all(np.isfinite(p.lo)) and np.all(np.isfinite(p.hi)):
                code = qk.box_qp(H, g, kernel_array(p.lo), kernel_array(p.hi), n, x,
                                 np.zeros((n + 3, n + 1)), np.zeros(n, dtype=np.int64))
                return (x, "solved") if code == qk.SOLVED else (None, "active_set: limit")
        rows = [np.zeros((0, n))] if p.A is None else [np.asarray(p.A, dtype=float)]
        rhs = [np.zeros(0)] if p.b is None else [np.asarray(p.b, dtype=float)]
        eye = np.eye(n)
        fin_hi, fin_lo = np.isfinite(p.hi), np.isfinite(p.lo)
        rows += [eye[fin_hi], -eye[fin_lo]]
        rhs += [p.hi[fin_hi], -p.lo[fin_lo]]
        C, d = kernel_array(np.vstack(rows)), kernel_array(np.concatenate(rhs))
        m = len(d)
        x = np.where(fin_lo, np.maximum(p.lo, 0.0), 0.0)
        x = np.where(fin_hi, np.minimum(x, p.hi), x)
        if np.any(C @ x > d + 1e-12):
            return None, "active_set: 0 clipped into the box must satisfy A x <= b"
        code = qk.ineq_qp(H, g, C, d, n, m, x, np.zeros((n + m + 1, n + m + 2)),
                          np.zeros(m, dtype=np.int64))
        return (x, "solved") if code == qk.SOLVED else (None, "active_set: iteration limit")


class _Quadprog(_Backend):
    name = "quadprog"

    def __init__(self):
        import quadprog
        self._solve = quadprog.solve_qp
        self._box = {}

    def solve(self, p):
        n = len(p.g)
        if p.A is None and np.all(np.isfinite(p.lo)) and np.all(np.isfinite(p.hi)):
            C = self._box.get(n)
            if C is None:
                C = self._box[n] = np.hstack([np.eye(n), -np.eye(n)])
            b = np.concatenate([p.lo, -p.hi])
        else:
            fin_lo, fin_hi = np.isfinite(p.lo), np.isfinite(p.hi)
            eye = np.eye(n)
            cols = [eye[:, fin_lo], -eye[:, fin_hi]]
            rhs = [p.lo[fin_lo], -p.hi[fin_hi]]
            if p.A is not None and len(p.A):
                cols.append(-p.A.T)
                rhs.append(-p.b)
            C = np.hstack(cols)
            b = np.concatenate(rhs)
        try:
            x = self._solve(p.H, -p.g, C, b, 0)[0]
        except ValueError as exc:
            return None, f"quadprog: {' '.join(str(exc).split())}"
        return np.asarray(x, dtype=float), "solved"


class _Daqp(_Backend):
    name = "daqp"

    def __init__(self):
        import daqp
        self._solve = daqp.solve

    def solve(self, p):
        n = len(p.g)
        A = p.A if p.A is not None else np.zeros((0, n))
        big = 1e30
        hi = np.concatenate([np.where(np.isfinite(p.hi), p.hi, big),
                             p.b if p.A is not None else np.zeros(0)])
        lo = np.concatenate([np.where(np.isfinite(p.lo), p.lo, -big),
                             np.full(len(A), -big)])
        sense = np.zeros(len(hi), dtype=np.int32)
        x, _, flag, _ = self._solve(np.ascontiguousarray(p.H), np.ascontiguousarray(p.g),
                                    np.ascontiguousarray(A), hi, lo, sense)
        if flag < 1:
            return None, f"daqp: exit flag {flag}"
        return np.asarray(x, dtype=float), "solved"


class _Osqp(_Backend):
    name = "osqp"

    def __init__(self):
        import osqp
        from scipy import sparse
        self._osqp, self._sparse = osqp, sparse
        self._cache = {}

    def solve(self, p):
        sp = self._sparse
        n = len(p.g)
        A = np.eye(n) if p.A is None else np.vstack([np.eye(n), p.A])
        lo = np.concatenate([p.lo, np.full(len(A) - n, -np.inf)])
        hi = np.concatenate([p.hi, p.b if p.A is not None else np.zeros(0)])
        P = sp.triu(sp.csc_matrix(np.where(np.triu(np.ones((n, n))) > 0, p.H, 0.0)
                                  + np.triu(np.full((n, n), 1e-300))), format="csc")
        Ac = sp.csc_matrix(A + np.where(A == 0.0, 1e-300, 0.0))   # fixed pattern: dense
        key = (n, len(A))
        solver = self._cache.get(key)
        if solver is None:
            solver = self._osqp.OSQP()
            solver.setup(P, p.g, Ac, lo, hi, verbose=False, eps_abs=1e-9, eps_rel=1e-9,
                         max_iter=20000, polishing=False)
            self._cache[key] = solver
        else:
            solver.update(q=p.g, l=lo, u=hi, Px=P.data, Ax=Ac.data)
        res = solver.solve()
        status = str(res.info.status)
        if res.x is None or "solved" not in status.lower() or not np.all(np.isfinite(res.x)):
            return None, f"osqp: {status}"
        return np.clip(np.asarray(res.x, dtype=float), p.lo, p.hi), "solved"


class _Proxsuite(_Backend):
    name = "proxsuite"

    def __init__(self):
        import proxsuite
        self._dense = proxsuite.proxqp.dense
        self._cache = {}

    def solve(self, p):
        n = len(p.g)
        n_in = 0 if p.A is None else len(p.A)
        key = (n, n_in)
        qp = self._cache.get(key)
        C = p.A if n_in else None
        u = p.b if n_in else None
        lc = np.full(n_in, -1e30) if n_in else None
        lo = np.where(np.isfinite(p.lo), p.lo, -1e30)
        hi = np.where(np.isfinite(p.hi), p.hi, 1e30)
        if qp is None:
            qp = self._dense.QP(n, 0, n_in, True)
            qp.settings.eps_abs = 1e-10
            qp.settings.eps_rel = 0.0
            qp.settings.verbose = False
            qp.init(p.H, p.g, None, None, C, lc, u, lo, hi)
            self._cache[key] = qp
        else:
            qp.update(p.H, p.g, None, None, C, lc, u, lo, hi)
        qp.solve()
        status = str(qp.results.info.status)
        if "SOLVED" not in status or "INACCURATE" in status:
            return None, f"proxsuite: {status}"
        return np.clip(np.array(qp.results.x, dtype=float), p.lo, p.hi), "solved"


_BACKENDS = {"active_set": _ActiveSet, "quadprog": _Quadprog, "daqp": _Daqp, "osqp": _Osqp,
             "proxsuite": _Proxsuite}


def make_backend(name):
    """Build the QP backend ``name``; a one-line ValueError if it is unknown or missing."""
    if name not in _BACKENDS:
        raise ValueError(f"unknown QP solver {name!r}; expected one of {', '.join(_BACKENDS)}")
    try:
        return _BACKENDS[name]()
    except ImportError:
        raise ValueError(f"QP solver {name!r} is not installed (pip install {name}; the "
                         f"suite pins {DEFAULT_SOLVER})") from None


def solve_qp(p: QPProblem, solver=DEFAULT_SOLVER):
    """Solve one QPProblem with a named solver; returns (x, status)."""
    backend = solver if isinstance(solver, _Backend) else make_backend(solver)
    return backend.solve(p)


# ------------------------------------------------------------------------------ allocator
class Allocator:
    """Thrust allocation for one vessel (see the module docstring).

    ``allocate(tau, thrust, angle, available)`` takes the demand and the thrusters' measured
    state (thrusters/state: thrust N, angle rad, available) of the same step and returns an
    Allocation. It keeps the previous command (for the rate limits; ``state``, the kernels'
    AS: thrusts, availability, whether there is one); a thruster that is unavailable, or
    becomes available again, restarts its rate limit from its measured thrust. The
    arithmetic is dps_control.allocation_kernels: all of it compiled with the default
    solver (active_set), the QPs handed to the named solver otherwise.
    """

    def __init__(self, layout: ThrusterLayout, dt: float, config: AllocatorConfig | None = None):
        """Set up for ``layout`` stepping every ``dt`` s."""
        self.layout = layout
        self.dt = float(dt)
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"allocator: dt = {dt!r} must be a finite number > 0")
        self.config = config or AllocatorConfig()
        self.scale = layout.capacity()                      # S_j (N, N, N*m)
        self.Q = self.config.error_weight * np.array(self.config.priority)   # on e / S
        self.step_fraction = (self.config.rate_factor * self.dt / (2.0 * layout.T_n)
                              if self.config.rate_factor > 0 else np.full(layout.m, np.inf))
        solver = self.config.solver
        self.backend = None if solver in ("pinv", DEFAULT_SOLVER) else make_backend(solver)
        m = layout.m
        self.table = layout_table(layout, self.dt)
        self.data = np.concatenate([self.scale, self.Q])
        polys = [force_polygon(layout, i) if layout.azimuth[i] else [] for i in range(m)]
        self.npoly = np.array([len(p) for p in polys], dtype=np.int64)
        self.poly = np.zeros((m, max(1, int(self.npoly.max())), 3))
        for i, rows in enumerate(polys):
            for k, (normal, offset) in enumerate(rows):
                self.poly[i, k] = normal[0], normal[1], offset
        self.state = np.zeros(2 * m + 1)
        self._ts = np.zeros((ak.TS_ROWS, m))
        self._res = np.zeros(ak.RES_SIZE)

    def reset(self):
        """Forget the previous command (the next rate limit starts from the measured thrust)."""
        self.state[:] = 0.0

    @property
    def prev_thrust(self):
        """The previous command's thrust (m,) N, or None before the first step."""
        m = self.layout.m
        return self.state[:m].copy() if self.state[2 * m] else None

    # -- the step -------------------------------------------------------------------------
    def allocate(self, tau, thrust, angle, available):
        """Allocate demand tau (3,) given the thrusters' measured thrust, angle, availability."""
        lay = self.layout
        m = lay.m
        tau = kernel_array(np.asarray(tau, dtype=float).reshape(3))
        thrust = kernel_array(np.asarray(thrust, dtype=float).reshape(m))
        angle = kernel_array(np.asarray(angle, dtype=float).reshape(m))
        available = kernel_array(np.asarray(available, dtype=bool).reshape(m), bool)
        for label, a in (("tau", tau), ("thrust", thrust), ("angle", angle)):
            if not np.all(np.isfinite(a)):
                raise ValueError(f"allocator: {label} is not finite: {a.tolist()}")
        ts, res = self._ts, self._res
        if self.config.solver == DEFAULT_SOLVER:
            code = ak.allocate(tau, thrust, angle, available, self.table, self.data,
                               self.step_fraction, self.poly, self.npoly, self.state, self.dt,
                               ts, res)
            status = "solved" if code == qk.SOLVED else "active_set: iteration limit"
        else:
            status = self._staged(tau, thrust, angle, available)
        return Allocation(thrust=ts[ak.TS_T].copy(), rpm=ts[ak.TS_RPM].copy(),
                          angle=ts[ak.TS_CMD].copy(), tau_demand=tau,
                          tau_allocated=res[0:3].copy(), tau_unattained=res[3:6].copy(),
                          tau_fixed=res[6:9].copy(), available=available.copy(),
                          status=status, objective=float(res[9]))

    def _staged(self, tau, thrust, angle, available):
        """Run the kernels' stages with the QPs solved by the configured solver (or pinv)."""
        m, ts, res = self.layout.m, self._ts, self._res
        nmax = 2 * m
        var = np.zeros(nmax, dtype=np.int64)
        Bn, H = np.zeros((3, nmax)), np.zeros((nmax, nmax))
        g, lo, hi = np.zeros(nmax), np.zeros(nmax), np.zeros(nmax)
        tau_r = ak.measured(tau, thrust, angle, available, self.table, self.state, ts, res)
        status = "solved"
        if np.any(available & self.layout.azimuth):
            A, b = np.zeros((self.poly.shape[1] * m, nmax)), np.zeros(self.poly.shape[1] * m)
            nv, nf, rows = ak.direction_problem(np.array(tau_r), available, self.table,
                                                self.data, self.step_fraction, self.poly,
                                                self.npoly, ts, var, Bn, H, g, lo, hi, A, b)
            p = QPProblem(H[:nv, :nv].copy(), g[:nv].copy(), lo[:nv].copy(), hi[:nv].copy(),
                          A[:rows, :nv].copy(), b[:rows].copy())
            x, status = self._solve(p, Bn[:, :nv], np.array(tau_r) / self.scale)
            ak.turn_azimuths(kernel_array(x), nv, nf, var, self.table, self.dt, ts)
        n = ak.main_problem(np.array(tau_r), available, self.table, self.data,
                            self.step_fraction, ts, var, Bn, H, g, lo, hi)
        x = np.zeros(nmax)
        if n:
            p = QPProblem(H[:n, :n].copy(), g[:n].copy(), lo[:n].copy(), hi[:n].copy())
            xi, status = self._solve(p, Bn[:, :n], np.array(tau_r) / self.scale)
            x[:n] = np.clip(xi, p.lo, p.hi)          # solvers' round-off past a bound
        ak.finish(x, n, var, tau, np.array(tau_r), available, thrust, self.table, self.data,
                  self.state, Bn, ts, res)
        return status

    def _solve(self, p, Bn, tau_n):
        """Solve p with the backend; the clipped pseudo-inverse for pinv or a failure."""
        if self.backend is not None:
            x, status = self.backend.solve(p)
            if x is not None:
                return x, status
        else:
            status = "solved"
        return np.clip(np.linalg.pinv(Bn) @ tau_n, p.lo, p.hi), status


def force_polygon(lay, i):
    """Half-planes (normal (2,), offset) of azimuth i's reachable normalised force polygon.

    Full turn: a regular polygon inscribed in the unit disc; a range of at most 180 deg: the
    sector between alpha_min and alpha_max (two radial half-planes) cut by chords of at most
    22.5 deg inscribed in the unit circle.
    """
    out = []
    if lay.full_turn[i]:
        for j in range(_DISC_SIDES):
            th = (j + 0.5) * 2.0 * math.pi / _DISC_SIDES
            out.append((np.array([math.cos(th), math.sin(th)]), math.cos(math.pi / _DISC_SIDES)))
        return out
    lo, hi = float(lay.alpha_min[i]), float(lay.alpha_max[i])
    out.append((np.array([math.sin(lo), -math.cos(lo)]), 0.0))    # left of the lo ray
    out.append((np.array([-math.sin(hi), math.cos(hi)]), 0.0))    # right of the hi ray
    pieces = max(1, math.ceil((hi - lo) / _CHORD - 1e-9))
    w = (hi - lo) / pieces
    for j in range(pieces):
        th = lo + (j + 0.5) * w
        out.append((np.array([math.cos(th), math.sin(th)]), math.cos(0.5 * w)))
    return out
