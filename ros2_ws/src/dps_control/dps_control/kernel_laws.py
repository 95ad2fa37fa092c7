"""The suite's five control laws as thin classes over the compiled kernels.

``FuzzyController``, ``MCFController``, ``AFCController``, ``RAFCController`` and
``PIDController`` (registered in dps_control.laws; equations in dps_control.controllers,
arithmetic in dps_control.control_kernels). Each keeps its derived gains as attributes
(Kp, Kd, E, Edot, lam, U, gamma, k_rc, leak, theta0, ...; set_gains derives them, and a
caller may replace one, per vessel too, e.g. a broken law for a negative control):
``params()`` lays them out as the kernels' parameters ``P`` (B, P_SIZE), again after any
assignment of an attribute.
Its state is plain arrays (B vessels): ``theta`` (B, 3, 25)
and ``n_blocked`` (B, 3) int of the adaptive laws, ``integral`` (mcf, body frame) or
``z`` (pid, earth frame) (B, 3), named by ``state_fields``: ``state_arrays()`` returns them
(the arrays themselves), ``export_state`` / ``import_state`` (dps_control.controllers) copy
them out and back in, so a redundant pair can take over a state. ``kernel_law`` names the law
for the compiled closed loop (dps_loop), which calls the same kernels.
"""
import numpy as np
from dps_common import schema
from dps_common.jit import kernel_array

from dps_control import control_kernels as ck
from dps_control import fuzzy
from dps_control.controllers import (ATTAINED_TOL, AdaptiveGains, ControlOutput, IntegralGains,
                                     RobustAdaptiveGains, _Controller)

__all__ = ["FuzzyController", "MCFController", "AFCController", "RAFCController",
           "PIDController", "KernelLaw"]


#: the attributes a step itself sets: assigning them keeps the cached kernel parameters
STEP_ATTRIBUTES = frozenset({"_params", "_pending", "last_xi", "_theta0_stats"})


class KernelLaw(_Controller):
    """A law computed by dps_control.control_kernels (see the module docstring)."""

    kernel_law = ck.FUZZY

    def __init__(self, vessel, dt, batch, gains):
        self._work = np.zeros(16)
        super().__init__(vessel, dt, batch, gains)

    def _derive(self, gains):
        super()._derive(gains)
        self._law_gains(gains)

    def __setattr__(self, name, value):
        """Set an attribute; any but a step's own (STEP_ATTRIBUTES) drops the cached P."""
        if name not in STEP_ATTRIBUTES:
            object.__setattr__(self, "_params", None)
        object.__setattr__(self, name, value)

    def params(self):
        """Return the kernels' parameters (B, P_SIZE) of the controller's attributes (cached).

        Laid out again after any attribute is assigned (set_gains, or a caller replacing a
        gain); a gain changed in place (``law.Kp[0] = 2``) is not seen: assign it instead.
        """
        P = self.__dict__.get("_params")
        if P is None:
            P = self._params = self._layout_params()
        return P

    def _layout_params(self):
        B = self.batch
        P = np.zeros((B, ck.P_SIZE))

        def put(off, value, size=3):
            P[:, off:off + size] = np.broadcast_to(np.asarray(value, dtype=float), (B, size))
        for off, v in ((ck.P_KP, self.Kp), (ck.P_KD, self.Kd), (ck.P_E, self.E),
                       (ck.P_EDOT, self.Edot), (ck.P_LAM, self.lam), (ck.P_U, self.U),
                       (ck.P_TMIN, self.tau_min), (ck.P_TMAX, self.tau_max),
                       (ck.P_TOL, ATTAINED_TOL * np.asarray(self.U))):
            put(off, v)
        P[:, ck.P_DT] = self.dt
        theta0 = np.broadcast_to(self.theta0, (B, 3, ck.N_RULES))
        P[:, ck.P_THETA0:ck.P_THETA0 + 3 * ck.N_RULES] = theta0.reshape(B, -1)
        self._law_params(put, P)
        return P

    def _law_gains(self, gains):
        """Derive the quantities of the law's own gains (set_gains calls it too)."""

    def _law_params(self, put, P):
        """Write the law's own entries of P (``put(offset, value)`` broadcasts per vessel)."""

    def reset(self):
        """Return to the initial state (theta(0), zero integrators)."""
        B = self.batch
        self.theta = np.broadcast_to(self._theta_start(), (B, 3, fuzzy.N_RULES)).copy()
        self.n_blocked = np.zeros((B, 3), dtype=np.int64)
        self._integ = np.zeros((B, 3))
        self._pend = np.zeros((B, ck.PEND_SIZE))
        self._out = np.zeros((B, ck.OUT_SIZE))
        self.last_xi = None

    def _theta_start(self):
        return self.theta0

    def state_arrays(self):
        """Return the law's state by name: the controller's own arrays (not copies)."""
        return {name: getattr(self, name) for name in self.state_fields}

    def _compute(self, eta, nu, eta_d, eta_d_dot):
        B = self.batch

        def rows(a):    # (B, 3) float rows as the kernels take them (update() made a float)
            if a.shape != (B, 3):
                a = np.broadcast_to(a, (B, 3))
            return a if a.flags.c_contiguous and a.flags.writeable else kernel_array(a)
        out = self._out
        ck.command_batch(self.kernel_law, self.params(), self.theta, self.n_blocked, self._integ,
                         rows(eta), rows(nu), rows(eta_d), rows(eta_d_dot), self.feedback,
                         self._pend, self._work, out)
        if self.feedback and self.kernel_law != ck.FUZZY:
            self._pending = self._finish
        if self.kernel_law in (ck.FUZZY, ck.AFC):
            self.last_xi = self._pend[:, ck.Q_XI:].reshape(B, 3, fuzzy.N_RULES).copy()
        status = {"s": out[:, 9:12].copy(), "delta_rc": out[:, 12:15].copy(),
                  "theta_min": out[:, 15:18].copy(), "theta_max": out[:, 18:21].copy(),
                  "theta_norm": out[:, 21:24].copy(), "projection_active": out[:, 24:27] > 0}
        return ControlOutput(out[:, 0:3].copy(), out[:, 3:6].copy(), out[:, 6:9] > 0, status)

    def _finish(self, att):
        """Finish the deferred state update with the force really applied (applied())."""
        ck.adapt_batch(self.kernel_law, self.params(), self.theta, self.n_blocked, self._integ,
                       self._pend, kernel_array(att), self._out)


class FuzzyController(KernelLaw):
    """Fixed-consequent fuzzy PD (ref. [39]): tau = theta(0)^T xi."""

    name = "fuzzy"


class AFCController(KernelLaw):
    """Wang's direct adaptive fuzzy controller with projection, anti-windup and leakage."""

    name = "afc"
    robust = False
    gains_class = AdaptiveGains
    kernel_law = ck.AFC
    state_fields = ("theta", "n_blocked")

    def _law_gains(self, gains):
        self.delta_max = np.array(gains.delta_max)
        self.delta_min = np.array(gains.delta_min)
        #: adaptation rate gamma_i (N/m for surge/sway, N*m/rad for yaw)
        self.gamma = gains.gamma_factor * self.Kp * self.wn / self.lam
        t_leak = gains.t_leak_s
        if 0.0 < t_leak < self.dt:
            raise schema.SettingError(self.name, "t_leak_s", t_leak,
                                      f"must be 0 (off) or >= dt = {self.dt:g}")
        self.t_leak = t_leak
        self.leak = 0.0 if t_leak <= 0 else self.dt / t_leak
        if self.robust:
            g2 = np.array(gains.hinf_gamma) ** 2
            self.k_rc = gains.kappa * (g2 + 1.0) / (2.0 * g2) * self.U / self.Edot
        else:
            self.k_rc = np.zeros(3)

    def _law_params(self, put, P):
        for off, v in ((ck.P_GAMMA, self.gamma), (ck.P_KRC, self.k_rc),
                       (ck.P_DMIN, self.delta_min), (ck.P_DMAX, self.delta_max)):
            put(off, v)
        P[:, ck.P_LEAK] = self.leak

    def _theta_start(self):
        return np.clip(self.theta0, self.delta_min[:, None], self.delta_max[:, None])


class RAFCController(AFCController):
    """AFC plus the H-infinity robust compensator delta_RC = k_RC s (the proposed RAFC)."""

    name = "rafc"
    robust = True
    gains_class = RobustAdaptiveGains


class _IntegratingLaw(KernelLaw):
    """The laws with an integrator (mcf, pid): Ki = ki_factor Kp wn."""

    gains_class = IntegralGains

    def _law_gains(self, gains):
        self.Ki = gains.ki_factor * self.Kp * self.wn

    def _law_params(self, put, P):
        put(ck.P_KI, self.Ki)


class MCFController(_IntegratingLaw):
    """Multi-cascade fuzzy controller (project's reading of ref. [34]).

    Per DOF three SISO fuzzy stages, each with 5 triangular MFs and singleton consequents on
    the same grid as the 2-D rule base (5 + 5 + 5 = 15 MFs per DOF):

    1. position stage: ``v_cmd = -Edot F1(e / E)``;
    2. velocity stage: ``tau_v = -U F2((e_dot - v_cmd) / Edot)``;
    3. integral stage: ``I <- clip(I - Ts Ki E F3(e / E), -U, U)`` with conditional
       integration (frozen while the command is saturated in the direction it would push);
    ``tau_cmd = tau_v + I``. With the default (linear-grid) consequents stages 1-2 reduce to
    the PD ``-(Kp e + Kd e_dot)`` near the origin, stage 3 to ``-Ki int e``.
    """

    name = "mcf"
    kernel_law = ck.MCF
    state_fields = ("integral",)

    def __init__(self, vessel, dt, batch, gains):
        super().__init__(vessel, dt, batch, gains)
        self.c_pos = fuzzy.CENTRES.copy()
        self.c_vel = fuzzy.CENTRES.copy()
        self.c_int = fuzzy.CENTRES.copy()

    def _law_params(self, put, P):
        super()._law_params(put, P)
        for off, c in ((ck.P_CPOS, self.c_pos), (ck.P_CVEL, self.c_vel),
                       (ck.P_CINT, self.c_int)):
            put(off, c, 5)

    @property
    def integral(self):
        """(B, 3): the fuzzy integral stage's state, body frame (N, N, N*m)."""
        return self._integ


class PIDController(_IntegratingLaw):
    """Fossen's nonlinear MIMO PID with conditional-integration anti-windup.

    ``tau = -Kp J^T e_t - Ki J^T z - Kd (nu - J^T eta_d_dot)``, ``z = int e_t dt``, where
    ``e_t = eta - eta_d`` (earth frame, heading wrapped) and Kp, Ki, Kd are diagonal body-frame
    gains. The integral is kept in the earth frame (so it does not rotate with the vessel);
    an increment is dropped DOF-wise (in body axes) when the command is saturated in the
    direction the increment would push.
    """

    name = "pid"
    uses_fuzzy = False
    kernel_law = ck.PID
    state_fields = ("z",)

    @property
    def z(self):
        """(B, 3): the integral of the earth-frame error (m s, m s, rad s)."""
        return self._integ
