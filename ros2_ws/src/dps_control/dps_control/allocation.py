"""Thrust allocation: the generalized force tau -> one command per thruster (pure: numpy).

``Allocator`` solves, every step, for the m thrusters of a dps_common.thrusters layout
(body FSD frame; tau in N, N, N*m, thrusts T in N)::

    minimise   sum_i (T_i / T_max,i)^2  +  w sum_j p_j (e_j / S_j)^2
    over T     with  e = tau - tau_fixed - B(alpha) T          (the force error: the slack)
    subject to T_lo,i <= T_i <= T_hi,i

a quadratic proxy of the power plus the force error in units of the layout's per-DOF
capacity S_j, weighted by ``error_weight`` w and the DOF ``priority`` p (default (1, 1, 100):
the position yields first, the heading is kept); the bounds are the thrust limits cut by a
rate limit ``rate_factor T_max dt / (2 T_n)`` per step. Unavailable thrusters are no
variables; a stuck one's thrust is tau_fixed. Azimuths first pick a direction (a QP over
their force components inside the polygon of their angle range), turn towards it at most
slew * dt, then allocate along that angle. Solvers (``solver``): quadprog (the default),
daqp (both exact and pinned), osqp and proxsuite (optional imports), and ``pinv``, the
clipped pseudo-inverse baseline. The problem's reasoning and the solver measurements
(bench/bench_alloc.py): docs/thrusters.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from dps_common.marine import DOFS, wrap_angle
from dps_common.schema import setting
from dps_common.thrusters import ThrusterLayout, rpm_from_thrust

__all__ = ["SOLVERS", "DEFAULT_SOLVER", "AllocatorConfig", "Allocation", "Allocator",
           "QPProblem", "solve_qp", "kkt_residual", "force_polygon", "make_backend"]

SOLVERS = ("quadprog", "daqp", "osqp", "proxsuite", "pinv")
DEFAULT_SOLVER = "quadprog"
#: An azimuth force below this fraction of T_max leaves its angle where it is.
_DIRECTION_EPS = 1e-6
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


_BACKENDS = {"quadprog": _Quadprog, "daqp": _Daqp, "osqp": _Osqp, "proxsuite": _Proxsuite}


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
    Allocation. It keeps the previous command (for the rate limits) and the azimuth angle
    commands; a thruster that is unavailable, or becomes available again, restarts its rate
    limit from its measured thrust.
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
        self.backend = None if self.config.solver == "pinv" else make_backend(
            self.config.solver)
        self._cache = {}
        self._B_fixed = None if layout.azimuth.any() else layout.force_matrix(layout.alpha0)
        self.reset()

    def reset(self):
        """Forget the previous command (the next rate limit starts from the measured thrust)."""
        self.prev_thrust = None
        self.prev_available = None

    # -- pieces ---------------------------------------------------------------------------
    def _bounds(self, x_prev, idx):
        """Normalised bounds of thrusters idx (thrust limits cut by the rate limit)."""
        lay = self.layout
        lo = np.where(lay.azimuth[idx], 0.0, -1.0)
        hi = np.ones(len(idx))
        step = self.step_fraction[idx]
        return np.maximum(lo, x_prev - step), np.minimum(hi, x_prev + step)

    def _box_problem(self, Bn, tau_n, lo, hi, key=None):
        """QPProblem of the box-constrained allocation (normalised thrusts x = T / T_max).

        ``key`` (hashable) caches H and Q B for a Bn that recurs (fixed-thruster layouts:
        one per availability pattern).
        """
        cached = self._cache.get(key) if key is not None else None
        if cached is None:
            n = Bn.shape[1]
            QB = self.Q[:, None] * Bn
            H = 2.0 * (np.eye(n) + Bn.T @ QB)
            cached = (QB, H)
            if key is not None:
                self._cache[key] = cached
        QB, H = cached
        g = -2.0 * (QB.T @ tau_n)
        return QPProblem(H, g, lo, hi)

    def _pinv(self, Bn, tau_n, lo, hi):
        return np.clip(np.linalg.pinv(Bn) @ tau_n, lo, hi)

    def _solve(self, p, Bn, tau_n):
        if self.backend is None:
            return self._pinv(Bn, tau_n, p.lo, p.hi), "solved"
        x, status = self.backend.solve(p)
        if x is None:
            return self._pinv(Bn, tau_n, p.lo, p.hi), status
        return np.clip(x, p.lo, p.hi), status        # solvers' round-off past a bound

    def _azimuth_angles(self, tau_r, angle, idx_av, x_prev):
        """Return the new angles of the available azimuths: towards the direction QP's force."""
        lay = self.layout
        az = [i for i in idx_av if lay.azimuth[i]]
        fixed = [i for i in idx_av if not lay.azimuth[i]]
        new = angle.copy()
        if not az:
            return new
        # variables: fixed thrusters' x, then (u, v) per azimuth (force / T_max)
        nf, na = len(fixed), len(az)
        Bn = np.zeros((3, nf + 2 * na))
        if fixed:
            Bn[:, :nf] = lay.force_matrix(angle)[:, fixed] * lay.T_max[fixed]
        for j, i in enumerate(az):
            Bn[:, nf + 2 * j] = (1.0, 0.0, -lay.y[i])
            Bn[:, nf + 2 * j + 1] = (0.0, 1.0, lay.x[i])
            Bn[:, nf + 2 * j:nf + 2 * j + 2] *= lay.T_max[i]
        Bn = Bn / self.scale[:, None]
        lo = np.full(nf + 2 * na, -np.inf)
        hi = np.full(nf + 2 * na, np.inf)
        if fixed:
            lo[:nf], hi[:nf] = self._bounds(x_prev[fixed], np.array(fixed))
        rows, rhs = [], []
        for j, i in enumerate(az):
            for normal, offset in force_polygon(lay, i):
                row = np.zeros(nf + 2 * na)
                row[nf + 2 * j:nf + 2 * j + 2] = normal
                rows.append(row)
                rhs.append(offset)
        p = self._box_problem(Bn, tau_r / self.scale, lo, hi)
        p.A, p.b = np.array(rows), np.array(rhs)
        if self.backend is None:
            x = np.linalg.pinv(Bn) @ (tau_r / self.scale)
        else:
            x, _ = self.backend.solve(p)
            if x is None:
                x = np.linalg.pinv(Bn) @ (tau_r / self.scale)
        h = self.dt
        for j, i in enumerate(az):
            u, v = x[nf + 2 * j], x[nf + 2 * j + 1]
            if math.hypot(u, v) <= _DIRECTION_EPS:
                continue                                   # no force wanted: keep the angle
            want = math.atan2(v, u)
            a0 = angle[i]
            turn = (wrap_angle(want - a0) if lay.full_turn[i] else
                    min(max(want, lay.alpha_min[i]), lay.alpha_max[i]) - a0)
            step = min(max(turn, -lay.slew[i] * h), lay.slew[i] * h)
            a1 = a0 + step
            new[i] = (wrap_angle(a1) if lay.full_turn[i] else
                      min(max(a1, lay.alpha_min[i]), lay.alpha_max[i]))
        return new

    # -- the step -------------------------------------------------------------------------
    def allocate(self, tau, thrust, angle, available):
        """Allocate demand tau (3,) given the thrusters' measured thrust, angle, availability."""
        lay = self.layout
        m = lay.m
        tau = np.asarray(tau, dtype=float).reshape(3)
        thrust = np.asarray(thrust, dtype=float).reshape(m)
        angle = np.asarray(angle, dtype=float).reshape(m)
        available = np.asarray(available, dtype=bool).reshape(m)
        for label, a in (("tau", tau), ("thrust", thrust), ("angle", angle)):
            if not np.all(np.isfinite(a)):
                raise ValueError(f"allocator: {label} is not finite: {a.tolist()}")
        angle = np.where(lay.azimuth, angle, lay.fixed_angle)
        B_meas = self._B_fixed if self._B_fixed is not None else lay.force_matrix(angle)
        down = ~available
        tau_fixed = B_meas[:, down] @ thrust[down] if down.any() else np.zeros(3)
        tau_r = tau - tau_fixed
        # previous normalised command; measured thrust where there is none
        x_meas = thrust / lay.T_max
        if self.prev_thrust is None:
            x_prev = x_meas.copy()
        else:
            restart = ~self.prev_available
            x_prev = np.where(restart, x_meas, self.prev_thrust / lay.T_max)
        idx = np.flatnonzero(available)
        cmd_angle = self._azimuth_angles(tau_r, angle, idx, x_prev)
        x = np.zeros(m)
        status = "solved"
        objective = float((tau_r / self.scale) @ (self.Q * (tau_r / self.scale)))
        if len(idx):
            if lay.azimuth.any():
                # along the new angle: the component of the previous thrust on it
                x_prev = np.where(lay.azimuth, np.maximum(
                    0.0, x_prev * np.cos(cmd_angle - angle)), x_prev)
            key = None
            if self._B_fixed is not None:
                key = available.tobytes()
                Bn = self._cache.get(("Bn", key))
                if Bn is None:
                    Bn = self._cache[("Bn", key)] = (self._B_fixed[:, idx] * lay.T_max[idx]
                                                     / self.scale[:, None])
            else:
                Bn = (lay.force_matrix(cmd_angle)[:, idx] * lay.T_max[idx]
                      / self.scale[:, None])
            lo, hi = self._bounds(x_prev[idx], idx)
            tau_n = tau_r / self.scale
            p = self._box_problem(Bn, tau_n, lo, hi, key)
            xi, status = self._solve(p, Bn, tau_n)
            x[idx] = xi
            e = tau_n - Bn @ xi
            objective = float(xi @ xi + e @ (self.Q * e))
        T = x * lay.T_max
        T[down] = 0.0
        cmd_angle = np.where(down, angle, cmd_angle)
        B_cmd = self._B_fixed if self._B_fixed is not None else lay.force_matrix(cmd_angle)
        tau_alloc = B_cmd @ T + tau_fixed
        self.prev_thrust = np.where(down, thrust, T)
        self.prev_available = available.copy()
        return Allocation(thrust=T, rpm=rpm_from_thrust(lay.K, T), angle=cmd_angle,
                          tau_demand=tau, tau_allocated=tau_alloc,
                          tau_unattained=tau - tau_alloc, tau_fixed=tau_fixed,
                          available=available.copy(), status=status, objective=objective)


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
