"""Kernels of the wave-filtering observer (EKF, 18 states): one vessel, one step (compiled).

The model and the filter are dps_control.observer's (its docstring). Data: ``Fc`` (18, 18)
the Jacobian's constant part (everything but the J(psi) terms), ``Qh`` (18, 18) = Qc dt/2,
``Minv`` (3, 3), ``OV`` (OV_SIZE,): measurement variances, the wave model's xi2_dot
coefficients and the initial mean and covariance (offsets below). State: ``x`` (18,),
``P`` (18, 18). ``work`` (WORK, 18, 18) scratch whose off-block entries stay zero.

``update(first, steps, x, P, tau, gnss_ok, gyro_ok, y, ...)`` starts the filter (first) or
predicts ``steps`` steps with tau (3,) held and corrects with the coordinates measured
(y: x, y, psi); ``estimate`` writes eta (psi wrapped), nu, eta_wave, nu_wave, bias, eta_std,
nu_std and the innovation into out (8, 3). The state transition is block diagonal (wave
xi 0-5, low frequency eta b nu 6-14, sensor biases 15-17): Phi = expm(F dt) and
Psi = int_0^dt expm(F s) ds (4th-order series) are formed per block.
"""
import math

from dps_common.jit import njit
from dps_common.kmath import sincos, wrap

N = 18
BLOCKS = ((0, 6), (6, 9), (15, 3))
OV_R, OV_WA, OV_WB, OV_ETA0, OV_VAR0, OV_VARM, OV_DIAG, OV_FROM = 0, 3, 6, 9, 12, 15, 18, 36
OV_SIZE = 37
WORK = 7
#: the state columns a measurement of coordinate i sees: eta_i + xi2_i + beta_i
SEEN = ((6, 3, 15), (7, 4, 16), (8, 5, 17))


@njit
def derivative(x, tau, Fc, Minv, f):
    """Compute f (18,) = x_dot of the process model without noise (tau body frame)."""
    for i in range(N):
        acc = 0.0
        for j in range(N):
            acc += Fc[i, j] * x[j]
        f[i] = acc
    s, c = sincos(x[8])
    u, v, bx, by = x[12], x[13], x[9], x[10]
    f[6] += c * u - s * v                         # J(psi) nu, x and y
    f[7] += s * u + c * v
    lx, ly = c * bx + s * by, c * by - s * bx     # J(psi)^T b, x and y
    for i in range(3):
        f[12 + i] += ((Minv[i, 0] * tau[0] + Minv[i, 1] * tau[1]) + Minv[i, 2] * tau[2]) \
            + (lx * Minv[i, 0] + ly * Minv[i, 1])


@njit
def jacobian(x, Fc, Minv, F):
    """F (18, 18) = d x_dot / d x at x."""
    for i in range(N):
        for j in range(N):
            F[i, j] = Fc[i, j]
    s, c = sincos(x[8])
    u, v, bx, by = x[12], x[13], x[9], x[10]
    F[6, 8], F[7, 8] = -s * u - c * v, c * u - s * v
    F[6, 12], F[6, 13], F[7, 12], F[7, 13] = c, -s, s, c
    dx, dy = -s * bx + c * by, -c * bx - s * by   # d/dpsi J^T b
    for i in range(3):
        F[12 + i, 8] = dx * Minv[i, 0] + dy * Minv[i, 1]
        F[12 + i, 9] = c * Minv[i, 0] - s * Minv[i, 1]
        F[12 + i, 10] = s * Minv[i, 0] + c * Minv[i, 1]


@njit
def _series(A, S, T, h, o, n):
    """Phi (into A) and Psi (into S) of the block (o, n) of A = F h, 4th-order Horner series."""
    for i in range(o, o + n):
        for j in range(o, o + n):
            S[i, j] = (1.0 if i == j else 0.0) + A[i, j] / 4.0
    for div in (3.0, 2.0):
        for i in range(o, o + n):
            for j in range(o, o + n):
                acc = 0.0
                for m in range(o, o + n):
                    acc += A[i, m] * S[m, j]
                T[i, j] = (1.0 if i == j else 0.0) + acc / div
        for i in range(o, o + n):
            for j in range(o, o + n):
                S[i, j] = T[i, j]
    for i in range(o, o + n):
        for j in range(o, o + n):
            acc = 0.0
            for m in range(o, o + n):
                acc += A[i, m] * S[m, j]
            T[i, j] = (1.0 if i == j else 0.0) + acc
    for i in range(o, o + n):
        for j in range(o, o + n):
            A[i, j] = T[i, j]
            S[i, j] = h * S[i, j]


@njit
def predict(x, P, tau, Fc, Minv, Qh, dt, work):
    """Advance mean and covariance one step with tau (3,) held over it."""
    A, Psi, T, M, f = work[0], work[1], work[2], work[3], work[4, 0]
    jacobian(x, Fc, Minv, A)
    for o, n in BLOCKS:
        for i in range(o, o + n):
            for j in range(o, o + n):
                A[i, j] = A[i, j] * dt
        _series(A, Psi, T, dt, o, n)
    Phi = A
    derivative(x, tau, Fc, Minv, f)
    for o, n in BLOCKS:                      # x + Psi f: exact for the linear part
        for i in range(o, o + n):
            acc = 0.0
            for m in range(o, o + n):
                acc += Psi[i, m] * f[m]
            work[4, 1, i] = acc
    for i in range(N):
        x[i] = x[i] + work[4, 1, i]
    # P = Phi (P + Qc h/2) Phi^T + Qc h/2, then symmetrised
    for i in range(N):
        for j in range(N):
            M[i, j] = P[i, j] + Qh[i, j]
    for o, n in BLOCKS:
        for i in range(o, o + n):
            for j in range(N):
                acc = 0.0
                for m in range(o, o + n):
                    acc += Phi[i, m] * M[m, j]
                T[i, j] = acc
    for o, n in BLOCKS:
        for j in range(o, o + n):
            for i in range(N):
                acc = 0.0
                for m in range(o, o + n):
                    acc += T[i, m] * Phi[j, m]
                M[i, j] = acc + Qh[i, j]
    for i in range(N):
        for j in range(N):
            P[i, j] = 0.5 * (M[i, j] + M[j, i])


@njit
def correct(i, y, x, P, OV, work):
    """Scalar update with coordinate i (0 x, 1 y, 2 psi) measured as y; returns the innovation."""
    a, b, c = SEEN[i]
    innov = y - ((x[a] + x[b]) + x[c])
    if i == 2:
        innov = wrap(innov)
    PHt = work[5, 0]
    for r in range(N):
        PHt[r] = (P[r, a] + P[r, b]) + P[r, c]
    S = ((PHt[a] + PHt[b]) + PHt[c]) + OV[OV_R + i]
    K = work[5, 1]
    for r in range(N):
        K[r] = PHt[r] / S
        x[r] = x[r] + K[r] * innov
    for r in range(N):
        for q in range(N):
            P[r, q] = P[r, q] - K[r] * PHt[q]
    return innov


@njit
def start(x, P, gnss_ok, gyro_ok, y, OV):
    """Set the initial mean and covariance from the settings and the first measurement."""
    for r in range(N):
        x[r] = 0.0
        for q in range(N):
            P[r, q] = 0.0
        P[r, r] = OV[OV_DIAG + r]
    for i in range(3):
        x[6 + i] = OV[OV_ETA0 + i]
        P[6 + i, 6 + i] = OV[OV_VAR0 + i]
    if OV[OV_FROM] > 0.0:
        for i in range(3):
            if gnss_ok if i < 2 else gyro_ok:
                x[6 + i] = y[i]
                P[6 + i, 6 + i] = OV[OV_VARM + i]


@njit
def estimate(x, P, OV, innov, out):
    """Write the estimate of the current state into out (8, 3) (see the module docstring)."""
    s, c = sincos(x[8])
    w = (OV[OV_WA] * x[0] + OV[OV_WB] * x[3], OV[OV_WA + 1] * x[1] + OV[OV_WB + 1] * x[4],
         OV[OV_WA + 2] * x[2] + OV[OV_WB + 2] * x[5])     # xi2_dot, earth frame
    for i in range(3):
        out[0, i], out[1, i], out[2, i], out[4, i] = x[6 + i], x[12 + i], x[3 + i], x[9 + i]
        var = (P[6 + i, 6 + i] + P[3 + i, 3 + i]) + 2.0 * P[6 + i, 3 + i]
        out[5, i] = math.sqrt(max(var, 0.0))
        out[6, i] = math.sqrt(max(P[12 + i, 12 + i], 0.0))
        out[7, i] = innov[i]
    out[0, 2] = wrap(x[8])
    out[3, 0], out[3, 1], out[3, 2] = c * w[0] + s * w[1], c * w[1] - s * w[0], w[2]


@njit
def update(first, steps, x, P, tau, gnss_ok, gyro_ok, y, Fc, Minv, Qh, OV, dt, work, out):
    """One update of the filter (see the module docstring); the estimate into out (8, 3)."""
    innov = (math.nan, math.nan, math.nan)
    if first:
        start(x, P, gnss_ok, gyro_ok, y, OV)
    else:
        for _ in range(steps):
            predict(x, P, tau, Fc, Minv, Qh, dt, work)
        i0 = i1 = i2 = math.nan
        if gnss_ok:
            i0 = correct(0, y[0], x, P, OV, work)
            i1 = correct(1, y[1], x, P, OV, work)
        if gyro_ok:
            i2 = correct(2, y[2], x, P, OV, work)
        innov = (i0, i1, i2)
    estimate(x, P, OV, innov, out)
