"""Design figures of a sea state: observer wave-model figures and the mean load (numpy only).

``wave_motion_std(config, M, D, psi)``: the expected standard deviation of the first-order
(wave-frequency) motion of the vessel per DOF (x m, y m, psi rad), from the wave spectrum
and spreading of an EnvironmentConfig, the same Froude-Krylov box loads the plant applies
(spec section 3) and the vessel's open-loop response (-w^2 M + j w D)^-1: a wave-filtering
DP system does not react at wave frequency, so the motion it filters is the uncontrolled
one. The integral over frequency and direction is evaluated on a fine grid:

    sigma_i^2 = int int S(w) D(mu) |[J(psi) (-w^2 M + j w D)^-1 F(w, beta - psi)]_i|^2 dw dmu

with F the complex load per metre of wave amplitude (X, Y in phase with sin(theta), N with
cos(theta), hence j N), body frame, rotated to earth (NED) x, y by the heading psi.
The observer's wave-model intensity follows from it (dps_control.observer).

``mean_load(config, eta, D)``: the mean environmental load on a vessel held at eta (current
at full strength plus the mean wind), which case 3 chooses its worst failure against. This is a
design calculation, not a measurement: tests/test_observer.py compares it with the
wave-frequency motion the plant produces.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from dps_common.marine import rotation
from dps_common.vessel import default_vessel

from .environment import Environment, EnvironmentConfig, _spreading, pm_spectrum, sinc, sinc_prime

__all__ = ["wave_load_transfer", "wave_motion_std", "mean_load"]


def wave_load_transfer(cfg: EnvironmentConfig, omega, rel_angle):
    """Complex first-order load per metre of wave amplitude, (..., 3) body frame.

    ``omega`` rad/s and ``rel_angle`` = beta - psi rad broadcast together; X, Y in N/m,
    N in N*m/m; the phasor of sin(theta) is 1, of cos(theta) j (spec section 3 formulas).
    """
    omega = np.asarray(omega, dtype=float)
    rel = np.asarray(rel_angle, dtype=float)
    k = omega * omega / cfg.g
    Z = -np.expm1(-k * cfg.T) / k
    a = k * np.cos(rel) * cfg.L / 2.0
    b = k * np.sin(rel) * cfg.B / 2.0
    c0 = cfg.rho * cfg.g * Z * cfg.wave_scale
    X = -2.0 * c0 * cfg.B * sinc(b) * np.sin(a)
    Y = -2.0 * c0 * cfg.L * sinc(a) * np.sin(b)
    N = c0 * (cfg.B ** 2 * np.sin(a) * sinc_prime(b) - cfg.L ** 2 * np.sin(b) * sinc_prime(a))
    return np.stack([X + 0j, Y + 0j, 1j * N], axis=-1)


def wave_motion_std(cfg: EnvironmentConfig | None = None, M=None, D=None, psi=0.0,
                    n_omega=2000):
    """Return the expected std of the open-loop wave-frequency motion (x, y m, psi rad).

    ``cfg``: the sea (default: spec section 3, Table 2); ``M``, ``D``: the vessel (default
    the suite's, dps_common.vessel); ``psi``: heading, rad. Frequencies on [freq_min_factor,
    freq_max_factor] * wp as the plant draws them, directions the plant's spreading bins.
    """
    cfg = EnvironmentConfig() if cfg is None else cfg
    cfg.validate()
    M = np.array(default_vessel().M if M is None else M, dtype=float)
    D = np.array(default_vessel().D if D is None else D, dtype=float)
    if not (cfg.enabled and cfg.waves_enabled) or cfg.hs == 0.0:
        return np.zeros(3)
    lo, hi = cfg.freq_min_factor * cfg.wp, cfg.freq_max_factor * cfg.wp
    dw = (hi - lo) / n_omega
    w = lo + dw * (np.arange(n_omega) + 0.5)
    spread, mu, dmu = _spreading(cfg)
    beta = math.radians(cfg.wave_direction_deg) + mu
    F = wave_load_transfer(cfg, w[:, None], beta[None, :] - psi)        # (nw, nd, 3)
    H = np.linalg.inv(-(w ** 2)[:, None, None] * M + 1j * w[:, None, None] * D)  # (nw,3,3)
    body = np.einsum("wij,wdj->wdi", H, F)
    earth = np.einsum("ij,wdj->wdi", rotation(psi), body)
    weight = pm_spectrum(w, cfg.hs, cfg.wp)[:, None] * spread[None, :] * dw * dmu
    # a component of amplitude a moves as Re(a H F e^(j th)); its variance is a^2 |.|^2 / 2,
    # and a^2 = 2 S D dw dmu
    var = np.sum(weight[:, :, None] * np.abs(earth) ** 2, axis=(0, 1))
    return np.sqrt(var)


def mean_load(environment, eta, D=None):
    """Mean environmental load (N, N, N*m, body) on a vessel held at eta (m, m, rad).

    Current at full strength (after its ramp) on the hull D (D nu_c; default: the suite's
    vessel) plus the mean wind of the model (dps_sim.environment); first-order waves have
    zero mean. The mean wave drift (``wave_drift_enabled``, off in the paper's seas and case
    3) is not included: the worst failure is chosen on wind and current (DP capability
    Level 1 adds the drift).
    """
    cfg = replace(environment, waves_enabled=False)
    env = Environment(cfg, [0])
    t = max(cfg.current_ramp_s, 0.0) + 1.0
    eta = np.asarray(eta, dtype=float)
    _, wind = env.loads(t, eta)
    nu_c = env.current_velocity(t, eta[2])[0] if cfg.enabled and cfg.current_enabled else \
        np.zeros(3)
    D = default_vessel().D if D is None else np.asarray(D, dtype=float)
    return wind[0] + D @ nu_c
