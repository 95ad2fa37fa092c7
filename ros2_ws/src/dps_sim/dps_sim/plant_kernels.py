"""Kernels of the plant: the RK4 step of the hull and the thrusters' dynamics (compiled).

Hull (one vessel, state X = [x, y, psi, u, v, r], NED m, rad; body m/s, rad/s)::

    eta_dot = J(psi) nu,   M nu_dot = tau + tau_wave + tau_wind - D (nu - nu_c)

``rk4_step`` integrates step k over [k dt, (k+1) dt) with classic RK4, the environment
(dps_sim.environment_kernels.loads) evaluated at every stage time and stage state and the
force of stage s taken from ``tau4[s]`` (stage 0: t_k, 1 and 2: t_k + dt/2, 3: t_k + dt;
a zero-order hold repeats one force). It records the loads at the start of the step in
``rec`` (LOADS_REC,): wave, wind, current velocity nu_c and the current's load D nu_c.
``Mi`` holds M^-1 (Mi[0]) and M^-1 D (Mi[1]); ``D`` the damping.

Thrusters (one vessel, m thrusters; the table of dps_common.thruster_kernels):
``thruster_step`` moves each propeller speed by the exact first-order response to its
(clipped) command and each azimuth towards its angle at the slew rate (full turns the short
way round), over the step and to its middle, and gives the hull force B(alpha) T at the
step start, middle and end; ``fault_state`` the zero/stuck flags of the faults acting at
time t (fault table rows: time_s, until_s (inf: open), thruster, mode 0 zero / 1 stuck).
"""
from dps_common.jit import njit
from dps_common.kmath import at_limit, sat, wrap
from dps_common.thruster_kernels import (T_AMAX, T_AMIN, T_AZ, T_DECAY_F, T_DECAY_H, T_FULL,
                                         T_K, T_NMAX, T_NMIN, T_SLEW, add_force)

from dps_sim.environment_kernels import LOADS_SIZE, loads

#: entries of a step's record: wave, wind, nu_c, D nu_c (3 each)
LOADS_REC = 12


@njit
def derivative(t, X, tau, Mi, W, E, EI, group, work, lo, K):
    """K = dX/dt at (t, X) with force tau (3,); lo (LOADS_SIZE,) gets the loads."""
    loads(t, X[0], X[1], X[2], W, E, EI, group, work, lo)
    c, s = lo[9], lo[10]
    u, v, r = X[3], X[4], X[5]
    K[0] = c * u - s * v
    K[1] = s * u + c * v
    K[2] = r
    f0, f1, f2 = tau[0] + lo[0] + lo[3], tau[1] + lo[1] + lo[4], tau[2] + lo[2] + lo[5]
    r0, r1, r2 = u - lo[6], v - lo[7], r - lo[8]
    for j in range(3):
        K[3 + j] = ((Mi[0, j, 0] * f0 + Mi[0, j, 1] * f1 + Mi[0, j, 2] * f2)
                    - (Mi[1, j, 0] * r0 + Mi[1, j, 1] * r1 + Mi[1, j, 2] * r2))


@njit
def rk4_step(X, k, dt, tau4, Mi, D, W, E, EI, group, work, S, K, lo, rec):
    """Integrate step k of one vessel in place (see the module docstring)."""
    h = dt
    half = 0.5 * h
    derivative(k * h, X, tau4[0], Mi, W, E, EI, group, work, lo, K[0])
    for i in range(9):
        rec[i] = lo[i]
    for j in range(3):
        rec[9 + j] = D[j, 0] * lo[6] + D[j, 1] * lo[7] + D[j, 2] * lo[8]
    tm = (k + 0.5) * h
    for i in range(6):
        S[1, i] = X[i] + half * K[0, i]
    derivative(tm, S[1], tau4[1], Mi, W, E, EI, group, work, lo, K[1])
    for i in range(6):
        S[2, i] = X[i] + half * K[1, i]
    derivative(tm, S[2], tau4[2], Mi, W, E, EI, group, work, lo, K[2])
    for i in range(6):
        S[3, i] = X[i] + h * K[2, i]
    derivative((k + 1) * h, S[3], tau4[3], Mi, W, E, EI, group, work, lo, K[3])
    h6 = h / 6.0
    for i in range(6):
        s = K[1, i] + K[2, i]
        X[i] = X[i] + ((s + s) + K[0, i] + K[3, i]) * h6


@njit
def rk4_batch(X, k, dt, tau4, Mi, D, W, E, EI, group, work, S, K, lo, rec):
    """rk4_step of B vessels: X (B, 6), tau4 (B, 4, 3), Mi (B, 2, 3, 3), W (B, ., n)."""
    for b in range(X.shape[0]):
        rk4_step(X[b], k, dt, tau4[b], Mi[b], D[b], W[b], E, EI, group, work, S, K, lo, rec[b])


@njit
def limit_force(tau, lo, hi, out, flags):
    """Clip tau to [lo, hi] per DOF into out; flags: the saturation rule (at or beyond)."""
    for j in range(3):
        out[j] = sat(tau[j], lo[j], hi[j])
        flags[j] = at_limit(tau[j], lo[j], hi[j])


@njit
def thruster_step(rpm, alpha, n_cmd, a_cmd, held, TL, dt, f):
    """Move the thrusters over one step; f (3, 3) gets the force at t_k, t_k + dt/2, t_k + dt.

    n_cmd, a_cmd (m,) become the commands as applied (clipped; held thrusters keep their
    speed and angle); rpm, alpha (m,) the state at the step's end.
    """
    for i in range(3):
        f[i, 0] = f[i, 1] = f[i, 2] = 0.0
    h = dt
    for j in range(rpm.shape[0]):
        n0, a0 = rpm[j], alpha[j]
        nc = n0 if held[j] else min(max(n_cmd[j], TL[T_NMIN, j]), TL[T_NMAX, j])
        n_half = nc + (n0 - nc) * TL[T_DECAY_H, j]
        n_full = nc + (n0 - nc) * TL[T_DECAY_F, j]
        a_half = a_full = ac = a0
        if TL[T_AZ, j] > 0.0:
            if not held[j]:
                ac = min(max(a_cmd[j], TL[T_AMIN, j]), TL[T_AMAX, j])
            turn = wrap(ac - a0) if TL[T_FULL, j] > 0.0 else ac - a0
            sl = TL[T_SLEW, j]
            a_half = a0 + min(max(turn, -sl * (0.5 * h)), sl * (0.5 * h))
            a_full = a0 + min(max(turn, -sl * h), sl * h)
        K = TL[T_K, j]
        add_force(TL, j, a0, K * n0 * abs(n0), f[0])
        add_force(TL, j, a_half, K * n_half * abs(n_half), f[1])
        add_force(TL, j, a_full, K * n_full * abs(n_full), f[2])
        n_cmd[j], a_cmd[j] = nc, ac
        rpm[j] = n_full
        alpha[j] = wrap(a_full) if TL[T_FULL, j] > 0.0 else a_full


@njit
def fault_state(t, FT, zero, stuck):
    """zero, stuck (m,) bool of the faults acting at time t (zero wins over stuck)."""
    zero[:] = False
    stuck[:] = False
    for i in range(FT.shape[0]):
        if FT[i, 0] <= t < FT[i, 1]:
            j = int(FT[i, 2])
            if FT[i, 3] == 0.0:
                zero[j] = True
            else:
                stuck[j] = True
    for j in range(zero.shape[0]):
        if zero[j]:
            stuck[j] = False


__all__ = ["derivative", "rk4_step", "rk4_batch", "limit_force", "thruster_step",
           "fault_state", "LOADS_REC", "LOADS_SIZE"]
