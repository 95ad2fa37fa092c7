"""Kernels of the environmental loads: waves, wind, current of one vessel (compiled).

``loads(t, x, y, psi, W, E, EI, group, work, out)`` fills ``out`` (LOADS_SIZE,) with the
wave load [0:3] and the wind load [3:6] (body frame N, N, N*m), the current velocity
nu_c [6:9] (body frame, m/s) and cos psi, sin psi [9:11] at time t (s) and pose
(x, y, psi) (NED m, m, rad). Its data (dps_sim.environment builds them):

- ``W`` (N_ROWS, n): per wave component slot, the rows named below: the transfer
  arguments b = k B/2 sin(beta - psi) = W[B_C] cos psi + W[B_S] sin psi and
  a = k L/2 cos(beta - psi), the phase th = w t + phi - (k_n x + k_e y), the load
  coefficients X ~ C_X sa sinc b sin th, Y ~ C_Y sb sinc a sin th,
  N ~ (C_NB sa sinc' b + C_NL sb sinc' a) cos th, the mean drift Y ~ DRIFT_B b|b|,
  X ~ DRIFT_A a|a| and the slowly varying drift's weights and amplitudes;
- ``E`` (E_SIZE,): wind coefficients, wind and current directions, current speed, ramp;
- ``EI`` (EI_SIZE,): component count n, drift switches, group count G;
- ``group`` (n,): the direction group of each slot (slowly varying drift);
- ``work`` (WORK_ROWS, max(n, G)): scratch.

Every sine and cosine is dps_common.kmath.sincos (the same bits interpreted or compiled).
"""
from dps_common.jit import njit
from dps_common.kmath import sincos, sincos_into

# rows of W
B_C, B_S, A_C, A_S, K_N, K_E, OMEGA, PHASE, C_X, C_Y, C_NB, C_NL = range(12)
DRIFT_B, DRIFT_A, SLOW_B, SLOW_A, AMP = range(12, 17)
N_ROWS = 17
# entries of E
E_WX, E_WY, E_WN, E_CBW, E_SBW, E_CBC, E_SBC, E_VC, E_RAMP = range(9)
E_SIZE = 9
# entries of EI
EI_N, EI_DRIFT, EI_SLOW, EI_G = range(4)
EI_SIZE = 4
#: rows of the scratch: arguments b, a, th; their sines and cosines; the term arrays
WORK_ROWS = 17
LOADS_SIZE = 11
#: |x| below this: the series of sinc and sinc' (the direct form loses accuracy as eps/|x|)
SMALL = 1e-4
_S3, _S6, _S30, _S120 = 1.0 / 3.0, 1.0 / 6.0, 1.0 / 30.0, 1.0 / 120.0   # series coefficients


@njit
def ramp(t, ramp_s):
    """Return the current's ramp factor in [0, 1] at time t s: linear over ramp_s (0: none)."""
    if t >= ramp_s:
        return 1.0
    return max(t, 0.0) / ramp_s if ramp_s > 0 else 0.0


@njit
def _sincs(x, s, c, other, inv, n, sinc, sincp):
    """Sinc x = s/x and sinc' x = (c - sinc x)/x per slot, the series where |x| < SMALL.

    inv holds 1 / (x' o') (x' = x, or 1 where |x| < SMALL; o' the same of ``other``), so
    1/x = o' inv: one division per slot for both arguments. The series 1 - x^2/6 + x^4/120,
    x (-1/3 + x^2/30). Both forms are computed and one kept (a select: the loops vectorise;
    each loop writes one row, so that it does).
    """
    for i in range(n):
        xi, oi = x[i], other[i]
        o1 = 1.0 if abs(oi) < SMALL else oi
        x2 = xi * xi
        sinc[i] = 1.0 - x2 * _S6 + x2 * x2 * _S120 if abs(xi) < SMALL else s[i] * (o1 * inv[i])
    for i in range(n):
        xi, oi = x[i], other[i]
        o1 = 1.0 if abs(oi) < SMALL else oi
        sincp[i] = (xi * (xi * xi * _S30 - _S3) if abs(xi) < SMALL
                    else (c[i] - sinc[i]) * (o1 * inv[i]))


@njit
def _inverse(b, a, n, inv):
    """Write 1 / (b' a') into inv, b' = b or 1 where |b| < SMALL (a' likewise)."""
    for i in range(n):
        bi, ai = b[i], a[i]
        inv[i] = 1.0 / ((1.0 if abs(bi) < SMALL else bi) * (1.0 if abs(ai) < SMALL else ai))


@njit
def sum4(a, n):
    """Sum of a[:n] in four interleaved partial sums (a fixed order: the same bits always)."""
    s0 = s1 = s2 = s3 = 0.0
    m = n - n % 4
    for i in range(0, m, 4):
        s0 += a[i]
        s1 += a[i + 1]
        s2 += a[i + 2]
        s3 += a[i + 3]
    for i in range(m, n):
        s0 += a[i]
    return (s0 + s1) + (s2 + s3)


@njit
def _wave_terms(t, x, y, c, s, W, n, drift, work):
    """Arguments, their sines and cosines, and the per-slot load terms into work rows 0-15.

    Rows: 0 b, 1 a, 2 th, 3-5 their sines, 6-8 cosines, 9 X, 10 Y, 11 N, 12 b|b|, 13 a|a|
    (with the drift), 14-15 sinc'(b), sinc'(a) (then free), 16 scratch; sinc(b), sinc(a)
    pass through 9-10.
    """
    b, a, th = work[0], work[1], work[2]
    sb, sa, sth, cb, ca, cth = work[3], work[4], work[5], work[6], work[7], work[8]
    for i in range(n):
        b[i] = W[B_C, i] * c + W[B_S, i] * s
    for i in range(n):
        a[i] = W[A_C, i] * c + W[A_S, i] * s
    for i in range(n):
        th[i] = (W[OMEGA, i] * t + W[PHASE, i]) - (W[K_N, i] * x + W[K_E, i] * y)
    tmp = work[16]
    sincos_into(b, n, sb, cb, tmp)
    sincos_into(a, n, sa, ca, tmp)
    sincos_into(th, n, sth, cth, tmp)
    tx, ty, tn, bb, aa, pb, pa = work[9], work[10], work[11], work[12], work[13], work[14], \
        work[15]
    _inverse(b, a, n, tmp)
    _sincs(b, sb, cb, a, tmp, n, tx, pb)
    _sincs(a, sa, ca, b, tmp, n, ty, pa)
    cx, cy, cnb, cnl = W[C_X], W[C_Y], W[C_NB], W[C_NL]
    for i in range(n):
        tn[i] = (cnb[i] * sa[i] * pb[i] + cnl[i] * sb[i] * pa[i]) * cth[i]
    for i in range(n):
        tx[i] = cx[i] * sa[i] * tx[i] * sth[i]
    for i in range(n):
        ty[i] = cy[i] * sb[i] * ty[i] * sth[i]
    if drift:
        for i in range(n):
            bb[i] = b[i] * abs(b[i])
        for i in range(n):
            aa[i] = a[i] * abs(a[i])


@njit
def _slow_drift(W, n, G, group, work):
    """Slowly varying drift (Y, X): Newman's approximation within each direction group.

    F = sum_g [(sum_i w_i sin th_i)(sum_j A_j sin th_j) + (the same with cos)], w_i the
    weight times b|b| (Y) or a|a| (X); each group's sums in slot order.
    """
    fy = fx = 0.0
    for g in range(G):
        ys = yc = xs = xc = am_s = am_c = 0.0
        for i in range(n):
            if group[i] != g:
                continue
            wy, wx = W[SLOW_B, i] * work[12, i], W[SLOW_A, i] * work[13, i]
            sth, cth = work[5, i], work[8, i]
            ys += wy * sth
            yc += wy * cth
            xs += wx * sth
            xc += wx * cth
            am_s += W[AMP, i] * sth
            am_c += W[AMP, i] * cth
        fy += ys * am_s + yc * am_c
        fx += xs * am_s + xc * am_c
    return fy, fx


@njit
def loads(t, x, y, psi, W, E, EI, group, work, out):
    """Wave, wind, current velocity and cos/sin psi into out (see the module docstring)."""
    s, c = sincos(psi)
    out[9], out[10] = c, s
    # wind: g = bw - psi (direction the wind blows to, relative to the bow)
    cg = E[E_CBW] * c + E[E_SBW] * s
    sg = E[E_SBW] * c - E[E_CBW] * s
    out[3] = E[E_WX] * cg
    out[4] = E[E_WY] * sg
    out[5] = E[E_WN] * (2.0 * sg * cg)
    # current: ramp(t) Vc [cos(bc - psi), sin(bc - psi), 0]
    v = E[E_VC] * ramp(t, E[E_RAMP])
    out[6] = (E[E_CBC] * c + E[E_SBC] * s) * v
    out[7] = (E[E_SBC] * c - E[E_CBC] * s) * v
    out[8] = 0.0
    n = EI[EI_N]
    if n == 0:
        out[0] = out[1] = out[2] = 0.0
        return
    _wave_terms(t, x, y, c, s, W, n, EI[EI_DRIFT] != 0, work)
    X, Y, N = sum4(work[9], n), sum4(work[10], n), sum4(work[11], n)
    if EI[EI_DRIFT]:
        if EI[EI_SLOW]:
            dy, dx = _slow_drift(W, n, EI[EI_G], group, work)
        else:
            wy, wx, bb, aa, db, da = work[14], work[15], work[12], work[13], W[DRIFT_B], \
                W[DRIFT_A]
            for i in range(n):
                wy[i] = db[i] * bb[i]
            for i in range(n):
                wx[i] = da[i] * aa[i]
            dy, dx = sum4(wy, n), sum4(wx, n)
        X += dx
        Y += dy
    out[0], out[1], out[2] = X, Y, N


@njit
def loads_batch(t, eta, W, E, EI, group, work, out):
    """Evaluate loads() of B vessels: eta (B, 3), W (B, N_ROWS, n), out (B, LOADS_SIZE)."""
    for b in range(eta.shape[0]):
        loads(t, eta[b, 0], eta[b, 1], eta[b, 2], W[b], E, EI, group, work, out[b])


def work_size(n, G):
    """Columns of the scratch ``work`` for n slots and G direction groups."""
    return max(n, G, 1)


__all__ = ["loads", "loads_batch", "ramp", "sum4", "work_size", "N_ROWS", "E_SIZE",
           "EI_SIZE", "WORK_ROWS", "LOADS_SIZE", "SMALL"]
