"""Northern Clipper vessel data and small kinematic helpers (numpy only).

Frames (Fossen): earth-fixed NED eta = (x m north, y m east, psi rad from north),
body FSD nu = (u m/s surge, v m/s sway, r rad/s yaw rate), tau = (X N, Y N, N N*m).
All matrices are SI and dimensional (spec section 2).
"""
import numpy as np

__all__ = [
    "NC_M", "NC_D", "NC_TAU_MAX", "NC_L", "NC_B", "NC_T", "NC_MASS",
    "rotation", "wrap_angle", "saturate", "check_spd",
]

#: Rigid-body plus added mass, kg, kg, kg*m^2 (spec section 2).
NC_M = np.diag([5.3122e6, 8.2831e6, 3.7454e9])
#: Linear damping, N*s/m, N*s/m, N*m*s/rad (spec section 2).
NC_D = np.array([[5.0242e4, 0.0, 0.0],
                 [0.0, 2.7229e5, -4.3933e6],
                 [0.0, -4.3933e6, 4.1894e8]])
#: Thrust limits per DOF |tau_i| <= NC_TAU_MAX_i, N, N, N*m (eq. 4, SI not kN).
NC_TAU_MAX = np.array([2.268e6, 2.272e6, 3.674e6])
#: Main dimensions, m, and displaced mass, kg.
NC_L = 82.0
NC_B = 18.0
NC_T = 4.6
NC_MASS = 4.5915e6

for _a in (NC_M, NC_D, NC_TAU_MAX):
    _a.setflags(write=False)


def rotation(psi):
    """J(psi): body -> earth rotation about the down axis, shape psi.shape + (3, 3)."""
    psi = np.asarray(psi, dtype=float)
    c, s = np.cos(psi), np.sin(psi)
    J = np.zeros(psi.shape + (3, 3))
    J[..., 0, 0] = c
    J[..., 0, 1] = -s
    J[..., 1, 0] = s
    J[..., 1, 1] = c
    J[..., 2, 2] = 1.0
    return J


def wrap_angle(a):
    """Wrap angle(s) in rad to (-pi, pi]; a float for scalar input, else an array."""
    a = np.asarray(a, dtype=float)
    w = np.pi - np.mod(np.pi - a, 2.0 * np.pi)
    w = np.where(w <= -np.pi, w + 2.0 * np.pi, w)
    return float(w) if w.ndim == 0 else w


def saturate(tau, tau_min, tau_max):
    """Clip tau per DOF to [tau_min, tau_max] (eq. 4).

    Returns (tau_sat, saturated) where saturated is a bool array, True for every entry
    that was clipped. Shapes broadcast; N, N, N*m.
    """
    tau = np.asarray(tau, dtype=float)
    lo = np.asarray(tau_min, dtype=float)
    hi = np.asarray(tau_max, dtype=float)
    sat = (tau > hi) | (tau < lo)
    return np.minimum(np.maximum(tau, lo), hi), sat


def check_spd(M, name):
    """Return M as a float (n, n) array or raise ValueError if not symmetric positive definite."""
    prefix = f"{name} is not symmetric positive definite: "
    try:
        A = np.array(M, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(prefix + f"not a numeric matrix ({M!r})") from None
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise ValueError(prefix + f"shape {A.shape} is not square")
    if not np.all(np.isfinite(A)):
        raise ValueError(prefix + "contains NaN or Inf")
    scale = float(np.max(np.abs(A)))
    asym = float(np.max(np.abs(A - A.T)))
    if asym > 1e-9 * scale:
        raise ValueError(prefix + f"max |M - M^T| = {asym:.6g}")
    lam_min = float(np.linalg.eigvalsh(0.5 * (A + A.T))[0])
    if not lam_min > 0.0:
        raise ValueError(prefix + f"smallest eigenvalue {lam_min:.6g} <= 0")
    return A
