"""Kernels of the control laws: fuzzy, mcf, afc, rafc and pid, one vessel per call (compiled).

The equations are those of dps_control.controllers (its docstring); this module holds the
arithmetic. A law's data: ``P`` (P_SIZE,), the derived gains at the offsets below (a controller's
``params()`` lays them out); its state, plain arrays the caller owns: ``theta``
(3, 25) the fuzzy consequents, ``nblk`` (3,) int the anti-windup's blocked-step counts,
``integ`` (3,) the integral (mcf: its fuzzy integral stage, body frame; pid: z, earth
frame); ``pend`` (PEND_SIZE,) the step's values the deferred adaptation needs.

``command`` computes step k's force into ``out`` (OUT_SIZE,): tau [0:3] (saturated),
tau_cmd [3:6], saturated flags [6:9] (1.0 / 0.0), s [9:12], delta_rc [12:15], theta
min/max/norm [15:24] and projection_active [24:27]; with ``feedback`` false it also adapts
with the box rule (eq. 4). ``adapt`` finishes a deferred step with the force really applied
``att`` (use_applied_force): a DOF counts as limited where the command exceeds it by more
than P[P_TOL] in that direction.
"""
import math

from dps_common.jit import njit
from dps_common.kmath import at_limit, sat, sincos, wrap

FUZZY, MCF, AFC, PID = 0, 1, 2, 3
N_RULES = 25
# offsets in P (3 entries each unless noted)
P_KP, P_KD, P_E, P_EDOT, P_LAM, P_U, P_TMIN, P_TMAX = 0, 3, 6, 9, 12, 15, 18, 21
P_GAMMA, P_KRC, P_DMIN, P_DMAX, P_KI, P_TOL = 24, 27, 30, 33, 36, 39
P_DT, P_LEAK = 42, 43                       # one entry each
P_THETA0 = 44                               # (3, 25) row-major
P_CPOS, P_CVEL, P_CINT = 119, 124, 129      # mcf consequents, 5 each
P_SIZE = 134
# offsets in pend
Q_S, Q_CMD, Q_D, Q_PUSH, Q_PSI, Q_XI = 0, 3, 6, 9, 12, 13
PEND_SIZE = 13 + 3 * N_RULES
OUT_SIZE = 27
CENTRES = (-1.0, -0.5, 0.0, 0.5, 1.0)


@njit
def memberships(x, mu):
    """Grades of x (clipped to [-1, 1]) in the five triangles (half-width 0.5) into mu (5,)."""
    x = min(max(x, -1.0), 1.0)
    for j in range(5):
        mu[j] = max(abs(x - CENTRES[j]) * -2.0 + 1.0, 0.0)


@njit
def basis(e_n, ed_n, xi, mu_e, mu_d):
    """Xi (25,) = mu_j(e_n) mu_k(ed_n) / sum (rule 5 j + k), paper eq. 10."""
    memberships(e_n, mu_e)
    memberships(ed_n, mu_d)
    total = 0.0
    for j in range(5):
        for k in range(5):
            w = mu_e[j] * mu_d[k]
            xi[5 * j + k] = w
            total += w
    for r in range(N_RULES):
        xi[r] = xi[r] / total


@njit
def _dot5(mu, P, off):
    return (((mu[0] * P[off] + mu[1] * P[off + 1]) + mu[2] * P[off + 2]) + mu[3] * P[off + 3]) \
        + mu[4] * P[off + 4]


@njit
def errors(eta, nu, eta_d, eta_d_dot, e, ed):
    """Body-frame e = J^T (eta - eta_d) (heading wrapped), ed = nu - J^T eta_d_dot; (s, c)."""
    dx, dy = eta[0] - eta_d[0], eta[1] - eta_d[1]
    s, c = sincos(eta[2])
    e[0], e[1], e[2] = c * dx + s * dy, c * dy - s * dx, wrap(eta[2] - eta_d[2])
    vx, vy = eta_d_dot[0], eta_d_dot[1]
    ed[0] = nu[0] - (c * vx + s * vy)
    ed[1] = nu[1] - (c * vy - s * vx)
    ed[2] = nu[2] - eta_d_dot[2]
    return s, c


@njit
def theta_stats(theta, out):
    """Theta min, max, norm per DOF into out[15:24]."""
    for i in range(3):
        lo, hi, ss = theta[i, 0], theta[i, 0], 0.0
        for r in range(N_RULES):
            v = theta[i, r]
            lo, hi, ss = min(lo, v), max(hi, v), ss + v * v
        out[15 + i], out[18 + i], out[21 + i] = lo, hi, math.sqrt(ss)


@njit
def _saturate(P, out):
    for i in range(3):
        c, lo, hi = out[3 + i], P[P_TMIN + i], P[P_TMAX + i]
        out[i] = sat(c, lo, hi)
        out[6 + i] = 1.0 if at_limit(c, lo, hi) else 0.0


@njit
def _blocked(i, P, pend, att, use_att, push_up):
    """Tell whether the anti-windup drops DOF i's update (pushing the command up if push_up)."""
    cmd = pend[Q_CMD + i]
    if use_att:
        up, down = cmd > att[i] + P[P_TOL + i], cmd < att[i] - P[P_TOL + i]
    else:
        up, down = cmd >= P[P_TMAX + i], cmd <= P[P_TMIN + i]
    return (up and push_up) or (down and not push_up)


@njit
def _increment(i, P, pend, att, use_att):
    """Return the integrator increment of DOF i, or 0 where the anti-windup drops it."""
    push = pend[Q_PUSH + i]
    if push != 0.0 and _blocked(i, P, pend, att, use_att, push > 0.0):
        return 0.0
    return pend[Q_D + i]


@njit
def adapt(law, P, theta, nblk, integ, pend, att, use_att, out):
    """Update the state with the step in pend (box rule, or the applied force att)."""
    if law == AFC:
        leak = P[P_LEAK]
        for i in range(3):
            s = pend[Q_S + i]
            rate = (P[P_DT] * P[P_GAMMA + i]) * s
            if s != 0.0 and _blocked(i, P, pend, att, use_att, s < 0.0):
                nblk[i] += 1
                rate = 0.0
            lo, hi, proj = P[P_DMIN + i], P[P_DMAX + i], 0.0
            for r in range(N_RULES):
                step = rate * pend[Q_XI + N_RULES * i + r]
                th = theta[i, r]
                if leak != 0.0:
                    th = (th * (1.0 - leak) + leak * P[P_THETA0 + N_RULES * i + r]) - step
                else:
                    th = th - step
                if th > hi or th < lo:
                    proj = 1.0
                    th = max(min(th, hi), lo)
                theta[i, r] = th
            out[24 + i] = proj
    elif law == MCF or law == PID:
        d0 = _increment(0, P, pend, att, use_att)
        d1 = _increment(1, P, pend, att, use_att)
        d2 = _increment(2, P, pend, att, use_att)
        if law == MCF:
            integ[0] = min(max(integ[0] + d0, -P[P_U]), P[P_U])
            integ[1] = min(max(integ[1] + d1, -P[P_U + 1]), P[P_U + 1])
            integ[2] = min(max(integ[2] + d2, -P[P_U + 2]), P[P_U + 2])
        else:                                   # z (earth) += J(psi) dz (body)
            s, c = sincos(pend[Q_PSI])
            integ[0] += c * d0 - s * d1
            integ[1] += s * d0 + c * d1
            integ[2] += d2


@njit
def command(law, P, theta, nblk, integ, eta, nu, eta_d, eta_d_dot, feedback, pend, work,
            out):
    """Force of one step (see the module docstring); work (16,) scratch."""
    e, ed, mu_e, mu_d = work[0:3], work[3:6], work[6:11], work[11:16]
    s_psi, c_psi = errors(eta, nu, eta_d, eta_d_dot, e, ed)
    pend[Q_PSI] = eta[2]
    for i in range(3):
        out[9 + i] = ed[i] + P[P_LAM + i] * e[i]              # s
        out[12 + i] = 0.0
        out[24 + i] = 0.0
    if law == FUZZY or law == AFC:
        for i in range(3):
            xi = pend[Q_XI + N_RULES * i:Q_XI + N_RULES * (i + 1)]
            basis(e[i] / P[P_E + i], ed[i] / P[P_EDOT + i], xi, mu_e, mu_d)
            f = 0.0
            for r in range(N_RULES):
                f += (theta[i, r] if law == AFC else P[P_THETA0 + N_RULES * i + r]) * xi[r]
            drc = P[P_KRC + i] * out[9 + i]
            out[12 + i] = drc
            out[3 + i] = f - drc
            pend[Q_S + i] = out[9 + i]
    elif law == MCF:
        for i in range(3):
            E, Ed = P[P_E + i], P[P_EDOT + i]
            memberships(e[i] / E, mu_e)
            v_cmd = -Ed * _dot5(mu_e, P, P_CPOS)
            memberships((ed[i] - v_cmd) / Ed, mu_d)
            out[3 + i] = -P[P_U + i] * _dot5(mu_d, P, P_CVEL) + integ[i]
            di = -P[P_DT] * P[P_KI + i] * E * _dot5(mu_e, P, P_CINT)
            pend[Q_D + i], pend[Q_PUSH + i] = di, di
    else:                                                     # PID
        zb = (c_psi * integ[0] + s_psi * integ[1], c_psi * integ[1] - s_psi * integ[0],
              integ[2])
        for i in range(3):
            out[3 + i] = (-P[P_KP + i] * e[i] - P[P_KI + i] * zb[i]) - P[P_KD + i] * ed[i]
            dz = P[P_DT] * e[i]
            pend[Q_D + i], pend[Q_PUSH + i] = dz, -P[P_KI + i] * dz
    _saturate(P, out)
    for i in range(3):
        pend[Q_CMD + i] = out[3 + i]
    if not feedback:
        adapt(law, P, theta, nblk, integ, pend, out[0:3], False, out)
    if law == AFC:
        theta_stats(theta, out)
    else:
        theta_stats(P[P_THETA0:P_THETA0 + 3 * N_RULES].reshape(3, N_RULES), out)


@njit
def command_batch(law, P, theta, nblk, integ, eta, nu, eta_d, eta_d_dot, feedback, pend,
                  work, out):
    """command() for B vessels: P (B, P_SIZE), state (B, ...), inputs (B, 3), out (B, .)."""
    for b in range(eta.shape[0]):
        command(law, P[b], theta[b], nblk[b], integ[b], eta[b], nu[b], eta_d[b], eta_d_dot[b],
                feedback, pend[b], work, out[b])


@njit
def adapt_batch(law, P, theta, nblk, integ, pend, att, out):
    """adapt() with the applied force att (B, 3) for B vessels (P (B, P_SIZE))."""
    for b in range(att.shape[0]):
        adapt(law, P[b], theta[b], nblk[b], integ[b], pend[b], att[b], True, out[b])
