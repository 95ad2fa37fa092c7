"""Position (DGNSS) and heading (gyrocompass) sensors: noise, bias, rates, dropouts (numpy only).

``SensorModel(figures, seeds, faults, dt).measure(k, eta)`` returns the measurements of
state step k for B = len(seeds) vessels from their true pose eta (B, 3) as plant_node
publishes it (x m, y m north/east, psi rad wrapped to (-pi, pi]):

- DGNSS: x, y (m, NED) = truth + bias + white, at the steps k with k % n_gnss == 0
  (n_gnss = 1 / (gnss.rate_hz dt)); gyrocompass: psi = wrap(truth + bias + white), at
  k % n_gyro == 0. Error figures: dps_common.sensing.SensorFigures.
- A sensor in a dropout (a ``sensor: gnss|gyro, mode: dropout`` fault of dps_common.faults
  active at t_k) gives no measurement; its ``*_dropout`` flag is set for every step of the
  window, sampled or not.
- Where a sensor gives no measurement its values are NaN and ``*_valid`` is False.

Random numbers: vessel b draws from ``numpy.random.default_rng([seed_b, 3])`` (stream 3;
stream 1 is the waves, 2 the model uncertainty): first its three initial biases (the
stationary distribution), then six standard normals per step k = 0, 1, 2, ... in order:
white x, y, psi at step k, then the bias increments from k-1 to k (unused at k = 0). The
draws of a step do not depend on rates, dropouts or the batch, so a dropout or another rate
changes nothing else of a run, and every step's numbers are fixed by (seed, k).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from dps_common import faults as faults_mod
from dps_common import stamps
from dps_common.jit import kernel_array
from dps_common.marine import DEFAULT_DT
from dps_common.sensing import SENSORS, SensorFigures, gauss_markov_phi

from . import sensor_kernels as sk
from .environment import normalize_seeds

__all__ = ["SENSOR_STREAM", "Measurement", "SensorModel", "dropout_windows"]

SENSOR_STREAM = 3
#: steps of normals drawn at once (the stream is the same as drawing them one step at a time)
_BLOCK = 1024


class Measurement(NamedTuple):
    """Measurements of one step for B vessels (NaN where a sensor gives none)."""

    step: int
    gnss_valid: bool
    gnss_dropout: bool
    position: np.ndarray     # (B, 2) x, y m NED
    gyro_valid: bool
    gyro_dropout: bool
    heading: np.ndarray      # (B,) psi rad, wrapped to (-pi, pi]
    gnss_std: float          # receiver accuracy figure per axis (white and bias), m
    gyro_std: float          # heading accuracy figure (white and bias), rad


def dropout_windows(faults, sensor):
    """Return [(time_s, until_s or inf)]: the dropouts of one sensor in a fault list."""
    return [(f.time_s, np.inf if f.until_s is None else f.until_s)
            for f in faults_mod.sensor_faults(faults, sensor) if f.mode == "dropout"]


class SensorModel:
    """The DGNSS and gyrocompass of B vessels (see the module docstring)."""

    def __init__(self, figures: SensorFigures | None = None, seeds=(0,), faults=(),
                 dt=DEFAULT_DT):
        """Check the figures, rates and faults; draw the initial biases.

        ``faults``: dps_common.faults.Fault entries (thruster ones are ignored); a sensor
        fault naming a sensor other than gnss or gyro is a one-line ValueError.
        """
        self.figures = fig = SensorFigures() if figures is None else figures
        fig.validate()
        self.dt = float(dt)
        self.seeds = normalize_seeds(seeds)
        B = self.batch = len(self.seeds)
        periods = fig.periods(self.dt)
        self.n_gnss, self.n_gyro = periods["gnss"], periods["gyro"]
        faults = tuple(faults or ())
        faults_mod.check_targets(faults, sensors=SENSORS)
        self.faults = faults
        self.windows = {s: dropout_windows(faults, s) for s in SENSORS}
        white = np.array(fig.white_std(), dtype=float)
        sigma = np.array(fig.bias_std(), dtype=float)
        pairs = [gauss_markov_phi(self.dt, T) for T in fig.bias_time()]
        #: the kernel's figures: white std, bias factor phi and drive per coordinate
        self.SP = np.concatenate([white, [p for p, _ in pairs],
                                  np.array([q for _, q in pairs]) * sigma])
        self._rngs = [np.random.default_rng([s, SENSOR_STREAM]) for s in self.seeds]
        self.bias = np.stack([r.standard_normal(3) for r in self._rngs]) * sigma   # (B, 3)
        self._block = np.empty((B, 0, 6))
        self._block_start = 0
        self.k = -1                   # last step measured
        self.gnss_std = fig.gnss.total_std
        self.gyro_std = fig.gyro.total_std

    def _normals(self, k):
        """Return the six normals of step k, (B, 6), from the block that holds it."""
        i = k - self._block_start
        if i >= self._block.shape[1]:
            self._block_start = k
            self._block = np.stack([r.standard_normal((_BLOCK, 6)) for r in self._rngs])
            i = 0
        return self._block[:, i]

    def in_dropout(self, sensor, k):
        """Return True when ``sensor`` is in a dropout at step k (time k dt)."""
        t = stamps.step_time(k, self.dt)
        return any(a <= t < b for a, b in self.windows[sensor])

    def flags(self, k):
        """(gnss_ok, gnss_dropout, gyro_ok, gyro_dropout) of step k: sampled and not out."""
        gnss_drop, gyro_drop = self.in_dropout("gnss", k), self.in_dropout("gyro", k)
        return (k % self.n_gnss == 0 and not gnss_drop, gnss_drop,
                k % self.n_gyro == 0 and not gyro_drop, gyro_drop)

    def flag_arrays(self, n):
        """Return flags() of steps 0 .. n-1 as four (n,) bool arrays (the rule, vectorised)."""
        k = np.arange(n)
        t = stamps.step_times(k, self.dt)
        out = []
        for sensor, period in (("gnss", self.n_gnss), ("gyro", self.n_gyro)):
            drop = np.zeros(n, dtype=bool)
            for a, b in self.windows[sensor]:
                drop |= (a <= t) & (t < b)
            out += [(k % period == 0) & ~drop, drop]
        return tuple(out)

    def normals(self, k):
        """Return the six standard normals of step k for every vessel, (B, 6), in stream order."""
        return self._normals(k)

    def measure(self, k, eta):
        """Measurements of step k (> the last one measured) from the true pose eta (B, 3).

        Steps skipped since the last call advance the biases with their own draws.
        """
        k = int(k)
        if k <= self.k:
            raise ValueError(f"sensors: step {k} after step {self.k}; steps must increase")
        eta = kernel_array(np.asarray(eta, dtype=float).reshape(self.batch, 3))
        for j in range(self.k + 1, k):
            z = self._normals(j)
            for b in range(self.batch):
                if j > 0:
                    sk.advance_bias(self.bias[b], z[b], self.SP)
        self.k = k
        z = kernel_array(self._normals(k))
        gnss_ok, gnss_drop, gyro_ok, gyro_drop = self.flags(k)
        out = np.empty((self.batch, 3))
        for b in range(self.batch):
            sk.measure(k, eta[b], z[b], self.bias[b], self.SP, gnss_ok, gyro_ok, out[b])
        return Measurement(k, bool(gnss_ok), bool(gnss_drop), out[:, 0:2].copy(),
                           bool(gyro_ok), bool(gyro_drop), out[:, 2].copy(), self.gnss_std,
                           self.gyro_std)
