"""3-DOF vessel plant with environment, RK4 integration (spec section 2), numpy only.

    eta_dot = J(psi) nu
    M nu_dot = tau + tau_wave + tau_wind - D (nu - nu_c)

eta = (x, y, psi) NED (m, m, rad; psi is integrated continuously, not wrapped),
nu = (u, v, r) body (m/s, m/s, rad/s), tau body (N, N, N*m). Batch shape (B, 3).

One ``step`` integrates the saturated tau_k (zero-order hold) over [t_k, t_k + dt) with
classic RK4; the environment (waves, wind, current) is evaluated at every RK4 stage time
and stage state, so the scheme is 4th order in dt for the full model. The wave phase terms
sin th, cos th of a stage are rotated from those of the step start (which are rotated from
the previous step start) by exact angle addition (Environment.bind, relative); every
ANCHOR_EVERY steps they are recomputed from scratch, bounding the rounding drift (~1e-14).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from dps_common import schema
from dps_common.marine import Timing, VesselConfig, check_spd, saturate
from dps_common.schema import group, setting

from .environment import Environment, EnvironmentConfig, normalize_seeds

__all__ = ["PlantConfig", "Plant", "UNCERTAINTY_STREAM", "uncertain_matrices"]

UNCERTAINTY_STREAM = 2
#: Wave phasors are recomputed from scratch every this many steps (rotated in between).
ANCHOR_EVERY = 100
#: Entry groups scaled by one factor each: diagonal, then upper triangle (mirrored).
_GROUPS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


@dataclass
class PlantConfig(Timing, VesselConfig):
    """Plant settings (SI units).

    The shared step ``dt`` and nominal vessel (M, D, thrust limits; dps_common.marine), the
    initial state of a single vessel, the model uncertainty ``uncertainty`` u (M, D entries
    scaled within [1-u, 1+u]) and the environment.
    """

    initial_eta: tuple = setting((0.0, 0.0, 0.0), "initial pose (x, y, psi), earth NED",
                                 "m, m, deg", min=-1.0e7, max=1.0e7,
                                 elements=("x", "y", "psi"))
    initial_nu: tuple = setting((0.0, 0.0, 0.0), "initial velocity (u, v, r), body",
                                "m/s, m/s, deg/s", min=-1.0e3, max=1.0e3,
                                elements=("u", "v", "r"))
    uncertainty: float = setting(0.0, "the plant's M, D differ from nominal by up to this "
                                 "fraction, seeded (case 2: 0.2)", min=0.0, max=0.9)
    environment: EnvironmentConfig = group(EnvironmentConfig, "waves, wind and current")

    def validate(self):
        """Raise SettingError on a bad setting; return self.

        The SettingError is a ValueError whose one line names the field and value.
        """
        return schema.validate(self)

    @property
    def eta0(self):
        """Initial pose (3,): x m, y m, psi rad."""
        x, y, psi_deg = self.initial_eta
        return np.array([x, y, math.radians(psi_deg)])

    @property
    def nu0(self):
        """Initial velocity (3,): u m/s, v m/s, r rad/s."""
        u, v, r_deg = self.initial_nu
        return np.array([u, v, math.radians(r_deg)])


def uncertain_matrices(M, D, u, seed):
    """Seeded (M_true, D_true) for one vessel.

    Scheme: 12 factors f = default_rng([seed, 2]).uniform(1 - u, 1 + u, 12); f[0:6] scale the
    M entry groups (11, 22, 33, 12=21, 13=31, 23=32) and f[6:12] the same groups of D.
    Mirrored entries share a factor, so symmetric inputs stay symmetric; a diagonal M stays
    diagonal with positive entries, hence SPD (checked, ValueError otherwise). u = 0 returns
    exact copies without drawing.
    """
    M = np.array(M, dtype=float)
    D = np.array(D, dtype=float)
    if u == 0.0:
        return M, D
    f = np.random.default_rng([seed, UNCERTAINTY_STREAM]).uniform(1.0 - u, 1.0 + u, 12)
    for n, (i, j) in enumerate(_GROUPS):
        M[i, j] *= f[n]
        D[i, j] *= f[6 + n]
        if i != j:
            M[j, i] *= f[n]
            D[j, i] *= f[6 + n]
    check_spd(M, f"M with uncertainty {u} for seed {seed}")
    return M, D


class Plant:
    """B vessels (one per seed) with their own waves and parameter perturbation.

    Attributes: eta, nu (B, 3) (fresh arrays after every step, never mutated later),
    t (s), k (step), M_true, D_true (B, 3, 3), environment, last_tau, last_saturated,
    last_loads = {"wave", "wind", "current_velocity", "current"} (B, 3) at the start of the
    last step; "current" is the current's load on the hull at rest, D_true nu_c (N, N, N*m),
    so that M nu_dot + D_true nu = tau + wave + wind + current (the disturbance d).
    """

    def __init__(self, config: PlantConfig | None = None, seeds=(0,), eta0=None, nu0=None):
        """Create the plant; ``eta0`` and ``nu0`` override the config's initial state.

        ``eta0`` (m, m, rad) and ``nu0`` (m/s, m/s, rad/s), (3,) or (B, 3), override the
        config's single-vessel initial state (for batches starting apart).
        """
        cfg = PlantConfig() if config is None else config
        cfg.validate()
        self.config = cfg
        self.seeds = normalize_seeds(seeds)
        B = self.batch = len(self.seeds)
        self.dt = float(cfg.dt)
        self._tau_min = np.array(cfg.tau_min, dtype=float)
        self._tau_max = np.array(cfg.tau_max, dtype=float)
        self._lo = np.tile(self._tau_min, (B, 1))
        self._hi = np.tile(self._tau_max, (B, 1))
        self._tau_shape = (B, 3)

        u = float(cfg.uncertainty)
        pairs = [uncertain_matrices(cfg.M, cfg.D, u, s) for s in self.seeds]
        self.M_true = np.stack([p[0] for p in pairs])
        self.D_true = np.stack([p[1] for p in pairs])
        # [psi_dot, nu_dot] = A . [tau, wave, wind, nu - nu_c]: row 0 picks r (nu_c has no yaw
        # component), rows 1-3 are [M^-1, M^-1, M^-1, -M^-1 D]               (B, 4, 12)
        A = np.zeros((B, 4, 12))
        A[:, 0, 11] = 1.0
        for i in range(B):
            Minv = np.linalg.inv(self.M_true[i])
            A[i, 1:, 0:3] = A[i, 1:, 3:6] = A[i, 1:, 6:9] = Minv
            A[i, 1:, 9:12] = -Minv @ self.D_true[i]
        self._A = A

        self.environment = Environment(cfg.environment, self.seeds)

        x = np.zeros((B, 6))
        for name, value, cols in (("eta0", eta0, slice(0, 3)), ("nu0", nu0, slice(3, 6))):
            v = np.asarray(getattr(cfg, name) if value is None else value, dtype=float)
            if v.shape != (3,) and v.shape != (B, 3) or not np.all(np.isfinite(v)):
                raise ValueError(f"Plant {name} must be finite with shape (3,) or ({B}, 3) "
                                 f"for {B} seeds, got {np.asarray(v).tolist()}")
            x[:, cols] = v
        self._x = x
        self.k = 0
        self.t = 0.0
        self.last_tau = np.zeros((B, 3))
        self.last_saturated = np.zeros((B, 3), dtype=bool)
        self.last_loads = {"wave": np.zeros((B, 3)), "wind": np.zeros((B, 3)),
                           "current_velocity": np.zeros((B, 3)), "current": np.zeros((B, 3))}
        self._alloc()

    def _alloc(self):
        """Stage buffers and one derivative closure per RK4 stage (no per-step allocation)."""
        B = self.batch
        env = self.environment
        self._X = [np.zeros((B, 6)) for _ in range(4)]      # stage states [eta, nu]
        self._K = [np.zeros((B, 6)) for _ in range(4)]      # stage derivatives
        self._S = np.zeros((B, 6))
        F = env.force                                       # [tau, wave, wind, nu - nu_c]
        self._tau, self._F_loads = F[:, 0:3], F[:, 3:9]
        Fb, REL = F[:, None, :], F[:, 9:12]
        A, NUC = self._A, env.nu_c
        EPSI = env.heading[:, 0:2].view(complex)            # cos psi + i sin psi, (B, 1)
        multiply, subtract, vecdot = np.multiply, np.subtract, np.vecdot

        def make(X, K):
            ev = env.bind(X)
            UV, NU = X[:, 3:5].view(complex), X[:, 3:6]     # u + i v, nu
            K01, K25 = K[:, 0:2].view(complex), K[:, 2:6]

            def stage(env_eval):
                def deriv(t):
                    env_eval(t)                     # waves, wind, current at (t, X)
                    multiply(EPSI, UV, K01)         # x_dot + i y_dot = e^{i psi} (u + i v)
                    subtract(NU, NUC, REL)          # M nu_dot = tau + loads - D (nu - nu_c)
                    vecdot(A, Fb, out=K25)
                return deriv
            return stage(ev.direct), stage(ev.relative), ev.anchor

        self._deriv = [make(X, K) for X, K in zip(self._X, self._K)]
        self._anchored = False

    # ------------------------------------------------------------------ state access
    @property
    def eta(self):
        """Positions and heading (B, 3): x m, y m (NED), psi rad (continuous)."""
        return self._x[:, :3]

    @eta.setter
    def eta(self, value):
        x = self._x.copy()
        x[:, :3] = value
        self._x = x
        self._anchored = False

    @property
    def nu(self):
        """Body velocities (B, 3): u m/s, v m/s, r rad/s."""
        return self._x[:, 3:]

    @nu.setter
    def nu(self, value):
        x = self._x.copy()
        x[:, 3:] = value
        self._x = x
        self._anchored = False

    def step(self, tau_cmd):
        """Saturate tau_cmd ((3,) or (B, 3), N, N, N*m), integrate one dt; return tau (B, 3)."""
        tau = np.asarray(tau_cmd, dtype=float)
        if tau.shape != self._tau_shape and tau.shape != (3,):
            raise ValueError(f"tau_cmd must have shape (3,) or {self._tau_shape}, got {tau.shape}")
        if not math.isfinite(np.add.reduce(tau, None)):
            raise ValueError(f"tau_cmd must be finite, got {tau.tolist()}")
        tau_sat, sat = saturate(tau, self._lo, self._hi)       # eq. 4, the suite's rule
        np.copyto(self._tau, tau_sat)
        self._integrate()
        self.last_tau = tau_sat
        self.last_saturated = sat
        return tau_sat

    def _integrate(self, force_at=None):
        """Integrate one dt from the state at t_k with the force in the stage buffer.

        ``force_at(stage, out)``, when given, writes the (B, 3) force acting at the RK4
        stage's time (stage 0: t_k, 1 and 2: t_k + dt/2, 3: t_k + dt) into ``out`` before
        that stage is evaluated (thrusters whose force varies within the step,
        dps_sim.thrusters); without it the force already in the buffer is held over the
        step (zero-order hold).
        """
        h = self.dt
        k = self.k
        tm = (k + 0.5) * h
        t1 = (k + 1) * h
        X0, X1, X2, X3 = self._X
        K0, K1, K2, K3 = self._K
        S = self._S
        (d0, r0, anchor), (_, f1, _), (_, f2, _), (_, f3, _) = self._deriv
        env = self.environment
        multiply, add = np.multiply, np.add
        np.copyto(X0, self._x)

        tau_buf = self._tau
        if force_at is not None:
            force_at(0, tau_buf)
        # stage 1 from scratch every ANCHOR_EVERY steps, else by phasor rotation (module doc)
        if self._anchored and k % ANCHOR_EVERY:
            r0(k * h)
        else:
            d0(k * h)
            self._anchored = True
        anchor(k * h)
        loads = self._F_loads.copy()                 # [wave, wind] at the step start
        nu_c = env.nu_c.copy()
        self.last_loads = {"wave": loads[:, 0:3], "wind": loads[:, 3:6],
                           "current_velocity": nu_c,
                           "current": np.einsum("bij,bj->bi", self.D_true, nu_c)}
        half = 0.5 * h
        multiply(K0, half, X1)
        add(X1, X0, X1)
        if force_at is not None:
            force_at(1, tau_buf)
        f1(tm)
        multiply(K1, half, X2)
        add(X2, X0, X2)
        if force_at is not None:
            force_at(2, tau_buf)
        f2(tm)
        multiply(K2, h, X3)
        add(X3, X0, X3)
        if force_at is not None:
            force_at(3, tau_buf)
        f3(t1)
        add(K1, K2, S)
        add(S, S, S)
        add(S, K0, S)
        add(S, K3, S)
        multiply(S, h / 6.0, S)
        self._x = add(X0, S)                         # fresh array: old eta/nu views stay valid

        self.k = k + 1
        self.t = t1
