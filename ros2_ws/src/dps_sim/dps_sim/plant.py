"""3-DOF vessel plant with environment, RK4 integration (spec section 2).

    eta_dot = J(psi) nu
    M nu_dot = tau + tau_wave + tau_wind - D (nu - nu_c)

eta = (x, y, psi) NED (m, m, rad; psi is integrated continuously, not wrapped),
nu = (u, v, r) body (m/s, m/s, rad/s), tau body (N, N, N*m). Batch shape (B, 3).

One ``step`` integrates the saturated tau_k (zero-order hold) over [t_k, t_k + dt) with
classic RK4; the environment (waves, wind, current) is evaluated at every RK4 stage time
and stage state, so the scheme is 4th order in dt for the full model. The arithmetic is the
compiled kernel dps_sim.plant_kernels.rk4_step (every wave phase evaluated directly at each
stage); this class holds the state, the seeded model and the checks.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from dps_common import schema
from dps_common.marine import Timing, VesselConfig, check_spd, saturate
from dps_common.schema import group, setting

from . import plant_kernels as pk
from .environment import Environment, EnvironmentConfig, normalize_seeds

__all__ = ["PlantConfig", "Plant", "UNCERTAINTY_STREAM", "uncertain_matrices"]

UNCERTAINTY_STREAM = 2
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
        # the kernel's model: M^-1 and M^-1 D per vessel                      (B, 2, 3, 3)
        self._Mi = np.zeros((B, 2, 3, 3))
        for i in range(B):
            Minv = np.linalg.inv(self.M_true[i])
            self._Mi[i, 0], self._Mi[i, 1] = Minv, Minv @ self.D_true[i]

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
        """Kernel scratch (no per-step allocation but the fresh state array)."""
        B = self.batch
        self._S, self._K = np.zeros((4, 6)), np.zeros((4, 6))
        self._ld = np.zeros(pk.LOADS_SIZE)
        self._rec = np.zeros((B, pk.LOADS_REC))
        self._tau4 = np.zeros((B, 4, 3))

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

    @property
    def nu(self):
        """Body velocities (B, 3): u m/s, v m/s, r rad/s."""
        return self._x[:, 3:]

    @nu.setter
    def nu(self, value):
        x = self._x.copy()
        x[:, 3:] = value
        self._x = x

    def step(self, tau_cmd):
        """Saturate tau_cmd ((3,) or (B, 3), N, N, N*m), integrate one dt; return tau (B, 3)."""
        tau = np.asarray(tau_cmd, dtype=float)
        if tau.shape != self._tau_shape and tau.shape != (3,):
            raise ValueError(f"tau_cmd must have shape (3,) or {self._tau_shape}, got {tau.shape}")
        if not math.isfinite(np.add.reduce(tau, None)):
            raise ValueError(f"tau_cmd must be finite, got {tau.tolist()}")
        tau_sat, sat = saturate(tau, self._lo, self._hi)       # eq. 4, the suite's rule
        self._tau4[:] = tau_sat[:, None, :]
        self._integrate(self._tau4)
        self.last_tau = tau_sat
        self.last_saturated = sat
        return tau_sat

    def _integrate(self, tau4):
        """Integrate one dt from the state at t_k with the stage forces tau4 (B, 4, 3).

        Stage 0 acts at t_k, 1 and 2 at t_k + dt/2, 3 at t_k + dt (thrusters whose force
        varies within the step, dps_sim.thrusters; a zero-order hold repeats one force).
        """
        env = self.environment
        x = self._x.copy()                  # fresh array: old eta/nu views stay valid
        pk.rk4_batch(x, self.k, self.dt, tau4, self._Mi, self.D_true, env.W, env.E, env.EI,
                     env.group, env.work, self._S, self._K, self._ld, self._rec)
        rec = self._rec
        self.last_loads = {"wave": rec[:, 0:3].copy(), "wind": rec[:, 3:6].copy(),
                           "current_velocity": rec[:, 6:9].copy(),
                           "current": rec[:, 9:12].copy()}
        self._x = x
        self.k += 1
        self.t = self.k * self.dt
