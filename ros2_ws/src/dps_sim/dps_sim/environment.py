"""Environmental loads: waves, wind and current (spec section 3), numpy only.

Conventions: NED earth frame, body FSD frame, angles from north, clockwise positive.
Every direction is the direction the wave / wind / current travels *towards* (the same
convention as the wave phase ``w t - k (x cos beta + y sin beta)`` and the current formula
``nu_c = Vc [cos(beta_c - psi), sin(beta_c - psi), 0]`` of the spec).

Batch: ``Environment(config, seeds)`` models ``B = len(seeds)`` vessels; vessel ``i`` draws
its own wave realisation from ``numpy.random.default_rng([seeds[i], 1])`` (stream 1).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from dps_common import schema
from dps_common.schema import setting
from dps_common.vessel import default_vessel

__all__ = ["EnvironmentConfig", "Environment", "WaveComponents", "WAVE_STREAM", "sinc",
           "sinc_prime", "pm_spectrum", "wave_drift_share", "wave_slots", "realise_waves",
           "normalize_seeds", "current_ramp"]

WAVE_STREAM = 1
_VESSEL = default_vessel()
_SMALL = 1e-4          # |x| below this: series for sinc, sinc' (direct form error ~eps/|x|)
_HALF_PI = 0.5 * math.pi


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
    return 1.0 if t >= ramp_s else (max(t, 0.0) / ramp_s if ramp_s > 0 else 0.0)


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
    """Wave, wind and current model for B vessels.

    ``loads(t, eta)`` -> (tau_wave, tau_wind), each (B, 3) body frame N, N, N*m;
    ``current_velocity(t, psi)`` -> nu_c (B, 3) body frame m/s;
    ``wave_components`` -> per-vessel WaveComponents. ``bind(X)`` is the allocation-free
    fast path used by the plant (see there). Wave components of all vessels are laid out on
    the same config-determined slots (``wave_slots``), so a vessel's numbers do not depend on
    the batch it is in.
    """

    def __init__(self, config: EnvironmentConfig | None = None, seeds=(0,)):
        cfg = EnvironmentConfig() if config is None else config
        cfg.validate()
        self.config = cfg
        self.seeds = normalize_seeds(seeds)
        B = self.batch = len(self.seeds)
        on = bool(cfg.enabled)
        self.waves_on = on and bool(cfg.waves_enabled)
        self.drift_on = self.waves_on and bool(cfg.wave_drift_enabled)
        self.slow_drift_on = self.drift_on and bool(cfg.wave_drift_slowly_varying)
        self.wind_on = on and bool(cfg.wind_enabled)
        self.current_on = on and bool(cfg.current_enabled)

        # Heading trig, one sin call: heading = sin(off + mult * psi) =
        # [cos psi, sin psi, -sin psi, cos psi, cos(bc-psi), sin(bc-psi),
        #  cos(bw-psi), sin(bw-psi), sin(2 bw - 2 psi)]   (bc, bw: current, wind direction)
        bc = math.radians(cfg.current_direction_deg)
        bw = math.radians(cfg.wind_direction_deg)
        h = _HALF_PI

        def tile(v):
            return np.tile(np.asarray(v, dtype=float), (B, 1))

        self._h_off = tile([h, 0.0, 0.0, h, bc + h, bc, bw + h, bw, 2.0 * bw])
        self._h_mult = tile([-1.0, 1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -2.0])
        self.heading = np.zeros((B, 9))
        q = 0.5 * cfg.rho_air * cfg.wind_speed ** 2 * cfg.wind_scale * self.wind_on
        self._wind_coef = tile([q * cfg.wind_cx * cfg.area_frontal,
                                q * cfg.wind_cy * cfg.area_lateral,
                                -q * cfg.wind_cn * cfg.area_lateral * cfg.L])
        self._vc = cfg.current_speed * cfg.current_scale * self.current_on
        self._ramp = float(cfg.current_ramp_s)

        # force = [tau_cmd, wave, wind, nu - nu_c]: the plant fills columns 0:3 and 9:12
        # and contracts the whole row with [M^-1, M^-1, M^-1, -M^-1 D] in one call.
        self.force = np.zeros((B, 12))
        self.wave, self.wind = self.force[:, 3:6], self.force[:, 6:9]
        self.tau = np.zeros((B, 3))
        self.nu_c = np.zeros((B, 3))

        grids = [realise_waves(cfg, s) for s in self.seeds]
        self._components = tuple(
            WaveComponents(*(a[keep].copy() for a in grid)) for grid, keep in grids)
        self._setup_waves(grids)
        self._eta_buf = np.zeros((B, 3))
        self._eval_pub = self.bind(self._eta_buf).direct

    def _setup_waves(self, grids):
        cfg, B = self.config, self.batch
        self._drift = None              # the mean drift coefficients (wave_drift_enabled)
        self._slow = None               # the slowly varying drift's (wave_drift_slowly_varying)
        slots = wave_slots(cfg)
        for grid, keep in grids:
            if np.any(keep & ~slots):          # cannot happen (see wave_slots)
                raise RuntimeError("wave component outside the precomputed slots")
        any_energy = any(np.any(keep) for _, keep in grids)
        n = int(slots.sum()) if (self.waves_on and any_energy and cfg.wave_scale > 0) else 0
        self.n_components = n
        if n == 0:
            return

        def lay(name):                                    # (B, n): every vessel on the slots
            return np.stack([getattr(g, name)[slots] for g, _ in grids])

        def rows(*arrays):                                # (B, len(arrays), n), contiguous
            return np.ascontiguousarray(np.stack(arrays, axis=1))

        w, beta, phi, k = lay("omega"), lay("beta"), lay("phase"), lay("k")
        za = np.stack([np.where(keep, g.amplitude, 0.0)[slots] for g, keep in grids])
        L, Bm, T = cfg.L, cfg.B, cfg.T
        Z = -np.expm1(-k * T) / k                         # int_{-T}^0 exp(k z) dz, m
        c0 = cfg.rho * cfg.g * za * Z * cfg.wave_scale    # N/m
        cb, sb = np.cos(beta), np.sin(beta)
        kb, kl = 0.5 * Bm * k, 0.5 * L * k
        # [b, a] = ab_cos cos(psi) + ab_sin sin(psi),
        #   b = k B/2 sin(beta - psi), a = k L/2 cos(beta - psi)
        self._wave = _WaveCoefficients(
            ab_cos=rows(kb * sb, kl * cb), ab_sin=rows(-kb * cb, kl * sb),
            k_north=k * cb, k_east=k * sb, omega=w, phase=phi,
            c_xy=rows(-2.0 * c0 * Bm, -2.0 * c0 * L),  # X ~ sa sinc b, Y ~ sb sinc a
            c_n=rows(c0 * Bm * Bm, -c0 * L * L),      # N ~ B^2 sa sinc'b - L^2 sb sinc'a
            quarter_turn=np.full((B, 3, n), _HALF_PI))
        self._work = _WaveWork(B, n)
        if self.drift_on:
            # mean drift of each component on the L x B box (wave_drift_share):
            #   X = m B cos(beta - psi)|cos(beta - psi)| = m B / (k L/2)^2 a|a|,
            #   Y = m L sin(beta - psi)|sin(beta - psi)| = m L / (k B/2)^2 b|b|,
            #   m = 1/2 rho g A^2 R^2 (times wave_scale); rows in the order of [b, a]
            m = 0.5 * cfg.rho * cfg.g * za * za * wave_drift_share(k, T) * cfg.wave_scale
            self._drift = rows(m * L / (kb * kb), m * Bm / (kl * kl))
        if self.slow_drift_on:
            # Newman's approximation within each direction g (components i, j of g):
            #   F = sum_g sum_ij A_i A_j (T_i + T_j) / 2 cos(th_i - th_j)
            #     = sum_g [(sum_i A_i T_i sin th_i)(sum_j A_j sin th_j) + (same with cos)],
            # T_i A_i^2 the mean drift of component i (above), so A_i T_i = m_i / A_i:
            # the rows of _drift with m / A (no division: dropped slots have A = 0)
            r = 0.5 * cfg.rho * cfg.g * za * wave_drift_share(k, T) * cfg.wave_scale
            direction = np.nonzero(slots)[1]                # slot (frequency, direction)
            groups = np.unique(direction)
            self._slow = _SlowDriftCoefficients(
                weight=rows(r * L / (kb * kb), r * Bm / (kl * kl)), amplitude=za,
                group=(direction[None, :] == groups[:, None]).astype(float))
            self._slow_work = _SlowDriftWork(B, n, len(groups))

    @property
    def wave_components(self):
        """Tuple (one per vessel) of WaveComponents(omega, beta, amplitude, phase, k)."""
        return self._components

    def ramp(self, t):
        """Return the current ramp factor in [0, 1] at time t (s) (current_ramp, this config)."""
        return current_ramp(t, self._ramp)

    # ------------------------------------------------------------------- evaluation
    def bind(self, X):
        """Fast evaluator of the loads for the state held in buffer X (B, >=3: x, y, psi).

        Returns a :class:`StateEvaluator` with three allocation-free methods: ``direct(t)``
        evaluates at time t and the current contents of X; ``relative(t)`` gives the same
        result (to rounding) from the phase terms of the last ``anchor(t)`` by angle
        addition. Outputs go to the shared buffers ``wave``, ``wind`` (views of
        ``force``), ``nu_c`` and ``heading``; ``tau`` (wave + wind) is filled by
        ``evaluate`` only.
        """
        B = self.batch
        if X.ndim != 2 or X.shape[0] != B or X.shape[1] < 3:
            raise ValueError(f"bind needs a ({B}, >=3) buffer, got {X.shape}")
        return StateEvaluator(self, X)

    # ------------------------------------------------------------------ public API
    def evaluate(self, t, eta):
        """Evaluate at time t (s) and eta (3,) or (B, 3).

        Returns the shared buffers (tau, wave, wind, nu_c), each (B, 3), overwritten by the
        next call.
        """
        self._eta_buf[...] = self._eta(eta)
        self._eval_pub(float(t))
        np.add(self.wave, self.wind, self.tau)
        return self.tau, self.wave, self.wind, self.nu_c

    def _eta(self, eta):
        eta = np.asarray(eta, dtype=float)
        if eta.shape != (3,) and eta.shape != (self.batch, 3):
            raise ValueError(f"eta must have shape (3,) or ({self.batch}, 3), got {eta.shape}")
        return eta

    def loads(self, t, eta):
        """(tau_wave, tau_wind), each (B, 3) body frame N, N, N*m, at time t s and eta (B, 3)."""
        self.evaluate(t, eta)
        return self.wave.copy(), self.wind.copy()

    def current_velocity(self, t, psi):
        """Body-frame current nu_c (B, 3), m/s: ramp(t) Vc [cos(bc-psi), sin(bc-psi), 0]."""
        psi = np.broadcast_to(np.asarray(psi, dtype=float).reshape(-1), (self.batch,))
        bc = math.radians(self.config.current_direction_deg)
        v = self._vc * current_ramp(float(t), self._ramp)
        out = np.zeros((self.batch, 3))
        # same expressions as the fast path, so the two agree bit for bit
        out[:, 0] = np.sin(-1.0 * psi + (bc + _HALF_PI)) * v
        out[:, 1] = np.sin(-1.0 * psi + bc) * v
        return out


class _WaveWork:
    """Work buffers of an Environment's wave evaluation (B vessels, n slots), and the anchor.

    The buffers are shared by all its StateEvaluators (evaluations run one after the other);
    the anchor is sin th, cos th, x, y and t of the last anchored evaluation.
    """

    def __init__(self, B, n):
        def z(*shape):
            return np.zeros((B,) + shape)
        # args = [b, a, th (or d), b + pi/2, a + pi/2, th + pi/2]; sines = sin(args)
        self.args, self.sines = z(6, n), z(6, n)
        self.anchor_sin, self.anchor_cos, self.anchor_position = z(n), z(n), z(2)
        self.anchor_t = 0.0
        self.moved, self.tmp, self.tmp2, self.pair = z(2), z(n), z(n), z(2, n)
        self.abs_ba, self.inv_ba, self.sa_sb = z(2, n), z(2, n), z(n)
        # sinc_terms = [sa sinc(b), sb sinc(a)], sincp_terms = [sa sinc'(b), sb sinc'(a)]
        self.sinc_terms, self.sincp_terms = z(2, n), z(2, n)
        self.drift_terms, self.drift_yx = z(2, n), z(2)     # used with the wave drift only


class _WaveCoefficients(NamedTuple):
    """Per-vessel wave-load coefficients on the component slots (B vessels, n slots)."""

    ab_cos: np.ndarray        # (B, 2, n): [b, a] = ab_cos cos(psi) + ab_sin sin(psi)
    ab_sin: np.ndarray        # (B, 2, n)
    k_north: np.ndarray       # (B, n): k cos(beta), rad/m
    k_east: np.ndarray        # (B, n): k sin(beta), rad/m
    omega: np.ndarray         # (B, n): rad/s
    phase: np.ndarray         # (B, n): rad
    c_xy: np.ndarray          # (B, 2, n): X, Y coefficients of sa sinc(b), sb sinc(a), N
    c_n: np.ndarray           # (B, 2, n): N coefficients of sa sinc'(b), sb sinc'(a), N*m
    quarter_turn: np.ndarray  # (B, 3, n) of pi/2: cos x = sin(x + pi/2)


class _SlowDriftCoefficients(NamedTuple):
    """Slowly varying drift on the component slots (B vessels, n slots, G directions)."""

    weight: np.ndarray        # (B, 2, n): A_i T_i per [b|b|, a|a|] term of [Y, X], N/m
    amplitude: np.ndarray     # (B, n): A_i, m
    group: np.ndarray         # (G, n): 1.0 where slot i is in direction g


class _SlowDriftWork:
    """Work buffers of the slowly varying drift (B vessels, n slots, G directions)."""

    def __init__(self, B, n, G):
        self.weighted = np.zeros((B, 2, 2, n))   # A_i T_i [sin th_i, cos th_i] per Y, X
        self.waves = np.zeros((B, 2, n))         # A_j [sin th_j, cos th_j]
        self.weighted_sums = np.zeros((B, 2, 2, G))
        self.wave_sums = np.zeros((B, 2, G))


_multiply, _add, _subtract, _sin = np.multiply, np.add, np.subtract, np.sin
_vecdot, _reciprocal, _min_reduce = np.vecdot, np.reciprocal, np.minimum.reduce


class StateEvaluator:
    """Loads of an Environment at the state held in one buffer X (B, >=3: x, y, psi).

    It evaluates them without allocating: the plant binds one per RK4 stage
    (Environment.bind).

    Every call first evaluates the heading terms, ``heading`` = sin(mult psi + off) =
    [cos psi, sin psi, -sin psi, cos psi, cos(bc - psi), sin(bc - psi), cos(bw - psi),
    sin(bw - psi), sin(2 bw - 2 psi)] (bc, bw: current and wind directions), from which the
    current (nu_c, body frame) and the wind load follow. The wave load of each component
    needs, with b = k B/2 sin(beta - psi), a = k L/2 cos(beta - psi) and the phase
    th = w t + phi - k (x cos beta + y sin beta), the sines
    ``sines`` = [sin b, sin a, sin th, cos b, cos a, cos th] (cosines as sines a quarter turn
    on, one sin call). ``direct`` computes th from scratch; ``relative`` rotates the sin th,
    cos th of the last ``anchor`` by the small increment d = w (t - tA) - k . (r - rA)
    (sin(thA + d) = sin thA cos d + cos thA sin d): th is large (w t) and libm sin is
    2-3x slower there on unpredictable data. a and b are not rotated: sinc'(b) needs sin b
    to relative accuracy as b -> 0.
    """

    __slots__ = ("_env", "_position", "_psi", "_x", "_y", "_cpsi", "_spsi", "_dx", "_dy",
                 "_current_on", "_vc", "_ramp_s", "_nu_c_xy", "_current_trig", "_wind_trig",
                 "_wave", "_args", "_ba", "_phase", "_ba_quarter", "_ba_shifted", "_sines",
                 "_sin_b", "_sin_a", "_sin_th", "_cos_b", "_cos_a", "_cos_th", "_sin_th_col",
                 "_cos_th_col", "_anchor_sin", "_anchor_cos", "_anchor_position", "_moved",
                 "_work", "_tmp", "_tmp2", "_pair", "_pair_flat", "_abs_ba", "_inv_ba",
                 "_sa_sb", "_sa_sb_col", "_sinc_terms", "_sincp_terms", "_sincp_flat",
                 "_sincp_b", "_sincp_a", "_wave_xy", "_wave_n", "_drift", "_drift_terms",
                 "_drift_yx", "_drift_xy", "_slow", "_slow_work", "_sin_cos_th",
                 "_weighted_sums_flat", "_wave_sums_flat", "direct", "relative", "anchor")

    def __init__(self, env, X):
        B, n = env.batch, env.n_components
        self._env = env
        self._position = X[:, 0:2]
        if B == 1:      # 0-d views act as fast scalars
            self._psi, self._x, self._y = X[0, 2, ...], X[0, 0, ...], X[0, 1, ...]
            self._cpsi, self._spsi = env.heading[0, 0, ...], env.heading[0, 1, ...]
        else:
            self._psi, self._x, self._y = X[:, 2:3], X[:, 0:1], X[:, 1:2]
            self._cpsi, self._spsi = env.heading[:, 0:1, None], env.heading[:, 1:2, None]
        self._current_on, self._vc, self._ramp_s = env.current_on, env._vc, env._ramp
        self._nu_c_xy = env.nu_c[:, 0:2]
        self._current_trig, self._wind_trig = env.heading[:, 4:6], env.heading[:, 6:9]
        if n == 0:
            self.direct = self.relative = self._heading
            self.anchor = _no_anchor
            return
        self.direct, self.relative, self.anchor = self._direct, self._relative, self._anchor
        self._wave = env._wave
        # the work buffers and the anchor belong to the environment: every evaluator (one
        # per RK4 stage) rotates from the anchor its step's first stage stored
        w = env._work
        self._args, self._sines = w.args, w.sines
        self._ba, self._phase = w.args[:, 0:2], w.args[:, 2]
        self._ba_quarter, self._ba_shifted = w.args[:, 0:3], w.args[:, 3:6]
        (self._sin_b, self._sin_a, self._sin_th, self._cos_b, self._cos_a,
         self._cos_th) = (w.sines[:, i] for i in range(6))
        self._sin_th_col, self._cos_th_col = w.sines[:, 2:3], w.sines[:, 5:6]
        self._anchor_sin, self._anchor_cos = w.anchor_sin, w.anchor_cos
        self._anchor_position, self._moved, self._work = w.anchor_position, w.moved, w
        if B == 1:
            self._dx, self._dy = w.moved[0, 0, ...], w.moved[0, 1, ...]
        else:
            self._dx, self._dy = w.moved[:, 0:1], w.moved[:, 1:2]
        self._tmp, self._tmp2, self._pair = w.tmp, w.tmp2, w.pair
        self._pair_flat = w.pair.reshape(B, 2 * n)
        self._abs_ba, self._inv_ba, self._sa_sb = w.abs_ba, w.inv_ba, w.sa_sb
        self._sa_sb_col = w.sa_sb[:, None, :]
        self._sinc_terms, self._sincp_terms = w.sinc_terms, w.sincp_terms
        self._sincp_flat = w.sincp_terms.reshape(B, 2 * n)
        self._sincp_b, self._sincp_a = w.sincp_terms[:, 0], w.sincp_terms[:, 1]
        self._wave_xy, self._wave_n = env.wave[:, 0:2], env.wave[:, 2]
        self._drift = env._drift
        if self._drift is not None:     # [b|b|, a|a|] and the drift [Y, X] (its reverse view)
            self._drift_terms, self._drift_yx = w.drift_terms, w.drift_yx
            self._drift_xy = w.drift_yx[:, ::-1]
        self._slow = env._slow
        if self._slow is not None:
            sw = self._slow_work = env._slow_work
            self._sin_cos_th = w.sines[:, 2::3]             # [sin th, cos th], (B, 2, n)
            self._weighted_sums_flat = sw.weighted_sums.reshape(B, 2, -1)
            self._wave_sums_flat = sw.wave_sums.reshape(B, 1, -1)

    # -- heading terms, current and wind
    def _heading(self, t):
        env = self._env
        heading = env.heading
        _multiply(env._h_mult, self._psi, heading)
        _add(heading, env._h_off, heading)
        _sin(heading, heading)
        if self._current_on:
            _multiply(self._current_trig, self._vc * current_ramp(t, self._ramp_s),
                      self._nu_c_xy)
        _multiply(self._wind_trig, env._wind_coef, env.wind)

    def _wave_arguments_ab(self):
        """[b, a] from the heading terms."""
        c = self._wave
        _multiply(c.ab_cos, self._cpsi, self._ba)
        _multiply(c.ab_sin, self._spsi, self._pair)
        _add(self._ba, self._pair, self._ba)

    # -- evaluations
    def _direct(self, t):
        c, phase, tmp = self._wave, self._phase, self._tmp
        self._heading(t)
        self._wave_arguments_ab()
        # th = w t + phi - k (x cos beta + y sin beta)
        _multiply(c.k_north, self._x, phase)
        _multiply(c.k_east, self._y, tmp)
        _add(phase, tmp, phase)
        _multiply(c.omega, t, tmp)
        _subtract(tmp, phase, phase)
        _add(phase, c.phase, phase)
        _add(self._ba_quarter, c.quarter_turn, self._ba_shifted)
        _sin(self._args, self._sines)
        self._loads()

    def _relative(self, t):
        c, phase, tmp, tmp2 = self._wave, self._phase, self._tmp, self._tmp2
        sin_th, cos_th = self._sin_th, self._cos_th
        a_sin, a_cos = self._anchor_sin, self._anchor_cos
        self._heading(t)
        self._wave_arguments_ab()
        # increment d = w (t - tA) - k . (r - rA) of th since the anchor
        _subtract(self._position, self._anchor_position, self._moved)
        _multiply(c.k_north, self._dx, phase)
        _multiply(c.k_east, self._dy, tmp)
        _add(phase, tmp, phase)
        _multiply(c.omega, t - self._work.anchor_t, tmp)
        _subtract(tmp, phase, phase)
        _add(self._ba_quarter, c.quarter_turn, self._ba_shifted)
        _sin(self._args, self._sines)            # [sb, sa, sin d, cb, ca, cos d]
        _multiply(a_sin, cos_th, tmp)            # sin th = sin thA cos d + cos thA sin d
        _multiply(a_cos, sin_th, tmp2)
        _multiply(a_cos, cos_th, cos_th)         # cos th = cos thA cos d - sin thA sin d
        _multiply(a_sin, sin_th, sin_th)
        _subtract(cos_th, sin_th, cos_th)
        _add(tmp, tmp2, sin_th)
        self._loads()

    def _anchor(self, t):
        np.copyto(self._anchor_sin, self._sin_th)
        np.copyto(self._anchor_cos, self._cos_th)
        np.copyto(self._anchor_position, self._position)
        self._work.anchor_t = t

    # -- wave loads from the sines
    def _loads(self):
        c, pair = self._wave, self._pair
        np.abs(self._ba, self._abs_ba)
        if _min_reduce(self._abs_ba, None) < _SMALL:
            with np.errstate(divide="ignore", invalid="ignore"):
                self._transfer()
            self._fix_small()
        else:
            self._transfer()
        # X, Y = sum [cX sa sinc(b), cY sb sinc(a)] sin th,
        # N = sum (cNB sa sinc'(b) + cNL sb sinc'(a)) cos th
        _multiply(c.c_xy, self._sin_th_col, pair)
        _vecdot(self._sinc_terms, pair, out=self._wave_xy)
        _multiply(c.c_n, self._cos_th_col, pair)
        _vecdot(self._sincp_flat, self._pair_flat, out=self._wave_n)
        if self._drift is not None:
            _multiply(self._ba, self._abs_ba, self._drift_terms)       # [b|b|, a|a|]
            if self._slow is None:
                _vecdot(self._drift_terms, self._drift, out=self._drift_yx)
            else:
                self._slow_drift()
            _add(self._wave_xy, self._drift_xy, self._wave_xy)

    def _slow_drift(self):
        """Slowly varying drift [Y, X] into drift_yx (Newman, per direction; see _setup_waves).

        F = sum_g sum_s (sum_{i in g} A_i T_i sc_i)(sum_{j in g} A_j sc_j), sc = sin th, cos th;
        drift_terms holds [b|b|, a|a|] on entry.
        """
        c, w = self._slow, self._slow_work
        _multiply(self._drift_terms, c.weight, self._drift_terms)      # A_i T_i, [Y, X]
        _multiply(self._drift_terms[:, :, None, :], self._sin_cos_th[:, None, :, :],
                  w.weighted)
        _multiply(c.amplitude[:, None, :], self._sin_cos_th, w.waves)
        _vecdot(w.weighted[:, :, :, None, :], c.group, out=w.weighted_sums)
        _vecdot(w.waves[:, :, None, :], c.group, out=w.wave_sums)
        _vecdot(self._weighted_sums_flat, self._wave_sums_flat, out=self._drift_yx)

    def _transfer(self):
        """Compute the sinc and sinc' terms of the wave transfer from the sines.

        sinc_terms = [sa sb / b, sb sa / a]; sincp_terms = [(sa cb - sa sinc b) / b,
        (sb ca - sb sinc a) / a], i.e. sinc'(x) = (cos x - sinc x) / x.
        """
        inv, sinc_terms, sincp = self._inv_ba, self._sinc_terms, self._sincp_terms
        _reciprocal(self._ba, inv)
        _multiply(self._sin_b, self._sin_a, self._sa_sb)
        _multiply(inv, self._sa_sb_col, sinc_terms)
        _multiply(self._sin_a, self._cos_b, self._sincp_b)
        _multiply(self._sin_b, self._cos_a, self._sincp_a)
        _subtract(sincp, sinc_terms, sincp)
        _multiply(sincp, inv, sincp)

    def _fix_small(self):
        """Use the series of sinc and sinc' where |a| or |b| < _SMALL.

        The direct form loses accuracy as eps/|x| there.
        """
        idx = np.nonzero(self._abs_ba < _SMALL)
        xs = self._ba[idx]
        partner = self._sines[idx[0], 1 - idx[1], idx[2]]   # sa for b (row 0), sb for a
        x2 = xs * xs
        self._sinc_terms[idx] = partner * (1.0 - x2 / 6.0 + x2 * x2 / 120.0)
        self._sincp_terms[idx] = partner * (xs * (-1.0 / 3.0 + x2 / 30.0))


def _no_anchor(t):
    """Anchor of an environment without wave components: nothing to store."""
