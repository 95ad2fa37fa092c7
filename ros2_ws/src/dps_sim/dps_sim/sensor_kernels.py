"""Kernel of the position and heading sensors: one vessel, one step (compiled).

The error model is dps_sim.sensors' (its docstring): measurement = truth + bias + white,
the bias a Gauss-Markov process discretised exactly. ``measure(k, eta, z, bias, SP,
gnss_ok, gyro_ok, out)`` advances the bias (3,) from step k-1 to k with the normals
z[3:6] (not at k = 0), adds the white noise z[0:3] and writes x, y (m, NED) and psi (rad,
wrapped) into out (3,), NaN where the sensor gives no measurement (``gnss_ok`` /
``gyro_ok`` false: not sampled or in a dropout). ``SP`` (SP_SIZE,): white std, the bias
factors phi and its drive (3 each, x, y, psi).
"""
import math

from dps_common.jit import njit
from dps_common.kmath import wrap

SP_WHITE, SP_PHI, SP_DRIVE = 0, 3, 6
SP_SIZE = 9


@njit
def advance_bias(bias, z, SP):
    """Advance the Gauss-Markov bias one step: bias <- phi bias + drive z[3:6]."""
    for i in range(3):
        bias[i] = SP[SP_PHI + i] * bias[i] + SP[SP_DRIVE + i] * z[3 + i]


@njit
def measure(k, eta, z, bias, SP, gnss_ok, gyro_ok, out):
    """Measurements of step k (see the module docstring)."""
    if k > 0:
        advance_bias(bias, z, SP)
    n0 = bias[0] + SP[SP_WHITE] * z[0]
    n1 = bias[1] + SP[SP_WHITE + 1] * z[1]
    n2 = bias[2] + SP[SP_WHITE + 2] * z[2]
    out[0] = eta[0] + n0 if gnss_ok else math.nan
    out[1] = eta[1] + n1 if gnss_ok else math.nan
    out[2] = wrap(eta[2] + n2) if gyro_ok else math.nan
