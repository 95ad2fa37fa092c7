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

# The vessel data, rotation and angle wrapping live in dps_common.marine (shared with the
# controllers and the scorer); re-exported here as the plant's API.
from dps_common.marine import (NC_B, NC_D, NC_L, NC_M, NC_MASS, NC_T,  # noqa: E402,F401
                               NC_TAU_MAX, rotation, wrap_angle)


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
