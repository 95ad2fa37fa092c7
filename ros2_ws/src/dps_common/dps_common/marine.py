"""Northern Clipper data and the kinematic helpers every package shares (numpy only).

Frames (Fossen): earth-fixed NED eta = (x m north, y m east, psi rad from north), body FSD
nu = (u m/s surge, v m/s sway, r rad/s yaw rate), tau = (X N, Y N, N N*m). SI, dimensional
(spec section 2).
"""
import numpy as np

#: Rigid-body plus added mass, kg, kg, kg*m^2.
NC_M = np.diag([5.3122e6, 8.2831e6, 3.7454e9])
#: Linear damping, N*s/m, N*s/m, N*m*s/rad.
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
    """Wrap angle(s) in rad to (-pi, pi]; values already inside are returned bit for bit.
    A float for scalar input, else an array."""
    a = np.asarray(a, dtype=float)
    w = np.mod(a + np.pi, 2.0 * np.pi) - np.pi
    w = np.where(w == -np.pi, np.pi, w)
    w = np.where((a > -np.pi) & (a <= np.pi), a, w)
    return float(w) if w.ndim == 0 else w


def observed_eta(eta):
    """eta as the plant publishes it (VesselState.eta): heading wrapped to (-pi, pi]."""
    out = np.array(eta, dtype=float)
    out[..., 2] = wrap_angle(out[..., 2])
    return out
