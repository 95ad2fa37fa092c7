"""Environmental loads: waves, wind and current (spec section 3): settings and set-up.

Conventions: NED earth frame, body FSD frame, angles from north, clockwise positive.
Every direction is the direction the wave / wind / current travels *towards* (the same
convention as the wave phase ``w t - k (x cos beta + y sin beta)`` and the current formula
``nu_c = Vc [cos(beta_c - psi), sin(beta_c - psi), 0]`` of the spec).

Batch: ``Environment(config, seeds)`` models ``B = len(seeds)`` vessels; vessel ``i`` draws
its own wave realisation from ``numpy.random.default_rng([seeds[i], 1])`` (stream 1).
The loads themselves are evaluated by the compiled kernels of dps_sim.environment_kernels
from the arrays ``Environment`` lays out here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from dps_common import schema
from dps_common.jit import kernel_array
from dps_common.kmath import sincos
from dps_common.schema import setting
from dps_common.vessel import default_vessel

from dps_sim import environment_kernels as ek

__all__ = ["EnvironmentConfig", "Environment", "WaveComponents", "WAVE_STREAM", "sinc",
           "sinc_prime", "pm_spectrum", "wave_drift_share", "wave_slots", "realise_waves",
           "normalize_seeds", "current_ramp"]

WAVE_STREAM = 1
_VESSEL = default_vessel()
_SMALL = ek.SMALL      # |x| below this: series for sinc, sinc' (direct form error ~eps/|x|)


@dataclass
class EnvironmentConfig:
    """Environment settings (spec section 3 defaults; SI units, angles in degrees).

    Wind: Fossen-type quadratic model, relative to the hull heading (vessel speed neglected),
    ``q = 1/2 rho_air V^2``, gamma = wind_direction - psi (direction the wind blows to,
    relative to the bow): X = q cx A_F cos(gamma), Y = q cy A_L sin(gamma),
    N = -q cn A_L L sin(2 gamma); this is Fossen's C_X = -cx cos(g), C_Y = cy sin(g),
    C_N = cn sin(2 g) with the angle of attack g = pi - gamma (wind from ahead: g = 0).
    Projected areas for an 82 m x 18 m supply vessel: frontal A_F = 200 m^2 (18 m beam x
    about 11 m mean height of hull and superstructure above the waterline), lateral
    A_L = 600 m^2 (82 m x about 7.3 m mean height); cx, cy, cn mid-range of Fossen's
    0.50-0.90, 0.70-0.95, 0.05-0.20. At the default 2 m/s this gives about 0.3-0.4 kN.
    """

    enabled: bool = setting(True, "master switch of waves, wind and current")
    # waves (modified Pierson-Moskowitz, cos^2s spreading, Froude-Krylov box loads)
    waves_enabled: bool = setting(True, "first-order wave loads on/off")
    wave_drift_enabled: bool = setting(False, "mean wave drift loads on/off (our estimate, "
                                       "wave_drift_share; not in the paper's model)")
    wave_drift_slowly_varying: bool = setting(
        False, "with wave_drift_enabled: the slowly varying drift (Newman's approximation "
        "within each wave direction, mean = the mean drift) instead of its mean")
    hs: float = setting(0.8, "significant wave height Hs", "m", min=0.0, max=20.0)
    wp: float = setting(0.8976, "spectral peak frequency", "rad/s", above=0.0, max=5.0)
    wave_direction_deg: float = setting(30.0, "mean wave direction (going to, from north)",
                                        "deg", min=-360.0, max=360.0)
    spreading_s: float = setting(2.0, "cos^(2s) spreading exponent s", min=0.0, max=50.0)
    n_frequencies: int = setting(20, "number of frequency bins", min=1, max=200)
    n_directions: int = setting(10, "number of directions", min=1, max=100)
    freq_min_factor: float = setting(0.3, "lowest frequency / wp", above=0.0, max=10.0)
    freq_max_factor: float = setting(3.0, "highest frequency / wp (> freq_min_factor)",
                                     above=0.0, max=20.0)
    energy_limit: float = setting(0.005, "drop components under this fraction of the "
                                  "largest energy", min=0.0, max=1.0)
    wave_scale: float = setting(1.0, "scale factor on the wave loads", min=0.0, max=100.0)
    rho: float = setting(1025.0, "water density", "kg/m^3", above=0.0, max=2000.0)
    g: float = setting(9.81, "gravitational acceleration", "m/s^2", above=0.0, max=100.0)
    L: float = setting(_VESSEL.length_m, "wave-load box length", "m", above=0.0, max=1000.0)
    B: float = setting(_VESSEL.beam_m, "wave-load box beam", "m", above=0.0, max=1000.0)
    T: float = setting(_VESSEL.draught_m, "wave-load box draught", "m", above=0.0, max=100.0)
    # wind
    wind_enabled: bool = setting(True, "wind loads on/off")
    wind_speed: float = setting(2.0, "mean wind speed", "m/s", min=0.0, max=100.0)
    wind_direction_deg: float = setting(20.0, "wind direction (going to, from north)", "deg",
                                        min=-360.0, max=360.0)
    wind_scale: float = setting(1.0, "scale factor on the wind loads", min=0.0, max=100.0)
    rho_air: float = setting(1.225, "air density", "kg/m^3", min=0.0, max=10.0)
    area_frontal: float = setting(200.0, "frontal projected area A_F", "m^2", min=0.0,
                                  max=1.0e5)
    area_lateral: float = setting(600.0, "lateral projected area A_L", "m^2", min=0.0,
                                  max=1.0e5)
    wind_cx: float = setting(0.7, "wind coefficient cx", min=0.0, max=10.0)
    wind_cy: float = setting(0.8, "wind coefficient cy", min=0.0, max=10.0)
    wind_cn: float = setting(0.1, "wind coefficient cn", min=0.0, max=10.0)
    # current
    current_enabled: bool = setting(True, "current on/off")
    current_speed: float = setting(2.0, "current speed Vc", "m/s", min=0.0, max=10.0)
    current_direction_deg: float = setting(30.0, "current direction beta_c (going to, from "
                                           "north)", "deg", min=-360.0, max=360.0)
    current_ramp_s: float = setting(900.0, "linear ramp-in time of the current (0: none)",
                                    "s", min=0.0, max=1.0e6)
    current_scale: float = setting(1.0, "scale factor on the current speed", min=0.0,
                                   max=100.0)

    def validate(self):
        """Raise SettingError on a bad setting; return self.

        The SettingError is a ValueError whose one line names the field and value.
        """
        return schema.validate(self)

    def check(self):
        """Rules between fields (called by schema.validate)."""
        if not self.freq_max_factor > self.freq_min_factor:
            raise schema.SettingError(type(self).__name__, "freq_max_factor",
                                      self.freq_max_factor,
                                      f"must be > freq_min_factor ({self.freq_min_factor})")
        if self.wave_drift_slowly_varying and not self.wave_drift_enabled:
            raise schema.SettingError(type(self).__name__, "wave_drift_slowly_varying",
                                      self.wave_drift_slowly_varying,
                                      "needs wave_drift_enabled (the drift it varies)")


def current_ramp(t, ramp_s):
    """Return the current's ramp factor in [0, 1] at time t s: linear over ramp_s s (0: none)."""
    return ek.ramp(float(t), float(ramp_s))


def normalize_seeds(seeds):
    """Seeds as a tuple of non-negative Python ints (one per vessel)."""
    if isinstance(seeds, (int, np.integer)):
        seeds = [seeds]
    out = []
    for s in seeds:
        if isinstance(s, (bool, np.bool_)) or not isinstance(s, (int, np.integer)) or s < 0:
            raise ValueError(f"seeds must be non-negative integers, got {s!r}")
        out.append(int(s))
    if not out:
        raise ValueError("seeds must name at least one vessel, got []")
    return tuple(out)


class WaveComponents(NamedTuple):
    """One vessel's realised wave components (1-D arrays, kept components only)."""

    omega: np.ndarray      # rad/s
    beta: np.ndarray       # direction of travel, rad from north
    amplitude: np.ndarray  # m
    phase: np.ndarray      # rad
    k: np.ndarray          # wave number omega^2/g, rad/m


def sinc(x):
    """Return sin(x)/x, 1 at x = 0 (the unnormalised sinc)."""
    x = np.asarray(x, dtype=float)
    small = np.abs(x) < _SMALL
    xs = np.where(small, 1.0, x)
    x2 = x * x
    return np.where(small, 1.0 - x2 / 6.0 + x2 * x2 / 120.0, np.sin(xs) / xs)


def sinc_prime(x):
    """d/dx sinc(x) = (x cos x - sin x)/x^2, with the series -x/3 + x^3/30 near 0."""
    x = np.asarray(x, dtype=float)
    small = np.abs(x) < _SMALL
    xs = np.where(small, 1.0, x)
    x2 = x * x
    return np.where(small, x * (-1.0 / 3.0 + x2 / 30.0),
                    (np.cos(xs) - np.sin(xs) / xs) / xs)


def wave_drift_share(k, draught):
    """Return R^2 = 1 - exp(-2 k T): the share of a wave's power a wall of draught T reflects.

    k: wave number, rad/m (deep water); T: draught, m. The power below the draught passes
    under the wall (Wiegel's power-transmission estimate for a fixed vertical barrier). The
    mean drift of a wall-sided body in regular waves of amplitude A is 1/2 rho g A^2 R^2
    sin^2(a) per unit length of the waterline it turns to the waves (a: the angle between
    the waves' direction and the wall; Faltinsen 1990, ch. 5, with R = 1 for short waves).
    Used by the environment's wave drift (``wave_drift_enabled``) and by DP capability
    Level 1 (dps_studies.dnv_capability.wave_drift_load).
    """
    return -np.expm1(-2.0 * np.asarray(k, dtype=float) * draught)


def pm_spectrum(w, hs, wp):
    """Return the modified Pierson-Moskowitz spectrum S(w), m^2 s/rad."""
    w = np.asarray(w, dtype=float)
    return 5.0 / 16.0 * hs ** 2 * wp ** 4 * w ** -5 * np.exp(-1.25 * (wp / w) ** 4)


def wave_slots(cfg: EnvironmentConfig):
    """Bool mask (n_frequencies, n_directions) of components that any seed could keep.

    A component (i, j) survives the energy cut only if max_{w in bin i} S(w) D_j >=
    energy_limit * max_i' min_{w in bin i'} S(w) * max_j D_j (the realised largest energy is
    at least the right-hand side). S is unimodal with its peak at wp, so the bin extremes are
    exact. Every vessel is laid out on these slots (dropped ones get zero amplitude), so the
    component arrays, and the load sums, do not depend on the batch a vessel is in.
    """
    nf = int(cfg.n_frequencies)
    lo, hi = cfg.freq_min_factor * cfg.wp, cfg.freq_max_factor * cfg.wp
    edges = lo + (hi - lo) / nf * np.arange(nf + 1)
    s_edge = pm_spectrum(edges, cfg.hs, cfg.wp)
    s_min = np.minimum(s_edge[:-1], s_edge[1:])
    s_max = np.maximum(s_edge[:-1], s_edge[1:])
    peak = (edges[:-1] <= cfg.wp) & (cfg.wp <= edges[1:])
    s_max[peak] = pm_spectrum(cfg.wp, cfg.hs, cfg.wp)
    spread = _spreading(cfg)[0]
    ref = cfg.energy_limit * s_min.max() * spread.max()
    return s_max[:, None] * spread[None, :] >= ref * (1.0 - 1e-9)


def _spreading(cfg):
    nd = int(cfg.n_directions)
    dmu = np.pi / nd
    mu = -0.5 * np.pi + dmu * (np.arange(nd) + 0.5)
    spread = np.cos(mu) ** (2.0 * cfg.spreading_s)
    return spread / (spread.sum() * dmu), mu, dmu


def realise_waves(cfg: EnvironmentConfig, seed: int):
    """Draw one vessel's wave field from default_rng([seed, 1]).

    Frequencies: n_frequencies equal bins on [freq_min_factor, freq_max_factor] * wp, one
    uniform random frequency per bin (drawn first, bin order). Directions: n_directions
    fixed bin centres mu_j on (-pi/2, pi/2) around the mean, weights cos^(2s)(mu_j)
    normalised so that sum_j D_j dmu = 1. Phases: uniform [0, 2 pi), drawn next as one
    (n_frequencies, n_directions) array. Energy E = S(w) D dw dmu, amplitude sqrt(2 E);
    components with E < energy_limit * max(E) are dropped.

    Returns (grid, keep): grid holds (n_frequencies, n_directions) arrays omega, beta,
    amplitude (dropped ones included), phase, k = omega^2/g; keep is the bool mask.
    """
    rng = np.random.default_rng([seed, WAVE_STREAM])
    nf, nd = int(cfg.n_frequencies), int(cfg.n_directions)
    lo, hi = cfg.freq_min_factor * cfg.wp, cfg.freq_max_factor * cfg.wp
    dw = (hi - lo) / nf
    omega = lo + dw * (np.arange(nf) + rng.random(nf))
    phase = 2.0 * np.pi * rng.random((nf, nd))
    spread, mu, dmu = _spreading(cfg)
    energy = pm_spectrum(omega, cfg.hs, cfg.wp)[:, None] * spread[None, :] * (dw * dmu)
    emax = energy.max()
    keep = energy >= cfg.energy_limit * emax if emax > 0 else np.zeros((nf, nd), bool)
    om = np.repeat(omega[:, None], nd, axis=1)
    grid = WaveComponents(omega=om,
                          beta=np.repeat((np.deg2rad(cfg.wave_direction_deg) + mu)[None, :],
                                         nf, axis=0),
                          amplitude=np.sqrt(2.0 * energy), phase=phase, k=om * om / cfg.g)
    return grid, keep


class Environment:
    """Wave, wind and current model for B vessels (the loads: dps_sim.environment_kernels).

    ``loads(t, eta)`` -> (tau_wave, tau_wind), each (B, 3) body frame N, N, N*m;
    ``current_velocity(t, psi)`` -> nu_c (B, 3) body frame m/s;
    ``wave_components`` -> per-vessel WaveComponents. ``W`` (B, N_ROWS, n), ``E``, ``EI``,
    ``group`` are the kernels' data (the plant integrates with them). Wave components of all
    vessels are laid out on the same config-determined slots (``wave_slots``), so a
    vessel's numbers do not depend on the batch it is in.
    """

    def __init__(self, config: EnvironmentConfig | None = None, seeds=(0,)):
        cfg = EnvironmentConfig() if config is None else config
        cfg.validate()
        self.config = cfg
        self.seeds = normalize_seeds(seeds)
        self.batch = len(self.seeds)
        on = bool(cfg.enabled)
        self.waves_on = on and bool(cfg.waves_enabled)
        self.drift_on = self.waves_on and bool(cfg.wave_drift_enabled)
        self.slow_drift_on = self.drift_on and bool(cfg.wave_drift_slowly_varying)
        self.wind_on = on and bool(cfg.wind_enabled)
        self.current_on = on and bool(cfg.current_enabled)
        bc = math.radians(cfg.current_direction_deg)
        bw = math.radians(cfg.wind_direction_deg)
        q = 0.5 * cfg.rho_air * cfg.wind_speed ** 2 * cfg.wind_scale * self.wind_on
        E = np.zeros(ek.E_SIZE)
        E[ek.E_WX] = q * cfg.wind_cx * cfg.area_frontal
        E[ek.E_WY] = q * cfg.wind_cy * cfg.area_lateral
        E[ek.E_WN] = -q * cfg.wind_cn * cfg.area_lateral * cfg.L
        (E[ek.E_SBW], E[ek.E_CBW]), (E[ek.E_SBC], E[ek.E_CBC]) = sincos(bw), sincos(bc)
        E[ek.E_VC] = cfg.current_speed * cfg.current_scale * self.current_on
        E[ek.E_RAMP] = float(cfg.current_ramp_s)
        self.E = E
        grids = [realise_waves(cfg, s) for s in self.seeds]
        self._components = tuple(
            WaveComponents(*(a[keep].copy() for a in grid)) for grid, keep in grids)
        self._setup_waves(grids)
        self.work = np.zeros((ek.WORK_ROWS, ek.work_size(self.n_components,
                                                         int(self.EI[ek.EI_G]))))
        self._out = np.zeros((self.batch, ek.LOADS_SIZE))

    def _setup_waves(self, grids):
        cfg, B = self.config, self.batch
        slots = wave_slots(cfg)
        for grid, keep in grids:
            if np.any(keep & ~slots):          # cannot happen (see wave_slots)
                raise RuntimeError("wave component outside the precomputed slots")
        any_energy = any(np.any(keep) for _, keep in grids)
        n = int(slots.sum()) if (self.waves_on and any_energy and cfg.wave_scale > 0) else 0
        self.n_components = n
        self.EI = np.zeros(ek.EI_SIZE, dtype=np.int64)
        self.W = np.zeros((B, ek.N_ROWS, n))
        self.group = np.zeros(n, dtype=np.int64)
        if n == 0:
            return
        self.EI[ek.EI_N] = n

        def lay(name):                                    # (B, n): every vessel on the slots
            return np.stack([getattr(g, name)[slots] for g, _ in grids])

        w, beta, phi, k = lay("omega"), lay("beta"), lay("phase"), lay("k")
        za = np.stack([np.where(keep, g.amplitude, 0.0)[slots] for g, keep in grids])
        L, Bm, T = cfg.L, cfg.B, cfg.T
        Z = -np.expm1(-k * T) / k                         # int_{-T}^0 exp(k z) dz, m
        c0 = cfg.rho * cfg.g * za * Z * cfg.wave_scale    # N/m
        cb, sb = np.cos(beta), np.sin(beta)
        kb, kl = 0.5 * Bm * k, 0.5 * L * k
        W = self.W
        # b = k B/2 sin(beta - psi), a = k L/2 cos(beta - psi) from cos psi, sin psi
        W[:, ek.B_C], W[:, ek.B_S], W[:, ek.A_C], W[:, ek.A_S] = kb * sb, -kb * cb, kl * cb, \
            kl * sb
        W[:, ek.K_N], W[:, ek.K_E], W[:, ek.OMEGA], W[:, ek.PHASE] = k * cb, k * sb, w, phi
        W[:, ek.C_X], W[:, ek.C_Y] = -2.0 * c0 * Bm, -2.0 * c0 * L    # sa sinc b, sb sinc a
        W[:, ek.C_NB], W[:, ek.C_NL] = c0 * Bm * Bm, -c0 * L * L      # sa sinc'b, sb sinc'a
        if self.drift_on:
            # mean drift of each component on the L x B box (wave_drift_share):
            #   X = m B cos(beta - psi)|cos(beta - psi)| = m B / (k L/2)^2 a|a|,
            #   Y = m L sin(beta - psi)|sin(beta - psi)| = m L / (k B/2)^2 b|b|,
            #   m = 1/2 rho g A^2 R^2 (times wave_scale)
            m = 0.5 * cfg.rho * cfg.g * za * za * wave_drift_share(k, T) * cfg.wave_scale
            W[:, ek.DRIFT_B], W[:, ek.DRIFT_A] = m * L / (kb * kb), m * Bm / (kl * kl)
            self.EI[ek.EI_DRIFT] = 1
        if self.slow_drift_on:
            # Newman's approximation within each direction g (components i, j of g):
            #   F = sum_g sum_ij A_i A_j (T_i + T_j) / 2 cos(th_i - th_j)
            #     = sum_g [(sum_i A_i T_i sin th_i)(sum_j A_j sin th_j) + (same with cos)],
            # T_i A_i^2 the mean drift of component i (above), so A_i T_i = m_i / A_i:
            # the drift rows with m / A (no division: dropped slots have A = 0)
            r = 0.5 * cfg.rho * cfg.g * za * wave_drift_share(k, T) * cfg.wave_scale
            direction = np.nonzero(slots)[1]                # slot (frequency, direction)
            groups = np.unique(direction)
            W[:, ek.SLOW_B], W[:, ek.SLOW_A] = r * L / (kb * kb), r * Bm / (kl * kl)
            W[:, ek.AMP] = za
            self.group = np.searchsorted(groups, direction).astype(np.int64)
            self.EI[ek.EI_SLOW], self.EI[ek.EI_G] = 1, len(groups)

    @property
    def wave_components(self):
        """Tuple (one per vessel) of WaveComponents(omega, beta, amplitude, phase, k)."""
        return self._components

    def ramp(self, t):
        """Return the current ramp factor in [0, 1] at time t (s) (current_ramp, this config)."""
        return current_ramp(t, self.E[ek.E_RAMP])

    # ------------------------------------------------------------------ public API
    def evaluate(self, t, eta):
        """Evaluate at time t (s) and eta (3,) or (B, 3).

        Returns new arrays (tau, wave, wind, nu_c), each (B, 3): tau = wave + wind.
        """
        eta = kernel_array(np.broadcast_to(self._eta(eta), (self.batch, 3)))
        out = self._out
        ek.loads_batch(float(t), eta, self.W, self.E, self.EI, self.group, self.work, out)
        wave, wind, nu_c = out[:, 0:3].copy(), out[:, 3:6].copy(), out[:, 6:9].copy()
        return wave + wind, wave, wind, nu_c

    def _eta(self, eta):
        eta = np.asarray(eta, dtype=float)
        if eta.shape != (3,) and eta.shape != (self.batch, 3):
            raise ValueError(f"eta must have shape (3,) or ({self.batch}, 3), got {eta.shape}")
        return eta

    def loads(self, t, eta):
        """(tau_wave, tau_wind), each (B, 3) body frame N, N, N*m, at time t s and eta (B, 3)."""
        _, wave, wind, _ = self.evaluate(t, eta)
        return wave, wind

    def current_velocity(self, t, psi):
        """Body-frame current nu_c (B, 3), m/s: ramp(t) Vc [cos(bc-psi), sin(bc-psi), 0]."""
        psi = np.broadcast_to(np.asarray(psi, dtype=float).reshape(-1), (self.batch,))
        eta = np.zeros((self.batch, 3))
        eta[:, 2] = psi
        return self.evaluate(t, eta)[3]


