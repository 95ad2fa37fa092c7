"""Kernels of the thrust allocation: one vessel, one step (compiled).

The problem is dps_control.allocation's (its docstring); thrusts are normalised,
x = T / T_max. The stages, each a kernel, so that an external QP solver can stand between
them (Allocator with solver quadprog, daqp, ...) and ``allocate`` runs them all with the
compiled solvers of dps_control.qp_kernels:

1. ``measured``: the angles as measured (fixed thrusters: their direction), the force of
   the unavailable thrusters (tau_fixed), the demand left to the others and the previous
   normalised command (the measured thrust where there is none);
2. azimuths only: ``direction_problem`` (the QP over the fixed thrusters' x and each
   azimuth's force (u, v) within its polygon) and ``turn_azimuths`` (each turns towards
   its QP force by at most slew dt);
3. ``main_problem``: the box QP along the commanded angles, bounds cut by the rate limit;
4. ``finish``: thrusts, propeller speeds, the allocated force, the objective, the state.

Data: ``TL`` (dps_common.thruster_kernels), ``AD`` (AD_SIZE,): the per-DOF capacity S and
weights Q (error_weight x priority), ``stepf`` (m,) the rate limit per step (inf: none),
``POLY`` (m, K, 3) the half-planes (normal, offset) of each azimuth's force polygon and
``NPOLY`` (m,) their counts. State ``AS`` (2 m + 1,): the previous command's thrust,
availability (1/0) and whether there is one. Status: qp_kernels.SOLVED or ITERATION_LIMIT.
"""
import math

import numpy as np
from dps_common.jit import njit
from dps_common.kmath import sincos, wrap
from dps_common.thruster_kernels import (T_AMAX, T_AMIN, T_AZ, T_FIXED, T_FULL, T_SLEW, T_TMAX,
                                         T_X, T_Y, add_force, direction, rpm_of)

from dps_control.qp_kernels import SOLVED, box_qp, ineq_qp

AD_SCALE, AD_Q = 0, 3
AD_SIZE = 6
#: an azimuth force below this fraction of T_max leaves its angle where it is
DIRECTION_EPS = 1e-6
# rows of the per-thruster scratch ``ts`` (TS_ROWS, m)
TS_ANG, TS_XPREV, TS_CMD, TS_X, TS_T, TS_RPM = range(6)
TS_ROWS = 6
# entries of the result ``res``: tau_allocated, tau_unattained, tau_fixed (3 each), cost
RES_SIZE = 10


@njit
def measured(tau, thrust, angle, available, TL, AS, ts, res):
    """Stage 1; res[6:9] = tau_fixed; returns tau_r = tau - tau_fixed (3-tuple)."""
    m = thrust.shape[0]
    res[6] = res[7] = res[8] = 0.0
    for j in range(m):
        ts[TS_ANG, j] = angle[j] if TL[T_AZ, j] > 0.0 else TL[T_FIXED, j]
        if not available[j]:
            add_force(TL, j, ts[TS_ANG, j], thrust[j], res[6:9])
        x_meas = thrust[j] / TL[T_TMAX, j]
        fresh = AS[2 * m] == 0.0 or AS[m + j] == 0.0
        ts[TS_XPREV, j] = x_meas if fresh else AS[j] / TL[T_TMAX, j]
        ts[TS_CMD, j] = ts[TS_ANG, j]
    return tau[0] - res[6], tau[1] - res[7], tau[2] - res[8]


@njit
def bounds(TL, stepf, j, xp):
    """Normalised bounds of thruster j: its thrust range cut by the rate limit around xp."""
    lo = 0.0 if TL[T_AZ, j] > 0.0 else -1.0
    return max(lo, xp - stepf[j]), min(1.0, xp + stepf[j])


@njit
def _normal_equations(Bn, nv, AD, tau_n, H, g):
    """H = 2 (I + Bn^T Q Bn), g = -2 (Q Bn)^T tau_n for the normalised Bn (3, nv)."""
    for i in range(nv):
        for j in range(nv):
            acc = 0.0
            for r in range(3):
                acc += Bn[r, i] * (AD[AD_Q + r] * Bn[r, j])
            H[i, j] = 2.0 * ((1.0 if i == j else 0.0) + acc)
        acc = 0.0
        for r in range(3):
            acc += (AD[AD_Q + r] * Bn[r, i]) * tau_n[r]
        g[i] = -2.0 * acc


@njit
def direction_problem(tau_r, available, TL, AD, stepf, POLY, NPOLY, ts, var, Bn, H, g, lo, hi,
                      A, b):
    """Stage 2a: the azimuths' direction QP; returns (nv, nf, rows of A).

    Variables: the available fixed thrusters' x (var: their index), then (u, v) per
    available azimuth; lo/hi: the fixed ones' bounds (+-inf for u, v); A x <= b: the polygons.
    """
    m = TL.shape[1]
    tau_n = (tau_r[0] / AD[AD_SCALE], tau_r[1] / AD[AD_SCALE + 1], tau_r[2] / AD[AD_SCALE + 2])
    nf = 0
    for j in range(m):
        if available[j] and TL[T_AZ, j] == 0.0:
            var[nf] = j
            c, s = direction(TL, j, ts[TS_ANG, j])
            col = (c, s, TL[T_X, j] * s - TL[T_Y, j] * c)
            for r in range(3):
                Bn[r, nf] = col[r] * TL[T_TMAX, j] / AD[AD_SCALE + r]
            lo[nf], hi[nf] = bounds(TL, stepf, j, ts[TS_XPREV, j])
            nf += 1
    nv, rows = nf, 0
    for j in range(m):
        if not (available[j] and TL[T_AZ, j] > 0.0):
            continue
        var[nv], var[nv + 1] = j, j
        cols = ((1.0, 0.0, -TL[T_Y, j]), (0.0, 1.0, TL[T_X, j]))
        for q in range(2):
            for r in range(3):
                Bn[r, nv + q] = cols[q][r] * TL[T_TMAX, j] / AD[AD_SCALE + r]
            lo[nv + q], hi[nv + q] = -math.inf, math.inf
        for k in range(NPOLY[j]):
            A[rows, :] = 0.0
            A[rows, nv], A[rows, nv + 1], b[rows] = POLY[j, k, 0], POLY[j, k, 1], POLY[j, k, 2]
            rows += 1
        nv += 2
    _normal_equations(Bn, nv, AD, tau_n, H, g)
    return nv, nf, rows


@njit
def turn_azimuths(x, nv, nf, var, TL, dt, ts):
    """Stage 2b: each available azimuth turns towards its QP force (u, v) at its slew rate."""
    for q in range(nf, nv, 2):
        j = var[q]
        u, v = x[q], x[q + 1]
        if math.sqrt(u * u + v * v) <= DIRECTION_EPS:
            continue                                  # no force wanted: keep the angle
        want = math.atan2(v, u)
        a0 = ts[TS_ANG, j]
        lo, hi = TL[T_AMIN, j], TL[T_AMAX, j]
        full = TL[T_FULL, j] > 0.0
        turn = wrap(want - a0) if full else min(max(want, lo), hi) - a0
        sl = TL[T_SLEW, j] * dt
        a1 = a0 + min(max(turn, -sl), sl)
        ts[TS_CMD, j] = wrap(a1) if full else min(max(a1, lo), hi)


@njit
def main_problem(tau_r, available, TL, AD, stepf, ts, var, Bn, H, g, lo, hi):
    """Stage 3: the box QP along the commanded angles; returns the variable count."""
    m = TL.shape[1]
    tau_n = (tau_r[0] / AD[AD_SCALE], tau_r[1] / AD[AD_SCALE + 1], tau_r[2] / AD[AD_SCALE + 2])
    n = 0
    for j in range(m):
        xp = ts[TS_XPREV, j]
        if TL[T_AZ, j] > 0.0:                # along the new angle: the previous thrust on it
            _, c = sincos(ts[TS_CMD, j] - ts[TS_ANG, j])
            xp = max(0.0, xp * c)
            ts[TS_XPREV, j] = xp
        if not available[j]:
            continue
        var[n] = j
        c, s = direction(TL, j, ts[TS_CMD, j])
        col = (c, s, TL[T_X, j] * s - TL[T_Y, j] * c)
        for r in range(3):
            Bn[r, n] = col[r] * TL[T_TMAX, j] / AD[AD_SCALE + r]
        lo[n], hi[n] = bounds(TL, stepf, j, xp)
        n += 1
    _normal_equations(Bn, n, AD, tau_n, H, g)
    return n


@njit
def finish(x, n, var, tau, tau_r, available, thrust, TL, AD, AS, Bn, ts, res):
    """Stage 4: thrusts (ts[TS_T]), speeds (ts[TS_RPM]), forces and cost (res), state (AS)."""
    m = TL.shape[1]
    for j in range(m):
        ts[TS_X, j] = 0.0
        if not available[j]:
            ts[TS_CMD, j] = ts[TS_ANG, j]
    for q in range(n):
        ts[TS_X, var[q]] = x[q]
    tau_n = (tau_r[0] / AD[AD_SCALE], tau_r[1] / AD[AD_SCALE + 1], tau_r[2] / AD[AD_SCALE + 2])
    cost = 0.0
    for q in range(n):
        cost += x[q] * x[q]
    for r in range(3):
        acc = 0.0
        for q in range(n):
            acc += Bn[r, q] * x[q]
        e = tau_n[r] - acc
        cost += e * (AD[AD_Q + r] * e)
    res[9] = cost
    res[0], res[1], res[2] = res[6], res[7], res[8]
    for j in range(m):
        T = ts[TS_X, j] * TL[T_TMAX, j] if available[j] else 0.0
        ts[TS_T, j] = T
        add_force(TL, j, ts[TS_CMD, j], T, res[0:3])
        AS[j] = T if available[j] else thrust[j]
        AS[m + j] = 1.0 if available[j] else 0.0
    AS[2 * m] = 1.0
    for r in range(3):
        res[3 + r] = tau[r] - res[r]
    rpm_of(ts[TS_T], TL, ts[TS_RPM])


@njit
def allocate(tau, thrust, angle, available, TL, AD, stepf, POLY, NPOLY, AS, dt, ts, res):
    """Run the four stages with the compiled solvers; returns the worst status."""
    m = TL.shape[1]
    nmax = 2 * m
    var = np.zeros(nmax, dtype=np.int64)
    Bn, H = np.zeros((3, nmax)), np.zeros((nmax, nmax))
    g, lo, hi, x = np.zeros(nmax), np.zeros(nmax), np.zeros(nmax), np.zeros(nmax)
    tau_r = measured(tau, thrust, angle, available, TL, AS, ts, res)
    status = SOLVED
    n_az = 0
    for j in range(m):
        if available[j] and TL[T_AZ, j] > 0.0:
            n_az += 1
    if n_az:
        kmax = POLY.shape[1] * m
        A, b = np.zeros((kmax, nmax)), np.zeros(kmax)
        nv, nf, rows = direction_problem(tau_r, available, TL, AD, stepf, POLY, NPOLY, ts,
                                         var, Bn, H, g, lo, hi, A, b)
        status = max(status, _direction_qp(H, g, lo, hi, A, b, nv, nf, rows, x))
        turn_azimuths(x, nv, nf, var, TL, dt, ts)
    n = main_problem(tau_r, available, TL, AD, stepf, ts, var, Bn, H, g, lo, hi)
    if n:
        status = max(status, box_qp(H, g, lo, hi, n, x, np.zeros((n + 3, n + 1)),
                                    np.zeros(n, dtype=np.int64)))
    finish(x, n, var, tau, tau_r, available, thrust, TL, AD, AS, Bn, ts, res)
    return status


@njit
def _direction_qp(H, g, lo, hi, A, b, nv, nf, rows, x):
    """Solve the direction QP (the fixed thrusters' bounds as rows) from a feasible start."""
    mc = rows + 2 * nf
    C, d = np.zeros((mc, nv)), np.zeros(mc)
    C[:rows, :] = A[:rows, :nv]
    d[:rows] = b[:rows]
    for q in range(nf):
        C[rows + 2 * q, q], d[rows + 2 * q] = 1.0, hi[q]
        C[rows + 2 * q + 1, q], d[rows + 2 * q + 1] = -1.0, -lo[q]
    for q in range(nv):
        x[q] = min(max(0.0, lo[q]), hi[q]) if q < nf else 0.0
    return ineq_qp(H, g, C, d, nv, mc, x, np.zeros((nv + mc + 1, nv + mc + 2)),
                   np.zeros(mc, dtype=np.int64))
