"""The plant driven by its thrusters: propeller-speed and azimuth dynamics, faults (numpy).

``ThrusterPlant`` is the 3-DOF plant of dps_sim.plant whose force comes from the m thrusters
of a layout (dps_common.thrusters) instead of a saturated generalized tau. Per thruster i
its state is the propeller speed n_i (rpm), the angle alpha_i (rad; fixed for tunnel and
main thrusters) and whether it is available; the thrust is ``T_i = K_i n_i |n_i|`` (N).

One ``step(n_cmd, alpha_cmd)`` holds the commands over [t_k, t_k + dt) and moves each
thruster by the exact solution of its dynamics: ``n(t_k + s) = n_cmd + (n_k - n_cmd)
exp(-s / T_n)`` (n_cmd clipped to [n_min, n_max]), the azimuth angle towards alpha_cmd at
the slew rate (full turns the short way). The hull's RK4 evaluates ``tau(t) = B(alpha(t))
T(t)`` (body frame, N, N, N*m) at every stage time, so the thrust builds up inside the
step; ``last_tau`` is the step's mean force by the RK4 weights (Simpson's rule).

Faults (dps_common.faults, thruster entries; 0-based indices) act from the step whose start
time lies in [time_s, until_s): ``zero`` stops the propeller at once and freezes the angle,
``stuck`` keeps speed and angle; a faulted thruster is unavailable. Sensor faults are
ignored here. Manual: docs/thrusters.md ("The plant with thrusters").
"""
from __future__ import annotations

import numpy as np
from dps_common import faults as faultlib
from dps_common.marine import wrap_angle
from dps_common.thrusters import ThrusterLayout, load_layout

from .plant import Plant

__all__ = ["ThrusterPlant"]


class ThrusterPlant(Plant):
    """B vessels whose force comes from their thrusters (see the module docstring).

    Extra attributes, all (B, m): ``rpm`` (n, rpm), ``alpha`` (rad), ``thrust`` (N),
    ``available`` (bool) at the current time; ``rpm_cmd``, ``alpha_cmd`` the commands of
    the last step (after clipping). ``layout`` is the ThrusterLayout.
    """

    def __init__(self, config=None, seeds=(0,), layout=None, faults=(), eta0=None, nu0=None):
        """Create the plant; ``layout`` a ThrusterLayout or a file (None: the default).

        ``faults``: Fault objects, mappings or ``key=value`` strings (dps_common.faults).
        """
        super().__init__(config, seeds, eta0=eta0, nu0=nu0)
        self.layout = lay = layout if isinstance(layout, ThrusterLayout) else load_layout(
            layout)
        m = lay.m
        given = tuple(faults or ())
        kept = tuple(f for f in given if isinstance(f, faultlib.Fault))
        parsed = faultlib.faults_from_list([f for f in given
                                            if not isinstance(f, faultlib.Fault)])
        self.faults = tuple(faultlib.thruster_faults(sorted(kept + parsed,
                                                            key=lambda f: f.time_s)))
        faultlib.check_targets(self.faults, thrusters=m)
        B = self.batch
        self.rpm = np.zeros((B, m))
        self.alpha = np.tile(lay.alpha0, (B, 1))
        self.rpm_cmd = np.zeros((B, m))
        self.alpha_cmd = self.alpha.copy()
        h = self.dt
        self._decay = (np.exp(-0.5 * h / lay.T_n), np.exp(-h / lay.T_n))   # s = dt/2, dt
        # fixed thrusters only: B (3, m) once (the azimuths' B follows their angles)
        self._Bt = None if lay.azimuth.any() else lay.force_matrix(lay.alpha0)
        self._zero = np.zeros(m, dtype=bool)
        self._stuck = np.zeros(m, dtype=bool)
        self._apply_faults()
        self.thrust = self._thrust(self.rpm)
        self.last_tau = np.zeros((B, 3))

    # -- state ----------------------------------------------------------------------------
    @property
    def available(self):
        """(B, m) bool: thrusters that follow their commands at the current time."""
        return np.broadcast_to(~(self._zero | self._stuck), self.rpm.shape).copy()

    def _thrust(self, n):
        return self.layout.K * n * np.abs(n)

    def _apply_faults(self):
        """Fault state for the step starting at the current time (zero: the propeller stops)."""
        t = self.k * self.dt
        zero = np.zeros(self.layout.m, dtype=bool)
        stuck = np.zeros(self.layout.m, dtype=bool)
        for f in faultlib.active(self.faults, t):
            (zero if f.mode == "zero" else stuck)[f.thruster] = True
        stuck &= ~zero
        self._zero, self._stuck = zero, stuck
        if zero.any():
            self.rpm = np.where(zero, 0.0, self.rpm)

    # -- stepping -------------------------------------------------------------------------
    def step(self, tau_cmd):
        """Refuse a generalized force: this plant takes thruster commands (step_thrusters)."""
        raise TypeError("ThrusterPlant is driven by thruster commands: call "
                        "step_thrusters(rpm_cmd, alpha_cmd)")

    def step_thrusters(self, rpm_cmd, alpha_cmd=None):
        """Integrate one dt with propeller speeds rpm_cmd (rpm) and angles alpha_cmd (rad).

        Shapes (m,) or (B, m); alpha_cmd matters for azimuths only (None: keep the current
        angles). Commands of unavailable thrusters are ignored. Returns last_tau (B, 3).
        """
        lay = self.layout
        shape = self.rpm.shape
        n_c = self._command(rpm_cmd, "rpm_cmd", shape)
        a_c = self.alpha.copy() if alpha_cmd is None else self._command(alpha_cmd,
                                                                        "alpha_cmd", shape)
        n_c = np.clip(n_c, lay.n_min, lay.n_max)
        a_c = np.where(lay.azimuth, np.clip(a_c, lay.alpha_min, lay.alpha_max), self.alpha)
        held = self._zero | self._stuck
        n0, a0 = self.rpm, self.alpha
        n_c = np.where(held, n0, n_c)                  # faulted: the speed stays (0 or stuck)
        d_half, d_full = self._decay
        n_half = n_c + (n0 - n_c) * d_half
        n_full = n_c + (n0 - n_c) * d_full
        if self._Bt is None:
            a_c = np.where(held, a0, a_c)
            # angle to go: the short way round for full-turn azimuths
            turn = np.where(lay.full_turn, wrap_angle(a_c - a0), a_c - a0)
            h = self.dt
            a_half = a0 + np.clip(turn, -lay.slew * (0.5 * h), lay.slew * (0.5 * h))
            a_full = a0 + np.clip(turn, -lay.slew * h, lay.slew * h)
            B0, Bh, B1 = (lay.force_matrix(a) for a in (a0, a_half, a_full))
            f0 = np.einsum("bjm,bm->bj", B0, self._thrust(n0))
            fh = np.einsum("bjm,bm->bj", Bh, self._thrust(n_half))
            f1 = np.einsum("bjm,bm->bj", B1, self._thrust(n_full))
        else:                                           # fixed thrusters: one B
            a_full = a0
            B, vecdot = self._Bt, np.vecdot        # row by row: batch-independent bits
            f0 = vecdot(B, self._thrust(n0)[:, None, :])
            fh = vecdot(B, self._thrust(n_half)[:, None, :])
            f1 = vecdot(B, self._thrust(n_full)[:, None, :])
        stage_force = (f0, fh, fh, f1)

        def force_at(stage, out):
            np.copyto(out, stage_force[stage])

        self._integrate(force_at)
        self.rpm_cmd, self.alpha_cmd = n_c, a_c
        self.rpm = n_full
        self.alpha = (a_full if self._Bt is not None else
                      np.where(lay.full_turn, wrap_angle(a_full), a_full))
        self.last_tau = (f0 + 4.0 * fh + f1) / 6.0
        self.last_saturated = np.zeros(self.last_tau.shape, dtype=bool)
        self._apply_faults()
        self.thrust = self._thrust(self.rpm)
        return self.last_tau

    def _command(self, value, label, shape):
        a = np.asarray(value, dtype=float)
        if a.shape == shape[1:]:
            a = np.broadcast_to(a, shape)
        if a.shape != shape:
            raise ValueError(f"{label} must have shape ({shape[1]},) or {shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{label} must be finite, got {a.tolist()}")
        return a

    def applied_force(self):
        """(B, 3): the force B(alpha) T of the thrusters at the current time (N, N, N*m)."""
        return np.einsum("bjm,bm->bj", self.layout.force_matrix(self.alpha), self.thrust)
