"""The settings every node shares and the kinematic helpers every package uses (pure).

Frames (Fossen): earth-fixed NED eta = (x m north, y m east, psi rad from north), body FSD
nu = (u m/s surge, v m/s sway, r rad/s yaw rate), tau = (X N, Y N, N N*m). SI, dimensional
(spec section 2).

The one place for: the settings every node shares (``Timing.dt``, ``VesselConfig`` M, D and
thrust limits, their defaults from the vessel file, dps_common.vessel), the rotation J(psi)
and its application to vectors, angle wrapping, the saturation rule, yaw <-> quaternion and
the NED <-> ENU change of earth frame (``NED_IN_ENU``, ``enu_to_ned``: 3D viewers' z-up world).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dps_common.schema import SettingError, setting
from dps_common.vessel import default_vessel

__all__ = ["DEFAULT_DT", "DOFS", "Timing", "VesselConfig", "rotation", "to_body", "to_earth",
           "wrap_angle", "observed_eta", "saturate", "check_spd", "yaw_to_quaternion",
           "quaternion_to_yaw", "NED_IN_ENU", "enu_to_ned"]

#: The suite's step, s (Timing.dt's default; every node and the in-memory loop).
DEFAULT_DT = 0.1
#: Names of the three body-frame degrees of freedom, in order.
DOFS = ("surge", "sway", "yaw")
_VESSEL = default_vessel()


# ------------------------------------------------------------------------ shared settings
@dataclass
class Timing:
    """The step every node of a run shares.

    The plant integrates, the controllers sample and the reference is sampled at t_k = k * dt
    (nodes check it against state stamps).
    """

    dt: float = setting(DEFAULT_DT, "step of the plant, the controllers and the reference; every "
                        "node of a run must use the same", "s", above=0.0, max=10.0)


@dataclass
class VesselConfig:
    """Nominal vessel model shared by the plant and the controllers.

    The defaults are the suite's vessel file's (dps_common.vessel, the Northern Clipper).
    """

    M: np.ndarray = setting(_VESSEL.M, "inertia matrix M (rigid body plus added mass), row-major "
                            "3x3", "kg, kg*m, kg*m^2")
    D: np.ndarray = setting(_VESSEL.D, "linear damping matrix D, row-major 3x3",
                            "N*s/m, N*s, N*m*s")
    tau_max: tuple = setting(tuple(_VESSEL.tau_max), "upper thrust limits per DOF (eq. 4)",
                             "N, N, N*m", min=-1e10, max=1e10, elements=DOFS)
    tau_min: tuple = setting(tuple(-_VESSEL.tau_max), "lower thrust limits per DOF (eq. 4)",
                             "N, N, N*m", min=-1e10, max=1e10, elements=DOFS)

    def check(self):
        """M symmetric positive definite; tau_min < tau_max per DOF."""
        try:
            check_spd(self.M, "M")
        except ValueError as exc:
            raise SettingError(type(self).__name__, "M", self.M,
                               str(exc).split(": ", 1)[-1]) from None
        for i, dof in enumerate(DOFS):
            if not self.tau_min[i] < self.tau_max[i]:
                raise SettingError(type(self).__name__, "tau_min", self.tau_min,
                                   f"{dof} must be < tau_max {dof} = {self.tau_max[i]:g}")


# ------------------------------------------------------------------------------ kinematics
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


def _stacked(x, y, v):
    """[x, y, v_z] as one new (..., 3) array (x, y: the rotated components)."""
    out = np.empty(x.shape + (3,))
    out[..., 0] = x
    out[..., 1] = y
    out[..., 2] = v[..., 2]
    return out


def to_body(psi, v, cs=None):
    """J(psi)^T v for earth-frame vectors v (..., 3); ``cs`` = (cos psi, sin psi) if known."""
    c, s = (np.cos(psi), np.sin(psi)) if cs is None else cs
    v = np.asarray(v, dtype=float)
    vx, vy = v[..., 0], v[..., 1]
    return _stacked(np.asarray(c * vx + s * vy), c * vy - s * vx, v)


def to_earth(psi, v, cs=None):
    """J(psi) v for body-frame vectors v (..., 3)."""
    c, s = (np.cos(psi), np.sin(psi)) if cs is None else cs
    v = np.asarray(v, dtype=float)
    vx, vy = v[..., 0], v[..., 1]
    return _stacked(np.asarray(c * vx - s * vy), s * vx + c * vy, v)


_PI = math.pi
_TWO_PI = 2.0 * math.pi


def wrap_angle(a):
    """Wrap angle(s) in rad to (-pi, pi]; values already inside are returned bit for bit.

    A Python float for scalar input (fast path, no numpy), else an array.
    """
    if isinstance(a, float):
        if -_PI < a <= _PI:
            return a
        if not math.isfinite(a):
            return math.nan
        w = math.fmod(a + _PI, _TWO_PI)
        if w < 0.0:
            w += _TWO_PI
        w -= _PI
        return _PI if w == -_PI else w
    a = np.asarray(a, dtype=float)
    inside = (a > -np.pi) & (a <= np.pi)
    if a.ndim and inside.all():
        return a.copy()
    w = np.mod(a + np.pi, 2.0 * np.pi) - np.pi
    w = np.where(w == -np.pi, np.pi, w)
    w = np.where(inside, a, w)
    return float(w) if w.ndim == 0 else w


def observed_eta(eta):
    """Eta as the plant publishes it (VesselState.eta): heading wrapped to (-pi, pi]."""
    out = np.array(eta, dtype=float)
    out[..., 2] = wrap_angle(out[..., 2])
    return out


def saturate(tau, tau_min, tau_max):
    """Apply the suite's saturation rule (eq. 4): clip tau per DOF to [tau_min, tau_max].

    Returns (tau_sat, at_limit): at_limit is True where tau is at or beyond a limit (a
    command exactly at the limit counts as saturated, as a fuzzy output at +-U is).
    Shapes broadcast; N, N, N*m.
    """
    tau = np.asarray(tau, dtype=float)
    tau_sat = np.minimum(np.maximum(tau, tau_min), tau_max)
    return tau_sat, (tau >= tau_max) | (tau <= tau_min)


def check_spd(M, name):
    """Return M as a float (n, n) array; raise ValueError if not symmetric positive definite.

    The message is ``<name> is not symmetric positive definite: <why>``.
    """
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


def yaw_to_quaternion(psi):
    """(x, y, z, w) of a rotation by psi rad about the z (down) axis."""
    half = 0.5 * float(psi)
    return 0.0, 0.0, math.sin(half), math.cos(half)


def quaternion_to_yaw(x, y, z, w):
    """Yaw (rad, (-pi, pi]) of a quaternion; exact inverse of yaw_to_quaternion."""
    return wrap_angle(2.0 * math.atan2(z, w)) if (x == 0.0 and y == 0.0) else float(
        math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


#: Rotation (x, y, z, w) of the NED earth frame in its ENU counterpart (x <-> y, z flipped:
#: 180 deg about (1, 1, 0)/sqrt 2); the transform ENU parent -> NED child of a 3D view.
NED_IN_ENU = (math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0)


def enu_to_ned(x, y, yaw):
    """Return an ENU pose (x east m, y north m, yaw rad from east, counter-clockwise) in NED.

    Returns (x north m, y east m, psi rad from north, clockwise seen from above), psi wrapped.
    """
    return float(y), float(x), wrap_angle(0.5 * math.pi - float(yaw))
