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
from dataclasses import dataclass, fields
from types import SimpleNamespace
from typing import NamedTuple

import numpy as np

from .vessel import NC_B, NC_L, NC_T

__all__ = ["EnvironmentConfig", "Environment", "WaveComponents", "WAVE_STREAM", "sinc",
           "sinc_prime", "pm_spectrum", "wave_slots", "realise_waves", "normalize_seeds"]

WAVE_STREAM = 1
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

    enabled: bool = True
    # waves (modified Pierson-Moskowitz, cos^2s spreading, Froude-Krylov box loads)
    waves_enabled: bool = True
    hs: float = 0.8                    # significant wave height, m
    wp: float = 0.8976                 # peak frequency, rad/s
    wave_direction_deg: float = 30.0   # mean direction of travel, deg
    spreading_s: float = 2.0           # cos^(2s) spreading exponent s
    n_frequencies: int = 20
    n_directions: int = 10
    freq_min_factor: float = 0.3       # lowest frequency = factor * wp
    freq_max_factor: float = 3.0       # highest frequency = factor * wp
    energy_limit: float = 0.005        # drop components under limit * largest energy
    wave_scale: float = 1.0            # multiplies the wave loads
    rho: float = 1025.0                # water density, kg/m^3
    g: float = 9.81                    # m/s^2
    L: float = NC_L                    # box length, m
    B: float = NC_B                    # box beam, m
    T: float = NC_T                    # box draught, m
    # wind
    wind_enabled: bool = True
    wind_speed: float = 2.0            # m/s
    wind_direction_deg: float = 20.0   # direction the wind blows towards, deg
    wind_scale: float = 1.0
    rho_air: float = 1.225             # kg/m^3
    area_frontal: float = 200.0        # A_F, m^2
    area_lateral: float = 600.0        # A_L, m^2
    wind_cx: float = 0.7
    wind_cy: float = 0.8
    wind_cn: float = 0.1
    # current
    current_enabled: bool = True
    current_speed: float = 2.0         # m/s
    current_direction_deg: float = 30.0
    current_ramp_s: float = 900.0      # linear ramp 0 -> 1 over this time, s (0: no ramp)
    current_scale: float = 1.0

    def validate(self):
        """Raise ValueError (one line naming the field and value) on a bad setting."""
        for f in fields(self):
            v = getattr(self, f.name)
            if f.type in ("bool", bool):
                if not isinstance(v, (bool, np.bool_)):
                    _bad(f.name, v, "must be a bool")
                continue
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.number)):
                _bad(f.name, v, "must be a number")
            if not math.isfinite(float(v)):
                _bad(f.name, v, "must be finite")
        for name in ("n_frequencies", "n_directions"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                _bad(name, v, "must be an integer >= 1")
        for name in ("hs", "wave_scale", "wind_speed", "wind_scale", "current_speed",
                     "current_scale", "current_ramp_s", "energy_limit", "rho_air",
                     "area_frontal", "area_lateral", "wind_cx", "wind_cy", "wind_cn"):
            if getattr(self, name) < 0:
                _bad(name, getattr(self, name), "must be >= 0")
        if self.spreading_s < 0:
            _bad("spreading_s", self.spreading_s, "must be >= 0")
        for name in ("wp", "freq_min_factor", "rho", "g", "L", "B", "T"):
            if not getattr(self, name) > 0:
                _bad(name, getattr(self, name), "must be > 0")
        if not self.freq_max_factor > self.freq_min_factor:
            _bad("freq_max_factor", self.freq_max_factor,
                 f"must be > freq_min_factor ({self.freq_min_factor})")
        if self.energy_limit > 1:
            _bad("energy_limit", self.energy_limit, "must be <= 1")
        return self


def _bad(name, value, why):
    raise ValueError(f"EnvironmentConfig.{name} {why}, got {value!r}")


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
    """sin(x)/x with sinc(0) = 1 (unnormalised)."""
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


def pm_spectrum(w, hs, wp):
    """Modified Pierson-Moskowitz spectrum S(w), m^2 s/rad."""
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
    nf, nd = int(cfg.n_frequencies), int(cfg.n_directions)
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
        self.wind_on = on and bool(cfg.wind_enabled)
        self.current_on = on and bool(cfg.current_enabled)

        # Heading trig, one sin call: heading = sin(off + mult * psi) =
        # [cos psi, sin psi, -sin psi, cos psi, cos(bc-psi), sin(bc-psi),
        #  cos(bw-psi), sin(bw-psi), sin(2 bw - 2 psi)]   (bc, bw: current, wind direction)
        bc = math.radians(cfg.current_direction_deg)
        bw = math.radians(cfg.wind_direction_deg)
        h = _HALF_PI
        tile = lambda v: np.tile(np.asarray(v, dtype=float), (B, 1))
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
        slots = wave_slots(cfg)
        for grid, keep in grids:
            if np.any(keep & ~slots):          # cannot happen (see wave_slots)
                raise RuntimeError("wave component outside the precomputed slots")
        any_energy = any(np.any(keep) for _, keep in grids)
        n = int(slots.sum()) if (self.waves_on and any_energy and cfg.wave_scale > 0) else 0
        self.n_components = n
        if n == 0:
            return
        lay = lambda name: np.stack([getattr(g, name)[slots] for g, _ in grids])   # (B, n)
        w, beta, phi, k = lay("omega"), lay("beta"), lay("phase"), lay("k")
        za = np.stack([np.where(keep, g.amplitude, 0.0)[slots] for g, keep in grids])
        L, Bm, T = cfg.L, cfg.B, cfg.T
        Z = -np.expm1(-k * T) / k                         # int_{-T}^0 exp(k z) dz, m
        c0 = cfg.rho * cfg.g * za * Z * cfg.wave_scale    # N/m
        cb, sb = np.cos(beta), np.sin(beta)
        kb, kl = 0.5 * Bm * k, 0.5 * L * k
        st = lambda *rows: np.ascontiguousarray(np.stack(rows, axis=1))
        # [b, a] = K1 cos(psi) + K2 sin(psi),  b = k B/2 sin(beta - psi), a = k L/2 cos(beta - psi)
        self._K1 = st(kb * sb, kl * cb)
        self._K2 = st(-kb * cb, kl * sb)
        self._kc, self._ks, self._w, self._phi = k * cb, k * sb, w, phi
        self._cXY = st(-2.0 * c0 * Bm, -2.0 * c0 * L)      # X ~ sa sinc b, Y ~ sb sinc a
        self._cN = st(c0 * Bm * Bm, -c0 * L * L)          # N ~ B^2 sa sinc'b - L^2 sb sinc'a
        self._half3 = np.full((B, 3, n), _HALF_PI)
        z = lambda *shape: np.zeros((B,) + shape)
        self._wk = SimpleNamespace(
            ARG=z(6, n), R=z(6, n), SA=z(n), CA=z(n), T1=z(n), T1b=z(n), T2=z(2, n),
            ABS=z(2, n), IAB=z(2, n), XY=z(2, n), V=z(2, n), P=z(n), XA=z(2), dXY=z(2),
            tA=[0.0])

    @property
    def wave_components(self):
        """Tuple (one per vessel) of WaveComponents(omega, beta, amplitude, phase, k)."""
        return self._components

    def ramp(self, t):
        """Current ramp factor in [0, 1] at time t, s (same rule as the fast path)."""
        r = self._ramp
        return 1.0 if t >= r else (max(t, 0.0) / r if r > 0 else 0.0)

    # ------------------------------------------------------------------- evaluation
    def bind(self, X):
        """Fast evaluators for the state held in buffer X (B, >=3: columns x, y, psi).

        Returns a namespace of three allocation-free callables:
        ``direct(t)`` evaluates at time t and the current contents of X;
        ``relative(t)`` gives the same result (to rounding) but gets the wave phase terms
        sin th, cos th by rotating those of the last anchor, sin(thA + d) = sin thA cos d +
        cos thA sin d, with the small increment d = w (t - tA) - k . (r - rA): th is large
        (w t) and libm sin is 2-3x slower there on unpredictable data (batches). a and b are
        not rotated: sinc'(b) needs sin b to relative accuracy as b -> 0.
        ``anchor(t)`` stores the last evaluation as the anchor.
        Outputs go to the shared buffers ``wave``, ``wind`` (views of ``force``), ``nu_c``
        and ``heading``; ``tau`` (wave + wind) is filled by ``evaluate`` only.
        """
        B = self.batch
        if X.ndim != 2 or X.shape[0] != B or X.shape[1] < 3:
            raise ValueError(f"bind needs a ({B}, >=3) buffer, got {X.shape}")
        H, WIND, WAVE, NUC = self.heading, self.wind, self.wave, self.nu_c
        HM, HO, WC = self._h_mult, self._h_off, self._wind_coef
        H46, H69, NUC01, XY = H[:, 4:6], H[:, 6:9], NUC[:, 0:2], X[:, 0:2]
        if B == 1:      # 0-d views act as fast scalars
            psi, x, y = X[0, 2, ...], X[0, 0, ...], X[0, 1, ...]
            cpsi, spsi = H[0, 0, ...], H[0, 1, ...]
        else:
            psi, x, y = X[:, 2:3], X[:, 0:1], X[:, 1:2]
            cpsi, spsi = H[:, 0:1, None], H[:, 1:2, None]
        current_on, vc, ramp_s = self.current_on, self._vc, self._ramp
        multiply, add, subtract, sin = np.multiply, np.add, np.subtract, np.sin

        def heading(t):
            multiply(HM, psi, H)
            add(H, HO, H)
            sin(H, H)
            if current_on:
                ramp = 1.0 if t >= ramp_s else (max(t, 0.0) / ramp_s if ramp_s > 0 else 0.0)
                multiply(H46, vc * ramp, NUC01)
            multiply(H69, WC, WIND)

        if self.n_components == 0:
            return SimpleNamespace(direct=heading, relative=heading, anchor=lambda t: None)

        K1, K2, KC, KS, W, PHI = self._K1, self._K2, self._kc, self._ks, self._w, self._phi
        CXY, CN, HALF3 = self._cXY, self._cN, self._half3
        wk = self._wk
        ARG, R, SA, CA = wk.ARG, wk.R, wk.SA, wk.CA
        AB, A2, ARG03, ARG36 = ARG[:, 0:2], ARG[:, 2], ARG[:, 0:3], ARG[:, 3:6]
        R0, R1, RS, R3, R4, RC = (R[:, i] for i in range(6))
        RSb, RCb = R[:, 2:3], R[:, 5:6]
        T1, T1b, T2, ABS, IAB, XYt, V, P = (wk.T1, wk.T1b, wk.T2, wk.ABS, wk.IAB, wk.XY, wk.V,
                                             wk.P)
        Pb, V0, V1 = P[:, None, :], V[:, 0], V[:, 1]
        n2 = 2 * self.n_components
        V2n, T2n = V.reshape(B, n2), T2.reshape(B, n2)
        WAVE01, WAVE2 = WAVE[:, 0:2], WAVE[:, 2]
        XA, dXY, tA = wk.XA, wk.dXY, wk.tA
        dx, dy = (dXY[0, 0, ...], dXY[0, 1, ...]) if B == 1 else (dXY[:, 0:1], dXY[:, 1:2])
        minimum_reduce, reciprocal, vecdot = np.minimum.reduce, np.reciprocal, np.vecdot

        def transfer():
            # XY = [sa sinc(b), sb sinc(a)], V = [sa sinc'(b), sb sinc'(a)], sinc' = (cos - sinc)/x
            reciprocal(AB, IAB)
            multiply(R0, R1, P)
            multiply(IAB, Pb, XYt)
            multiply(R1, R3, V0)
            multiply(R0, R4, V1)
            subtract(V, XYt, V)
            multiply(V, IAB, V)

        def fix_small():
            idx = np.nonzero(ABS < _SMALL)
            xs = AB[idx]
            partner = R[idx[0], 1 - idx[1], idx[2]]        # sa (row 1) for b, sb (row 0) for a
            x2 = xs * xs
            XYt[idx] = partner * (1.0 - x2 / 6.0 + x2 * x2 / 120.0)
            V[idx] = partner * (xs * (-1.0 / 3.0 + x2 / 30.0))

        def loads():
            # R = [sb, sa, sin th, cb, ca, cos th] and AB = [b, a] are set
            np.abs(AB, ABS)
            if minimum_reduce(ABS, None) < _SMALL:
                with np.errstate(divide="ignore", invalid="ignore"):
                    transfer()
                fix_small()
            else:
                transfer()
            # X, Y = sum [cX sa sinc(b), cY sb sinc(a)] sin th,
            # N = sum (cNB sa sinc'(b) + cNL sb sinc'(a)) cos th
            multiply(CXY, RSb, T2)
            vecdot(XYt, T2, out=WAVE01)
            multiply(CN, RCb, T2)
            vecdot(V2n, T2n, out=WAVE2)

        def direct(t):
            heading(t)
            # b = k B/2 sin(beta - psi), a = k L/2 cos(beta - psi)
            multiply(K1, cpsi, AB)
            multiply(K2, spsi, T2)
            add(AB, T2, AB)
            # th = w t + phi - k (x cos beta + y sin beta)
            multiply(KC, x, A2)
            multiply(KS, y, T1)
            add(A2, T1, A2)
            multiply(W, t, T1)
            subtract(T1, A2, A2)
            add(A2, PHI, A2)
            add(ARG03, HALF3, ARG36)
            sin(ARG, R)
            loads()

        def relative(t):
            heading(t)
            multiply(K1, cpsi, AB)
            multiply(K2, spsi, T2)
            add(AB, T2, AB)
            subtract(XY, XA, dXY)                       # change of x, y since the anchor
            multiply(KC, dx, A2)                        # increment d of th
            multiply(KS, dy, T1)
            add(A2, T1, A2)
            multiply(W, t - tA[0], T1)
            subtract(T1, A2, A2)
            add(ARG03, HALF3, ARG36)
            sin(ARG, R)                                 # [sb, sa, sin d, cb, ca, cos d]
            multiply(SA, RC, T1)                        # sin th = sA cos d + cA sin d
            multiply(CA, RS, T1b)
            multiply(CA, RC, RC)                        # cos th = cA cos d - sA sin d
            multiply(SA, RS, RS)
            subtract(RC, RS, RC)
            add(T1, T1b, RS)
            loads()

        def anchor(t):
            np.copyto(SA, RS)
            np.copyto(CA, RC)
            np.copyto(XA, XY)
            tA[0] = t

        return SimpleNamespace(direct=direct, relative=relative, anchor=anchor)

    # ------------------------------------------------------------------ public API
    def evaluate(self, t, eta):
        """Evaluate at time t (s) and eta (3,) or (B, 3); returns the shared buffers
        (tau, wave, wind, nu_c), each (B, 3), overwritten by the next call."""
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
        v = self._vc * self.ramp(float(t))
        out = np.zeros((self.batch, 3))
        # same expressions as the fast path, so the two agree bit for bit
        out[:, 0] = np.sin(-1.0 * psi + (bc + _HALF_PI)) * v
        out[:, 1] = np.sin(-1.0 * psi + bc) * v
        return out
