"""Wave-filtering DP observer: an extended Kalman filter with a wave model (numpy only).

Pure core: numpy only (no rclpy, no dps_sim). One ``WaveFilterEKF`` estimates B vessels.
It is the DP observer of Fossen (Handbook of Marine Craft Hydrodynamics and Motion Control,
2011, sections 11.3-11.4; Fossen and Strand 1999 for the same process model), as an
extended Kalman filter. Frames: eta earth NED (x m, y m, psi rad), nu body FSD (u, v m/s,
r rad/s), tau body (N, N, N*m). State (18):

    x = [xi1 (3), xi2 (3), eta (3), b (3), nu (3), beta (3)]
    xi1_dot = xi2,  xi2_dot = -w0^2 xi1 - 2 lambda w0 xi2 + Kw w   (wave motion eta_w = xi2)
    eta_dot = J(psi) nu,  M nu_dot = tau - D nu + J(psi)^T b + wf   (low-frequency motion)
    b_dot = -b / Tb + wb,  beta_dot = -beta / Tbeta + wbeta   (earth-frame load, sensor bias)
    y = eta + xi2 + beta + v                      DGNSS x, y; gyrocompass psi

``update(k, meas, tau_prev)`` predicts from step k-1 to k and corrects with each measured
coordinate (scalar updates); without a measurement it dead-reckons on the model. Outputs:
the LF estimate (eta_hat, nu_hat), eta_w, nu_w, the bias b and standard deviations.
Tuning (``ObserverConfig``: w0, lambda, Kw from the sea state, Tb, the noise levels) and
why an EKF rather than the passive observer: docs/observer.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from dps_common import schema
from dps_common.jit import kernel_array
from dps_common.marine import DEFAULT_DT, DOFS, check_spd
from dps_common.schema import setting
from dps_common.sensing import SensorFigures
from dps_common.vessel import default_vessel

from dps_control import observer_kernels as ok

__all__ = ["ObserverConfig", "Estimate", "WaveFilterEKF", "N_STATES", "IXI1", "IXI2",
           "IETA", "IB", "INU", "IBETA", "wave_gain"]

N_STATES = 18
IXI1, IXI2, IETA, IB, INU, IBETA = (slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12),
                                    slice(12, 15), slice(15, 18))


@dataclass
class ObserverConfig:
    """Settings of the wave-filtering observer (design in docs/observer.md).

    Angles in the settings are degrees (and deg/s); the filter works in radians.
    """

    wave_frequency: tuple = setting((0.8976, 0.8976, 0.8976), "peak frequency w0 of the "
                                    "wave model per coordinate (Table 2: wp)", "rad/s",
                                    above=0.0, max=10.0, elements=("x", "y", "psi"))
    wave_damping: tuple = setting((0.1, 0.1, 0.1), "relative damping lambda of the wave "
                                  "model (Table 2: 0.1)", above=0.0, max=1.0,
                                  elements=("x", "y", "psi"))
    wave_motion_std: tuple = setting((0.038, 0.026, 0.084), "std of the first-order wave "
                                     "motion, earth frame (dps_sim.seastate.wave_motion_std"
                                     " of the Table 2 sea at psi = 20 deg)", "m, m, deg",
                                     min=0.0, max=100.0, elements=("x", "y", "psi"))
    bias_time_s: tuple = setting((1000.0, 1000.0, 1000.0), "time constant Tb of the bias "
                                 "model (Fossen and Strand 1999)", "s", above=0.0,
                                 max=1.0e7, elements=("x", "y", "psi"))
    bias_std: tuple = setting((1.0e5, 5.4e5, 8.8e6), "initial std of the bias estimate, "
                              "earth frame (the vessel's damping times a 2 m/s current)",
                              "N, N, N*m", above=0.0, max=1.0e12,
                              elements=("x", "y", "psi"))
    bias_noise: tuple = setting((3.2e2, 1.7e3, 2.8e4), "drive of the bias model, square "
                                "root of its spectral density (0.1 bias_std / sqrt(Tb): the "
                                "drive alone moves the bias by a tenth of its range over Tb)",
                                "N/sqrt(s), N/sqrt(s), N*m/sqrt(s)", min=0.0, max=1.0e12,
                                elements=("x", "y", "psi"))
    force_noise: tuple = setting((4.5e3, 4.5e3, 7.3e3), "unmodelled force on the LF model, "
                                 "square root of its spectral density (0.002 tau_max "
                                 "sqrt(s))", "N sqrt(s), N sqrt(s), N*m sqrt(s)", min=0.0,
                                 max=1.0e12, elements=DOFS)
    initial_from_measurement: bool = setting(True, "start eta at the first measurement "
                                             "(coordinates without one: initial_eta)")
    initial_eta: tuple = setting((0.0, 0.0, 0.0), "initial estimate of eta where not "
                                 "measured at the start (or always, see above)",
                                 "m, m, deg", min=-1.0e7, max=1.0e7,
                                 elements=("x", "y", "psi"))
    initial_std: tuple = setting((10.0, 10.0, 10.0), "std of an initial eta not taken from "
                                 "a measurement", "m, m, deg", above=0.0, max=1.0e7,
                                 elements=("x", "y", "psi"))
    initial_nu_std: tuple = setting((0.5, 0.5, 0.5), "std of the initial velocity "
                                    "estimate (zero)", "m/s, m/s, deg/s", above=0.0,
                                    max=1.0e3, elements=DOFS)

    def validate(self):
        """Raise SettingError (one line) on a bad setting; return self."""
        return schema.validate(self)


def wave_gain(sigma_w, w0, lam):
    """Kw of the wave model whose stationary xi2 has the std sigma_w: sigma_w sqrt(4 lam w0)."""
    return np.asarray(sigma_w, dtype=float) * np.sqrt(4.0 * np.asarray(lam) * np.asarray(w0))


class Estimate(NamedTuple):
    """What the observer gives for one step, all (B, 3) (std: standard deviations)."""

    eta: np.ndarray        # LF pose, psi wrapped to (-pi, pi]  (m, m, rad)
    nu: np.ndarray         # LF velocity, body (m/s, m/s, rad/s)
    eta_wave: np.ndarray   # wave-frequency motion, earth (m, m, rad)
    nu_wave: np.ndarray    # its velocity, body (m/s, m/s, rad/s)
    bias: np.ndarray       # slowly varying load, earth (N, N, N*m)
    eta_std: np.ndarray    # std of the error of eta + eta_wave (the total pose estimate)
    nu_std: np.ndarray     # std of the error of nu (LF)
    innovation: np.ndarray  # y - y_hat before the correction (NaN where not measured)


class WaveFilterEKF:
    """The observer for B vessels (see the module docstring); nominal M, D (3, 3)."""

    def __init__(self, config: ObserverConfig | None = None,
                 sensors: SensorFigures | None = None, M=None, D=None, dt=DEFAULT_DT,
                 batch=1):
        """Check the settings and the model; the filter starts at the first update."""
        self.config = cfg = ObserverConfig() if config is None else config
        cfg.validate()
        self.sensors = fig = SensorFigures() if sensors is None else sensors
        fig.validate()
        self.M = check_spd(default_vessel().M if M is None else M, "observer M")
        self.D = np.array(default_vessel().D if D is None else D, dtype=float)
        if self.D.shape != (3, 3) or not np.all(np.isfinite(self.D)):
            raise ValueError(f"observer D must be a finite 3x3 matrix, got {self.D.tolist()}")
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"observer dt = {dt!r}: must be > 0 s")
        self.dt = float(dt)
        self.batch = int(batch)
        self.Minv = np.linalg.inv(self.M)
        self._MinvD = self.Minv @ self.D
        deg = np.array([1.0, 1.0, math.pi / 180.0])
        self.w0 = np.array(cfg.wave_frequency, dtype=float)
        self.lam = np.array(cfg.wave_damping, dtype=float)
        self.sigma_w = np.array(cfg.wave_motion_std, dtype=float) * deg
        self.Tb = np.array(cfg.bias_time_s, dtype=float)
        self.sigma_b = np.array(cfg.bias_std, dtype=float)
        self.q_b = np.array(cfg.bias_noise, dtype=float)
        self.Tbeta = np.array(fig.bias_time(), dtype=float)
        self.sigma_beta = np.array(fig.bias_std(), dtype=float)
        self.r = np.array(fig.white_std(), dtype=float) ** 2
        if np.any(self.r <= 0):
            raise ValueError("observer: the sensors' white noise must be > 0 (gnss."
                             "white_std_m, gyro.white_std_deg) for the filter's weights")
        self.Kw = wave_gain(self.sigma_w, self.w0, self.lam)
        self._F0 = self._linear_part()
        self.Qc = self._process_noise()
        # the kernels' data (dps_control.observer_kernels)
        self.Fc = self._linear_matrix()
        self.Qh = (0.5 * self.dt) * self.Qc
        self.OV = self._settings_vector()
        self.x = None
        self.P = None
        self.k = None       # last step estimated
        self._work = np.zeros((ok.WORK, N_STATES, N_STATES))
        self._out = np.zeros((8, 3))

    # ------------------------------------------------------------------------ model
    def _linear_part(self):
        """Jacobian entries that do not depend on the state (18, 18)."""
        F = np.zeros((N_STATES, N_STATES))
        for i in range(3):
            F[i, 3 + i] = 1.0
            F[3 + i, i] = -self.w0[i] ** 2
            F[3 + i, 3 + i] = -2.0 * self.lam[i] * self.w0[i]
            F[9 + i, 9 + i] = -1.0 / self.Tb[i]
            F[15 + i, 15 + i] = -1.0 / self.Tbeta[i]
        F[INU, INU] = -self._MinvD
        return F

    def _process_noise(self):
        """Continuous process-noise spectral density Qc (18, 18)."""
        Q = np.zeros((N_STATES, N_STATES))
        for i in range(3):
            Q[3 + i, 3 + i] = self.Kw[i] ** 2
            Q[9 + i, 9 + i] = self.q_b[i] ** 2
            Q[15 + i, 15 + i] = 2.0 * self.sigma_beta[i] ** 2 / self.Tbeta[i]
        qf = np.diag(np.array(self.config.force_noise, dtype=float) ** 2)
        Q[INU, INU] = self.Minv @ qf @ self.Minv.T
        return Q

    def _linear_matrix(self):
        """L (18, 18): the part of x_dot that is linear in x with constant coefficients.

        Everything but J(psi) nu (eta_dot x, y) and the rotated bias J(psi)^T b in nu_dot
        (x, y components); the yaw rows are linear (r, b_N).
        """
        L = self._F0.copy()
        L[8, 14] = 1.0                                # psi_dot = r
        L[INU, 11] = self.Minv[:, 2]                  # M^-1 [0, 0, b_N]
        return L

    def _settings_vector(self):
        """Lay out the kernels' OV: variances, wave coefficients, initial mean and covariance."""
        cfg = self.config
        deg = np.array([1.0, 1.0, math.pi / 180.0])
        OV = np.zeros(ok.OV_SIZE)
        OV[ok.OV_R:ok.OV_R + 3] = self.r
        OV[ok.OV_WA:ok.OV_WA + 3] = -(self.w0 ** 2)
        OV[ok.OV_WB:ok.OV_WB + 3] = -2.0 * self.lam * self.w0
        OV[ok.OV_ETA0:ok.OV_ETA0 + 3] = np.array(cfg.initial_eta, dtype=float) * deg
        OV[ok.OV_VAR0:ok.OV_VAR0 + 3] = (np.array(cfg.initial_std, dtype=float) * deg) ** 2
        OV[ok.OV_VARM:ok.OV_VARM + 3] = self.r + self.sigma_beta ** 2
        nu_std = np.array(cfg.initial_nu_std, dtype=float) * deg
        OV[ok.OV_DIAG:ok.OV_DIAG + N_STATES] = np.concatenate((
            self.sigma_w ** 2 / self.w0 ** 2, self.sigma_w ** 2, OV[ok.OV_VAR0:ok.OV_VAR0 + 3],
            self.sigma_b ** 2, nu_std ** 2, self.sigma_beta ** 2))
        OV[ok.OV_FROM] = bool(cfg.initial_from_measurement)
        return OV

    # ------------------------------------------------------------------------ steps
    def update(self, k, meas, tau_prev):
        """Estimate of step k from its measurements and the thrust of step k-1 (B, 3).

        ``meas``: dps_sim.sensors.Measurement-like (gnss_valid, position (B, 2), gyro_valid,
        heading (B,)); the first call starts the filter (no thrust needed). Steps skipped
        since the last call are predicted with tau_prev held.
        """
        k = int(k)
        B = self.batch
        first = self.x is None
        steps = 0
        if first:
            self.x, self.P = np.zeros((B, N_STATES)), np.zeros((B, N_STATES, N_STATES))
            tau = np.zeros((B, 3))
        else:
            if k <= self.k:
                raise ValueError(f"observer: step {k} after step {self.k}; steps must "
                                 f"increase")
            steps = k - self.k
            tau = kernel_array(np.asarray(tau_prev, dtype=float).reshape(B, 3))
        y = np.full((B, 3), np.nan)
        gnss, gyro = bool(meas.gnss_valid), bool(meas.gyro_valid)
        if gnss:
            y[:, 0:2] = np.asarray(meas.position, dtype=float).reshape(B, 2)
        if gyro:
            y[:, 2] = np.asarray(meas.heading, dtype=float).reshape(B)
        est = np.empty((B, 8, 3))
        for b in range(B):
            ok.update(first, steps, self.x[b], self.P[b], tau[b], gnss, gyro, y[b], self.Fc,
                      self.Minv, self.Qh, self.OV, self.dt, self._work, est[b])
        self.k = k
        return Estimate(*(est[:, i].copy() for i in range(8)))

    def estimate(self):
        """Return the current estimate (Estimate; innovation NaN)."""
        est = np.empty((self.batch, 8, 3))
        nan = np.full(3, np.nan)
        for b in range(self.batch):
            ok.estimate(self.x[b], self.P[b], self.OV, nan, est[b])
        return Estimate(*(est[:, i].copy() for i in range(8)))
