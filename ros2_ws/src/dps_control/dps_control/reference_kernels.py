"""Kernels of the reference model: Fossen's third-order filter with speed limits (compiled).

The equations are dps_control.reference's (its docstring). State ``R`` (9,): eta_d (heading
unwrapped), v_d, a_d per earth DOF (x, y, psi); settings ``RC`` (RC_SIZE,): the filter
coefficients c0 = w^3, c1 = (2 zeta + 1) w^2, c2 = (2 zeta + 1) w per DOF, the xy speed
limit v_max (m/s), the yaw-rate limit r_max (rad/s) and the raw-steps switch.

``step(R, target, RC, dt, out)`` advances one dt (one RK4 step) towards ``target``
(x m, y m, psi rad) and writes eta_d (heading wrapped) and eta_d_dot into ``out`` (6,);
``run(R, targets, RC, dt, out)`` does it for every row of ``targets`` (n, 3) into out (n, 6).
"""
import math

from dps_common.jit import njit
from dps_common.kmath import wrap

RC_C0, RC_C1, RC_C2, RC_VMAX, RC_RMAX, RC_RAW = 0, 3, 6, 9, 10, 11
RC_SIZE = 12
#: a limit counts as active within this relative distance (acceleration anti-windup)
_EDGE = 1.0 - 1e-12


@njit
def _sat(vx, vy, r, RC):
    """Limit the velocity: |v_xy| <= v_max (norm), |r| <= r_max."""
    n = math.sqrt(vx * vx + vy * vy)
    vmax = RC[RC_VMAX]
    if n > vmax:
        f = vmax / n
        vx, vy = vx * f, vy * f
    rm = RC[RC_RMAX]
    return vx, vy, (rm if r > rm else (-rm if r < -rm else r))


@njit
def _deriv(S, target, RC, K):
    """K (9,) = d/dt of the stage state S (9,) towards target."""
    v0, v1, v2 = _sat(S[3], S[4], S[5], RC)
    err0, err1 = target[0] - S[0], target[1] - S[1]
    err2 = wrap(target[2] - S[2])
    K[0], K[1], K[2] = v0, v1, v2
    K[3], K[4], K[5] = S[6], S[7], S[8]
    K[6] = RC[RC_C0] * err0 - RC[RC_C2] * S[6] - RC[RC_C1] * v0
    K[7] = RC[RC_C0 + 1] * err1 - RC[RC_C2 + 1] * S[7] - RC[RC_C1 + 1] * v1
    K[8] = RC[RC_C0 + 2] * err2 - RC[RC_C2 + 2] * S[8] - RC[RC_C1 + 2] * v2


@njit
def step(R, target, RC, dt, out, work):
    """One step of the filter (see the module docstring); work (5, 9) scratch."""
    if RC[RC_RAW] > 0.0:
        for i in range(3):
            R[i], R[3 + i], R[6 + i] = target[i], 0.0, 0.0
            out[i], out[3 + i] = target[i], 0.0
        out[2] = wrap(target[2])
        return
    h, h2 = dt, 0.5 * dt
    K1, K2, K3, K4, S = work[0], work[1], work[2], work[3], work[4]
    _deriv(R, target, RC, K1)
    for i in range(9):
        S[i] = R[i] + h2 * K1[i]
    _deriv(S, target, RC, K2)
    for i in range(9):
        S[i] = R[i] + h2 * K2[i]
    _deriv(S, target, RC, K3)
    for i in range(9):
        S[i] = R[i] + h * K3[i]
    _deriv(S, target, RC, K4)
    h6 = h / 6.0
    for i in range(9):
        R[i] = R[i] + h6 * (K1[i] + 2.0 * K2[i] + 2.0 * K3[i] + K4[i])
    v0, v1, v2 = _sat(R[3], R[4], R[5], RC)
    # acceleration anti-windup: on a limit, drop the outward component of a
    nxy = math.sqrt(v0 * v0 + v1 * v1)
    if nxy > 0.0 and nxy >= RC[RC_VMAX] * _EDGE:
        ux, uy = v0 / nxy, v1 / nxy
        outward = R[6] * ux + R[7] * uy
        if outward > 0.0:
            R[6] -= outward * ux
            R[7] -= outward * uy
    if abs(v2) >= RC[RC_RMAX] * _EDGE and R[8] * v2 > 0.0:
        R[8] = 0.0
    R[3], R[4], R[5] = v0, v1, v2
    out[0], out[1], out[2] = R[0], R[1], wrap(R[2])
    out[3], out[4], out[5] = v0, v1, v2


@njit
def run(R, targets, RC, dt, out, work):
    """step() for every row of targets (n, 3) into out (n, 6)."""
    for k in range(targets.shape[0]):
        step(R, targets[k], RC, dt, out[k], work)
