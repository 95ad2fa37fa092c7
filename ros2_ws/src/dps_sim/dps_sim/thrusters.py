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

import math

import numpy as np
from dps_common import faults as faultlib
from dps_common.thrusters import ThrusterLayout, load_layout

from dps_common.thruster_kernels import layout_table, thrust_of

from . import plant_kernels as pk
from .plant import Plant

__all__ = ["ThrusterPlant", "fault_table"]


def fault_table(faults):
    """Return the kernels' fault table (n, 4): time_s, until_s (inf: open), thruster, mode."""
    rows = [(f.time_s, math.inf if f.until_s is None else f.until_s, f.thruster,
             0.0 if f.mode == "zero" else 1.0) for f in faults]
    return np.array(rows, dtype=float).reshape(len(rows), 4)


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
        self.table = layout_table(lay, self.dt)
        self.fault_rows = fault_table(self.faults)
        self.rpm = np.zeros((B, m))
        self.alpha = np.tile(lay.alpha0, (B, 1))
        self.rpm_cmd = np.zeros((B, m))
        self.alpha_cmd = self.alpha.copy()
        self._zero = np.zeros(m, dtype=bool)
        self._stuck = np.zeros(m, dtype=bool)
        self._f = np.zeros((3, 3))
        self._apply_faults()
        self.thrust = self._thrust(self.rpm)
        self.last_tau = np.zeros((B, 3))

    # -- state ----------------------------------------------------------------------------
    @property
    def available(self):
        """(B, m) bool: thrusters that follow their commands at the current time."""
        return np.broadcast_to(~(self._zero | self._stuck), self.rpm.shape).copy()

    def _thrust(self, n):
        out = np.empty_like(n)
        for b in range(n.shape[0]):
            thrust_of(n[b], self.table, out[b])
        return out

    def _apply_faults(self):
        """Fault state for the step starting at the current time (zero: the propeller stops)."""
        pk.fault_state(self.k * self.dt, self.fault_rows, self._zero, self._stuck)
        if self._zero.any():
            self.rpm = np.where(self._zero, 0.0, self.rpm)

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
        shape = self.rpm.shape
        n_c = np.array(self._command(rpm_cmd, "rpm_cmd", shape))
        a_c = self.alpha.copy() if alpha_cmd is None else np.array(
            self._command(alpha_cmd, "alpha_cmd", shape))
        held = self._zero | self._stuck
        rpm, alpha = self.rpm.copy(), self.alpha.copy()
        f, tau4 = self._f, self._tau4
        for b in range(self.batch):
            pk.thruster_step(rpm[b], alpha[b], n_c[b], a_c[b], held, self.table, self.dt, f)
            tau4[b, 0], tau4[b, 1], tau4[b, 2], tau4[b, 3] = f[0], f[1], f[1], f[2]
        self._integrate(tau4)
        self.rpm_cmd, self.alpha_cmd = n_c, a_c
        self.rpm, self.alpha = rpm, alpha
        self.last_tau = (tau4[:, 0] + 4.0 * tau4[:, 1] + tau4[:, 3]) / 6.0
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
