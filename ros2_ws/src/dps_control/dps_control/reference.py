"""Reference model: Fossen's third-order filter per DOF with speed limits (spec section 4).

Pure core: numpy only. Per DOF (earth frame x, y, psi)::

    eta_d''' + (2 zeta + 1) w eta_d'' + (2 zeta + 1) w^2 eta_d' + w^3 eta_d = w^3 r

implemented as the state (eta_d, v_d, a_d) with the velocity saturated where it is used
(``eta_d' = sat(v_d)`` and in the damping term) and the state v_d clipped after every step,
so the filter neither exceeds the speed limits nor winds up behind them. The xy speed is
limited in norm (``|v_xy| <= v_max``), the yaw rate per component (``|r| <= r_max``). While a
limit is active the outward component of a_d is removed (acceleration anti-windup), so the
filter comes off the limit without a lag-induced overshoot. The heading target enters
through the wrapped error ``wrap(r_psi - psi_d)``, so a target across +-180 deg is reached
the short way round. Each step is one RK4 step of length dt: deterministic, a pure function
of the initial pose and the sequence of targets. The arithmetic is the compiled kernel
dps_control.reference_kernels; ReferenceModel holds its state and settings.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from dps_common import schema
from dps_common.marine import DEFAULT_DT, wrap_angle
from dps_common.schema import setting

from dps_control import reference_kernels as rk

__all__ = ["ReferenceConfig", "ReferenceModel"]


@dataclass
class ReferenceConfig:
    """Settings of the reference model (spec section 4), per earth DOF (x, y, psi)."""

    omega: tuple = setting((0.25, 0.25, 0.05), "natural frequencies of the 3rd-order filter",
                           "rad/s", above=0.0, max=100.0, elements=("x", "y", "psi"))
    zeta: tuple = setting((1.0, 1.0, 1.0), "relative damping of the filter", above=0.0,
                          max=100.0, elements=("x", "y", "psi"))
    v_max: float = setting(0.5, "speed limit of the reference (xy norm)", "m/s", above=0.0,
                           max=20.0)
    r_max_deg: float = setting(0.4, "yaw-rate limit of the reference", "deg/s", above=0.0,
                               max=90.0)
    raw_steps: bool = setting(False, "use the raw waypoints as reference (no filter; the "
                              "paper's literal mode)")


class ReferenceModel:
    """Speed-limited third-order reference filter; ``step(target) -> (eta_d, eta_d_dot)``.

    ``dt`` (s), ``eta0`` initial pose (m, m, rad), ``config`` a ReferenceConfig, or its fields
    as keywords (omega, zeta, v_max, r_max_deg, raw_steps).
    """

    def __init__(self, dt=DEFAULT_DT, eta0=(0.0, 0.0, 0.0), config=None, **settings):
        if config is None:
            config = schema.from_mapping(ReferenceConfig, settings, owner="reference")
        elif settings:
            config = schema.updated(config, settings)
        self.config = config
        try:
            self.dt = float(dt)
        except (TypeError, ValueError):
            raise ValueError(f"reference: dt = {dt!r} is not a number") from None
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"reference: dt = {dt!r} must be finite and > 0")
        self.omega = np.array(config.omega)
        self.zeta = np.array(config.zeta)
        self.v_max = config.v_max
        self.r_max_deg = config.r_max_deg
        self.r_max = math.radians(self.r_max_deg)
        self.raw_steps = bool(config.raw_steps)
        eta0 = np.asarray(eta0, dtype=float).reshape(-1)
        if eta0.shape != (3,) or not np.all(np.isfinite(eta0)):
            raise ValueError(f"reference: eta0 = {eta0.tolist()} must be 3 finite numbers")
        self.eta0 = eta0
        RC = np.zeros(rk.RC_SIZE)
        RC[rk.RC_C0:rk.RC_C0 + 3] = self.omega ** 3
        RC[rk.RC_C1:rk.RC_C1 + 3] = (2.0 * self.zeta + 1.0) * self.omega ** 2
        RC[rk.RC_C2:rk.RC_C2 + 3] = (2.0 * self.zeta + 1.0) * self.omega
        RC[rk.RC_VMAX], RC[rk.RC_RMAX], RC[rk.RC_RAW] = self.v_max, self.r_max, self.raw_steps
        self.settings = RC
        self._out = np.zeros(6)
        self._work = np.zeros((5, 9))
        self.reset()

    def reset(self, eta0=None):
        """Restart at rest at ``eta0`` (default: the constructor's)."""
        if eta0 is not None:
            eta0 = np.asarray(eta0, dtype=float).reshape(-1)
            if eta0.shape != (3,) or not np.all(np.isfinite(eta0)):
                raise ValueError(f"reference: eta0 = {eta0.tolist()} must be 3 finite numbers")
            self.eta0 = eta0.copy()
        #: the filter's state [eta_d (heading unwrapped), v_d, a_d] (9,)
        self.state = np.zeros(9)
        self.state[0:3] = self.eta0

    @property
    def eta_d(self):
        """Current eta_d (3,), heading wrapped to (-pi, pi]."""
        return np.array([self.state[0], self.state[1], wrap_angle(float(self.state[2]))])

    @property
    def eta_d_dot(self):
        """Current eta_d_dot (3,) (earth frame; the state's velocity, kept within the limits)."""
        return self.state[3:6].copy()

    def step(self, eta_target):
        """Advance one dt towards ``eta_target`` (x m, y m, psi rad).

        Returns the new (eta_d, eta_d_dot), each (3,), heading wrapped to (-pi, pi].
        """
        try:
            r = np.array([float(v) for v in eta_target])
        except (TypeError, ValueError):
            raise ValueError(f"reference: eta_target = {eta_target!r} must be 3 numbers") from None
        if len(r) != 3 or not np.all(np.isfinite(r)):
            raise ValueError(f"reference: eta_target = {r.tolist()} must be 3 finite numbers")
        rk.step(self.state, r, self.settings, self.dt, self._out, self._work)
        return self._out[0:3].copy(), self._out[3:6].copy()
