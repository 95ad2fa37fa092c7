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
of the initial pose and the sequence of targets.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from dps_common import schema
from dps_common.marine import DEFAULT_DT, wrap_angle
from dps_common.schema import setting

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
        c2 = (2.0 * self.zeta + 1.0) * self.omega
        c1 = (2.0 * self.zeta + 1.0) * self.omega ** 2
        c0 = self.omega ** 3
        self._k = (c0.tolist(), c1.tolist(), c2.tolist())
        self.reset()

    def reset(self, eta0=None):
        """Restart at rest at ``eta0`` (default: the constructor's)."""
        if eta0 is not None:
            eta0 = np.asarray(eta0, dtype=float).reshape(-1)
            if eta0.shape != (3,) or not np.all(np.isfinite(eta0)):
                raise ValueError(f"reference: eta0 = {eta0.tolist()} must be 3 finite numbers")
            self.eta0 = eta0.copy()
        self.x = [float(v) for v in self.eta0]     # eta_d, heading unwrapped internally
        self.v = [0.0, 0.0, 0.0]
        self.a = [0.0, 0.0, 0.0]

    # ------------------------------------------------------------------ internals
    # Plain Python floats: the filter runs once per control step and small numpy arrays
    # would cost ten times more than the arithmetic.
    def _sat(self, v):
        vx, vy, r = v
        n = math.hypot(vx, vy)
        if n > self.v_max:
            f = self.v_max / n
            vx, vy = vx * f, vy * f
        rm = self.r_max
        r = rm if r > rm else (-rm if r < -rm else r)
        return [vx, vy, r]

    def _deriv(self, x, v, a, r):
        vs = self._sat(v)
        err = [r[0] - x[0], r[1] - x[1], wrap_angle(r[2] - x[2])]
        c0, c1, c2 = self._k
        adot = [c0[i] * err[i] - c2[i] * a[i] - c1[i] * vs[i] for i in range(3)]
        return vs, a, adot

    @property
    def eta_d(self):
        """Current eta_d (3,), heading wrapped to (-pi, pi]."""
        return np.array([self.x[0], self.x[1], wrap_angle(self.x[2])])

    @property
    def eta_d_dot(self):
        """Current eta_d_dot (3,) (earth frame, speed-limited)."""
        return np.array(self._sat(self.v))

    def step(self, eta_target):
        """Advance one dt towards ``eta_target`` (x m, y m, psi rad).

        Returns the new (eta_d, eta_d_dot), each (3,), heading wrapped to (-pi, pi].
        """
        try:
            r = [float(v) for v in eta_target]
        except (TypeError, ValueError):
            raise ValueError(f"reference: eta_target = {eta_target!r} must be 3 numbers") from None
        if len(r) != 3 or not all(math.isfinite(v) for v in r):
            raise ValueError(f"reference: eta_target = {r} must be 3 finite numbers")
        if self.raw_steps:
            self.x = r
            self.v = [0.0, 0.0, 0.0]
            self.a = [0.0, 0.0, 0.0]
            return np.array([r[0], r[1], wrap_angle(r[2])]), np.zeros(3)
        h = self.dt
        h2 = 0.5 * h
        x, v, a = self.x, self.v, self.a
        k1x, k1v, k1a = self._deriv(x, v, a, r)
        k2x, k2v, k2a = self._deriv([x[i] + h2 * k1x[i] for i in range(3)],
                                    [v[i] + h2 * k1v[i] for i in range(3)],
                                    [a[i] + h2 * k1a[i] for i in range(3)], r)
        k3x, k3v, k3a = self._deriv([x[i] + h2 * k2x[i] for i in range(3)],
                                    [v[i] + h2 * k2v[i] for i in range(3)],
                                    [a[i] + h2 * k2a[i] for i in range(3)], r)
        k4x, k4v, k4a = self._deriv([x[i] + h * k3x[i] for i in range(3)],
                                    [v[i] + h * k3v[i] for i in range(3)],
                                    [a[i] + h * k3a[i] for i in range(3)], r)
        h6 = h / 6.0
        self.x = [x[i] + h6 * (k1x[i] + 2.0 * k2x[i] + 2.0 * k3x[i] + k4x[i]) for i in range(3)]
        v_new = [v[i] + h6 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]) for i in range(3)]
        a_new = [a[i] + h6 * (k1a[i] + 2.0 * k2a[i] + 2.0 * k3a[i] + k4a[i]) for i in range(3)]
        vs = self._sat(v_new)
        # acceleration anti-windup: on a limit, drop the outward component of a
        nxy = math.hypot(vs[0], vs[1])
        if nxy > 0.0 and nxy >= self.v_max * (1.0 - 1e-12):
            ux, uy = vs[0] / nxy, vs[1] / nxy
            out = a_new[0] * ux + a_new[1] * uy
            if out > 0.0:
                a_new[0] -= out * ux
                a_new[1] -= out * uy
        if abs(vs[2]) >= self.r_max * (1.0 - 1e-12) and a_new[2] * vs[2] > 0.0:
            a_new[2] = 0.0
        self.v = vs
        self.a = a_new
        return self.eta_d, np.array(vs)
