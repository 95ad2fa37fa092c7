"""Dynamic-positioning controllers: fuzzy, MCF, AFC, RAFC and PID (spec section 4).

Pure core: numpy only (no rclpy, no dps_sim). One controller object drives a batch of B
vessels; every ``update(eta, nu, eta_d, eta_d_dot)`` takes the state (eta NED m, m, rad; nu
body m/s, m/s, rad/s) and reference of step k and returns the force of step k (body frame,
N and N*m), saturated per DOF. Per DOF, with m, d the diagonals of the nominal M, D:
``e = J(psi)^T (eta - eta_d)`` (heading wrapped), ``e_dot = nu - J(psi)^T eta_d_dot``,
``Kp = m wn^2``, ``Kd = 2 zeta wn m - d``, ``U = tau_max``, ``s = e_dot + lambda e`` with
``lambda = Kp / Kd``; around the origin the initial fuzzy system is the PD law -Kd s.

Common definitions (spec section 4), per DOF i = surge, sway, yaw with m_i, d_i the diagonals
of the nominal M, D::

    e      = J(psi)^T (eta - eta_d)          heading error wrapped to (-pi, pi]
    e_dot  = nu - J(psi)^T eta_d_dot          measured velocity, no differentiation
    Kp     = m wn^2,  Kd = 2 zeta wn m - d
    U      = tau_max, E = U / Kp, Edot = U / Kd, lambda = Edot / E = Kp / Kd
    e_n    = e / E,   edot_n = e_dot / Edot   (clipped to [-1, 1] by the MFs)
    s      = e_dot + lambda e                 filtered tracking error

Around the origin the initial fuzzy system is exactly the PD law
``theta(0)^T xi = -U (e_n + edot_n) = -(Kp e + Kd e_dot) = -Kd s``; outside it saturates at U.

Controllers (dps_control.kernel_laws, compiled arithmetic in dps_control.control_kernels;
see docs/departures.md for where this departs from the paper):

- ``fuzzy``: fixed consequents theta(0) = -U o (saturating fuzzy PD, ref. [39]).
- ``mcf``: multi-cascade fuzzy (the project's reading of ref. [34]): three 5-MF SISO stages
  per DOF, position -> velocity command, velocity error -> force, and a fuzzy integral stage
  with conditional integration.
- ``afc``: Wang's direct adaptive fuzzy control, ``theta <- Proj(theta - Ts gamma s xi)``
  with anti-windup and optional leakage toward theta(0);
- ``rafc``: AFC plus the H-infinity robust term ``delta_RC = k_RC s``;
- ``pid``: Fossen's nonlinear MIMO PID.

``make_controller(name, ...)`` builds a registered law (dps_control.laws) or a
``module:Class``; each class has its gains dataclass ``gains_class``. The definitions in
full: docs/architecture.md; where they depart from the paper: docs/departures.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict

import numpy as np
from dps_common import schema
from dps_common.marine import DEFAULT_DT, DOFS, VesselConfig, saturate, to_body, wrap_angle
from dps_common.schema import setting

from dps_control import fuzzy
from dps_control.laws import LAWS
from dps_control.plugins import gains_class, law_class

__all__ = [
    "CONTROLLERS", "DOFS", "PAPER_DELTA_MAX", "ATTAINED_TOL", "ControlOutput", "PDGains",
    "IntegralGains", "AdaptiveGains", "RobustAdaptiveGains", "gains_for", "make_controller",
    "saturate",
    "body_errors", "STATE_VERSION",
]

#: the registered laws (dps_control.laws), in table order
CONTROLLERS = tuple(LAWS)
#: Paper's projection bounds on the fuzzy consequents (N, N, N*m), section 4.3.
PAPER_DELTA_MAX = (9.3435e6, 8.4121e6, 1.5025e7)
#: Version of the state export_state() gives; import_state() refuses any other.
STATE_VERSION = 1


# --------------------------------------------------------------------------- helpers
def body_errors(eta, nu, eta_d, eta_d_dot, cs=None):
    """Compute the common errors: earth error (heading wrapped), body e and e_dot, all (B, 3).

    ``eta``, ``nu`` are (B, 3); ``eta_d``, ``eta_d_dot`` (B, 3) or (3,).
    """
    de = eta - eta_d
    de[:, 2] = wrap_angle(de[:, 2])
    psi = eta[:, 2]
    cs = (np.cos(psi), np.sin(psi)) if cs is None else cs
    e = to_body(psi, de, cs)
    e_dot = nu - to_body(psi, eta_d_dot, cs)
    return de, e, e_dot


# --------------------------------------------------------------------------- output
@dataclass
class ControlOutput:
    """Result of one controller update (all arrays (B, 3), body frame)."""

    tau: np.ndarray          # saturated force applied to the vessel (N, N, N*m)
    tau_cmd: np.ndarray      # unsaturated command
    saturated: np.ndarray    # bool, True where |tau_cmd| hit a limit
    # s, delta_rc, theta_min, theta_max, theta_norm, projection_active
    status: Dict[str, np.ndarray]


# --------------------------------------------------------------------------- parameters
#: With the force really applied (use_applied_force), a DOF counts as limited where the
#: command exceeds it by more than this fraction of U = tau_max (the allocation leaves about
#: 1e-4 of its capacity unattained on an attainable demand, dps_control.allocation).
ATTAINED_TOL = 1e-3

#: Defaults of the adaptive controllers (measured, see docs/departures.md).
GAMMA_FACTOR = 0.3
T_LEAK_S = 600.0


@dataclass
class PDGains:
    """Design of the PD core every controller shares (spec section 4).

    Kp = m wn^2, Kd = 2 zeta wn m - d per DOF. Live: a change applies from the next step.
    """

    wn: tuple = setting((0.2, 0.2, 0.1), "design natural frequency; Kp = m wn^2", "rad/s",
                        min=1e-4, max=10.0, live=True, elements=DOFS)
    zeta: tuple = setting((0.9, 0.9, 1.0), "design damping ratio; Kd = 2 zeta wn m - d",
                          min=1e-3, max=20.0, live=True, elements=DOFS)


@dataclass
class IntegralGains(PDGains):
    """PD core plus an integral gain (pid; the fuzzy integral stage of mcf)."""

    ki_factor: float = setting(0.1, "integral gain Ki = ki_factor Kp wn (Fossen: wn/10)",
                               min=0.0, max=100.0, live=True)


@dataclass
class AdaptiveGains(PDGains):
    """Wang's direct adaptive law (afc): rate, leakage and the projection box."""

    gamma_factor: float = setting(GAMMA_FACTOR, "adaptation rate gamma_i = gamma_factor "
                                  "Kp_i wn_i / lambda_i (N/m, resp. N*m/rad)", min=0.0,
                                  max=100.0, live=True)
    t_leak_s: float = setting(T_LEAK_S, "leakage time constant pulling theta toward "
                              "theta(0); 0 disables leakage (else >= dt)", "s", min=0.0,
                              max=1e9, live=True)
    delta_max: tuple = setting(PAPER_DELTA_MAX, "projection upper bound on the consequents",
                               "N, N, N*m", min=-1e12, max=1e12, live=True, elements=DOFS)
    delta_min: tuple = setting(tuple(-v for v in PAPER_DELTA_MAX), "projection lower bound "
                               "on the consequents", "N, N, N*m", min=-1e12, max=1e12,
                               live=True, elements=DOFS)

    def check(self):
        """delta_min < delta_max per DOF."""
        for i, dof in enumerate(DOFS):
            if not self.delta_min[i] < self.delta_max[i]:
                raise schema.SettingError(type(self).__name__, "delta_min", self.delta_min,
                                          f"{dof} must be < delta_max {dof} = "
                                          f"{self.delta_max[i]:g}")


@dataclass
class RobustAdaptiveGains(AdaptiveGains):
    """The adaptive law plus the H-infinity robust term delta_RC = k_RC s (rafc)."""

    kappa: float = setting(0.3, "robust gain scale: k_RC = kappa (g^2+1)/(2 g^2) U/Edot",
                           min=0.0, max=100.0, live=True)
    hinf_gamma: tuple = setting((1.0, 1.0, 1.0), "H-infinity attenuation level g",
                                min=1e-3, max=1e3, live=True, elements=DOFS)


def gains_for(name, gains=None, **overrides):
    """Return the validated gains of controller ``name`` (a registered law or module:Class).

    ``gains`` (an instance) or the defaults, with ``overrides`` (field names, e.g. kappa=0.5,
    wn=(0.2, 0.2, 0.1)). SettingError (one line, a ValueError) names a bad value or an unknown
    gain.
    """
    return _validated_gains(gains_class(name), name, gains, overrides)


def _validated_gains(cls, owner, gains, overrides):
    """Validate ``gains`` (an instance of ``cls``, or None: its defaults) with ``overrides``."""
    if gains is None:
        return schema.from_mapping(cls, overrides, owner=owner)
    if type(gains) is not cls:
        raise ValueError(f"{owner}: gains must be a {cls.__name__}, got {type(gains).__name__}")
    return schema.updated(gains, overrides) if overrides else schema.validate(gains, owner)


def _vessel(name, M, D, tau_max, tau_min):
    """Return the nominal M, D and limits as a validated VesselConfig.

    A scalar tau_max applies to every DOF; tau_min defaults to -tau_max. One-line ValueError
    naming the value.
    """
    try:
        tmax = np.asarray(tau_max, dtype=float).reshape(-1)
        tmin = -tmax if tau_min is None else np.asarray(tau_min, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: tau_max/tau_min are not numeric") from None
    tmax = np.repeat(tmax, 3) if tmax.size == 1 else tmax
    tmin = np.repeat(tmin, 3) if tmin.size == 1 else tmin
    vessel = schema.from_mapping(VesselConfig, {"M": M, "D": D, "tau_max": tmax.tolist(),
                                                "tau_min": tmin.tolist()},
                                 owner=f"{name} vessel")
    for i, dof in enumerate(DOFS):
        if not vessel.tau_max[i] > 0.0:
            raise schema.SettingError(f"{name} vessel", "tau_max", vessel.tau_max,
                                      f"{dof} must be > 0 (U = tau_max normalises)")
    return vessel


# --------------------------------------------------------------------------- base
class _Controller:
    """Shared machinery: gains, normalisation, input handling, saturation.

    ``gains`` (the controller's settings dataclass) can be replaced while running with
    ``set_gains``: the derived quantities (Kp, Kd, E, Edot, lambda and the law's own) are
    recomputed; the adaptive state (theta, integrators) is kept.
    """

    name = "base"
    uses_fuzzy = True
    gains_class = PDGains

    def __init__(self, vessel, dt, batch, gains):
        self.vessel = vessel
        self.M = np.array(vessel.M)
        self.D = np.array(vessel.D)
        self.m = np.diag(self.M).copy()
        self.d = np.diag(self.D).copy()
        if np.any(self.m <= 0):
            raise ValueError(f"{self.name}: M diagonal must be > 0, got {self.m.tolist()}")
        self.tau_max = np.array(vessel.tau_max)
        self.tau_min = np.array(vessel.tau_min)
        if not (isinstance(dt, (int, float, np.integer, np.floating)) and not isinstance(dt, bool)
                and math.isfinite(dt) and dt > 0):
            raise ValueError(f"{self.name}: dt = {dt!r} must be a finite number > 0")
        if isinstance(batch, (bool, np.bool_)) or int(batch) != batch or batch < 1:
            raise ValueError(f"{self.name}: batch = {batch!r} must be an integer >= 1")
        self.dt = float(dt)
        self.batch = int(batch)
        self.U = self.tau_max.copy()
        self.o = fuzzy.consequent_table()
        self.theta0 = -self.U[:, None] * self.o[None, :]          # (3, 25)
        self.gains = gains
        self._derive(gains)
        self.last_xi = None
        self.feedback = False
        self._pending = None
        self.reset()

    # -- the force really applied (thrust allocation in the loop)
    def use_applied_force(self, on=True):
        """Let the anti-windup see the force really applied instead of the box limits.

        With it on, ``update`` computes the command of step k with the state as it is and
        defers the state update of the law (adaptation, integrators) to
        ``applied(tau_applied)``, called with the force the actuators really produce for that
        command (the thrust allocation's result). A DOF whose command exceeds it by more than
        ATTAINED_TOL * U in one direction counts as saturated in that direction, wherever
        the command lies against the box. Off (the default): the box rule of eq. 4, exactly
        as before. The controller's status of step k then shows theta before the update of
        step k, and projection_active false.
        """
        self.feedback = bool(on)
        self._pending = None

    def applied(self, tau_applied):
        """Finish the deferred step with the force really applied ((3,) or (B, 3), N, N*m).

        A no-op when nothing is deferred (feedback off, a fixed law, or no update since).
        """
        pending, self._pending = self._pending, None
        if pending is None:
            return
        att = self._batch(tau_applied, "tau_applied")
        if not np.isfinite(att).all():
            raise ValueError(f"{self.name}: tau_applied is not finite: {att.tolist()}")
        pending(att)

    def _limited(self, tau_cmd, att):
        """(up, down) bool (B, 3): DOFs whose command the applied force fell short of."""
        tol = ATTAINED_TOL * self.U
        return tau_cmd > att + tol, tau_cmd < att - tol

    def _derive(self, gains):
        """Quantities that follow from the gains (called at start and by set_gains)."""
        wn = np.array(gains.wn)
        zeta = np.array(gains.zeta)
        Kp = self.m * wn ** 2
        Kd = 2.0 * zeta * wn * self.m - self.d
        for i, dof in enumerate(DOFS):
            if Kd[i] <= 0:
                raise schema.SettingError(self.name, "zeta", gains.zeta,
                                          f"Kd {dof} = 2 zeta wn m - d = {Kd[i]:g} <= 0; "
                                          f"raise zeta or wn of {dof}")
        self.wn, self.zeta, self.Kp, self.Kd = wn, zeta, Kp, Kd
        self.E = self.U / self.Kp
        self.Edot = self.U / self.Kd
        self.lam = self.Edot / self.E

    def set_gains(self, gains):
        """Use ``gains`` from the next update on (same class as now, validated).

        The adaptive state is kept. A gain the law refuses (e.g. Kd <= 0) raises SettingError
        and leaves the controller as it was.
        """
        gains = _validated_gains(self.gains_class, self.name, gains, {})
        old = self.gains
        try:
            self._derive(gains)
        except ValueError:
            self._derive(old)
            raise
        self.gains = gains

    # -- to be specialised
    #: names of the arrays that make the law's state (export_state / import_state)
    state_fields = ()

    def reset(self):
        """Return to the initial state (theta(0), zero integrators)."""

    def export_state(self):
        """Return the law's state: {"version", "law", field: array copy} (plain numpy).

        The fields (``state_fields``) are everything the next updates depend on: adaptive
        parameters, integrators. With use_applied_force on and an update pending, the state
        before that update (the pending step is not part of it).
        """
        out = {"version": STATE_VERSION, "law": self.name}
        out.update({f: np.array(getattr(self, f), copy=True) for f in self.state_fields})
        return out

    def import_state(self, state):
        """Take over ``state`` (export_state of a controller of the same law, batch, version).

        A pending update is dropped. Anything else (another version or law, a missing,
        extra, misshapen or non-finite array) raises a one-line ValueError and changes
        nothing.
        """
        if state.get("version") != STATE_VERSION:
            raise ValueError(f"{self.name}: state version {state.get('version')!r}, this "
                             f"controller reads version {STATE_VERSION}")
        if state.get("law") != self.name:
            raise ValueError(f"{self.name}: the state is of law {state.get('law')!r}")
        names = set(state) - {"version", "law"}
        if names != set(self.state_fields):
            raise ValueError(f"{self.name}: state arrays {sorted(names)}, expected "
                             f"{sorted(self.state_fields)}")
        new = {}
        for f in self.state_fields:
            old = getattr(self, f)
            value = np.asarray(state[f])
            if value.shape != old.shape or not np.isfinite(value).all():
                raise ValueError(f"{self.name}: state {f!r} has shape {value.shape} (expected "
                                 f"{old.shape}) or holds NaN/Inf")
            cast = value.astype(old.dtype)
            if not np.array_equal(cast, value):
                raise ValueError(f"{self.name}: state {f!r} is not of type {old.dtype}")
            new[f] = cast
        for f, value in new.items():
            getattr(self, f)[...] = value       # in place: a field may be a kernel's array
        self._pending = None

    def _compute(self, eta, nu, eta_d, eta_d_dot):  # pragma: no cover - abstract
        raise NotImplementedError

    # -- public
    def _batch(self, x, label, allow_flat=False):
        a = np.asarray(x, dtype=float)
        if a.shape == (3,):
            if allow_flat:
                return a
            return a.reshape(1, 3) if self.batch == 1 else np.tile(a, (self.batch, 1))
        if a.shape == (self.batch, 3):
            return a
        raise ValueError(f"{self.name}: {label} must have shape (3,) or ({self.batch}, 3), "
                         f"got {a.shape}")

    def update(self, eta, nu, eta_d, eta_d_dot):
        """Force of this step from state (eta, nu) and reference (eta_d, eta_d_dot).

        Inputs (3,) or (B, 3): eta (m, m, rad) and eta_d, eta_d_dot earth frame, nu body.
        Returns a ControlOutput with (B, 3) arrays.
        """
        if self._pending is not None:
            raise ValueError(f"{self.name}: applied() was not called with the force of the "
                             f"previous step (use_applied_force is on)")
        eta = self._batch(eta, "eta")
        nu = self._batch(nu, "nu")
        eta_d = self._batch(eta_d, "eta_d", True)
        eta_d_dot = self._batch(eta_d_dot, "eta_d_dot", True)
        # a NaN must never reach the adaptive state: reject the step, change nothing
        if not (np.isfinite(eta).all() and np.isfinite(nu).all() and np.isfinite(eta_d).all()
                and np.isfinite(eta_d_dot).all()):
            for label, a in (("eta", eta), ("nu", nu), ("eta_d", eta_d),
                             ("eta_d_dot", eta_d_dot)):
                if not np.isfinite(a).all():
                    raise ValueError(f"{self.name}: {label} is not finite: "
                                     f"{np.asarray(a).tolist()}")
        return self._compute(eta, nu, eta_d, eta_d_dot)

    def _normalised(self, eta, nu, eta_d, eta_d_dot):
        de, e, e_dot = body_errors(eta, nu, eta_d, eta_d_dot)
        return de, e, e_dot, e / self.E, e_dot / self.Edot

    def _status(self, s=None, delta_rc=None, theta=None, proj=None):
        B = self.batch
        if theta is None:
            if getattr(self, "_theta0_stats", None) is None:
                th = self.theta0
                self._theta0_stats = (th.min(axis=-1), th.max(axis=-1),
                                      np.sqrt((th * th).sum(axis=-1)))
            tmin, tmax, tnorm = (np.broadcast_to(v, (B, 3)).copy() for v in self._theta0_stats)
        else:
            tmin = theta.min(axis=-1)
            tmax = theta.max(axis=-1)
            tnorm = np.sqrt(np.einsum("bir,bir->bi", theta, theta))
        return {
            "s": np.zeros((B, 3)) if s is None else s,
            "delta_rc": np.zeros((B, 3)) if delta_rc is None else delta_rc,
            "theta_min": tmin,
            "theta_max": tmax,
            "theta_norm": tnorm,
            "projection_active": np.zeros((B, 3), bool) if proj is None else proj,
        }

    def __repr__(self):
        return f"<{type(self).__name__} {self.name!r} batch={self.batch} dt={self.dt}>"


def make_controller(name, M, D, tau_max, tau_min=None, dt=DEFAULT_DT, batch=1, gains=None,
                    **overrides):
    """Build controller ``name`` for nominal M, D and limits (N, N, N*m).

    ``name``: a registered law (dps_control.laws) or ``module:Class``; ``gains``: an
    instance of its ``gains_class`` (default: its defaults); ``overrides`` change
    single gains by field name (e.g. ``kappa=0.5``, ``wn=(0.2, 0.2, 0.1)``). Raises
    ValueError (one line naming the bad value) for an unknown controller or gain, a
    non-finite or out-of-range value, and bounds with min >= max.
    """
    gains = gains_for(name, gains, **overrides)
    vessel = _vessel(name, M, D, tau_max, tau_min)
    return law_class(name)(vessel, dt, batch, gains)
