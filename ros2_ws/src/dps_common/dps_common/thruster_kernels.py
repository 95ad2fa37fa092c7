"""The thrusters of a layout as one table for the kernels, and their force (compiled).

``layout_table(layout, dt)`` lays a dps_common.thrusters.ThrusterLayout out as the array
(T_ROWS, m) the plant's and the allocation's kernels read (rows named below: position,
thrust coefficient, speed and thrust limits, azimuth flags and angle limits, slew rate,
the exact force directions of the fixed thrusters, the propeller-speed decay factors over
dt/2 and dt). ``direction(TL, j, a)``: (cos, sin) of thruster j's force at angle a (fixed
ones: exact); ``add_force(TL, j, a, T, f)``: f += T (cos a, sin a, x sin a - y cos a);
``thrust_of(rpm, TL, out)``: K n |n|; ``rpm_of(T, TL, out)``: sign(T) sqrt(|T| / K).
"""
import math

import numpy as np

from dps_common.jit import njit
from dps_common.kmath import sincos

T_X, T_Y, T_K, T_NMAX, T_NMIN, T_TMAX, T_AZ, T_FULL, T_AMIN, T_AMAX, T_SLEW = range(11)
T_COS, T_SIN, T_DECAY_H, T_DECAY_F, T_FIXED = range(11, 16)
T_ROWS = 16


def layout_table(lay, dt):
    """Return the table (T_ROWS, m) of ThrusterLayout ``lay`` stepping every dt s."""
    TL = np.zeros((T_ROWS, lay.m))
    TL[T_X], TL[T_Y], TL[T_K] = lay.x, lay.y, lay.K
    TL[T_NMAX], TL[T_NMIN], TL[T_TMAX] = lay.n_max, lay.n_min, lay.T_max
    TL[T_AZ], TL[T_FULL] = lay.azimuth, lay.full_turn
    TL[T_AMIN], TL[T_AMAX], TL[T_SLEW] = lay.alpha_min, lay.alpha_max, lay.slew
    tunnel = np.array([t == "tunnel" for t in lay.types])
    TL[T_COS], TL[T_SIN] = np.where(tunnel, 0.0, 1.0), np.where(tunnel, 1.0, 0.0)
    TL[T_DECAY_H], TL[T_DECAY_F] = np.exp(-0.5 * dt / lay.T_n), np.exp(-dt / lay.T_n)
    TL[T_FIXED] = np.where(lay.azimuth, 0.0, lay.fixed_angle)
    return TL


@njit
def direction(TL, j, a):
    """(cos, sin) of thruster j's force direction at angle a (fixed ones: exact)."""
    if TL[T_AZ, j] > 0.0:
        s, c = sincos(a)
        return c, s
    return TL[T_COS, j], TL[T_SIN, j]


@njit
def add_force(TL, j, a, T, f):
    """Add thrust T of thruster j at angle a to the force f (3,)."""
    c, s = direction(TL, j, a)
    f[0] += c * T
    f[1] += s * T
    f[2] += (TL[T_X, j] * s - TL[T_Y, j] * c) * T


@njit
def thrust_of(rpm, TL, out):
    """Write K n |n| per thruster (N) into out."""
    for j in range(rpm.shape[0]):
        out[j] = TL[T_K, j] * rpm[j] * abs(rpm[j])


@njit
def rpm_of(T, TL, out):
    """Write sign(T) sqrt(|T| / K) per thruster (rpm) into out."""
    for j in range(T.shape[0]):
        r = math.sqrt(abs(T[j]) / TL[T_K, j])
        out[j] = r if T[j] > 0.0 else (-r if T[j] < 0.0 else 0.0)
