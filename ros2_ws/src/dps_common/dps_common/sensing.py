"""Figures of the position and heading sensors: the one place for them (pure: no rclpy).

The sensor simulation (``dps_sim.sensors``) draws its measurements from these figures, and
the wave-filtering observer (``dps_control.observer``) weighs the measurements with the
same figures, as a DP system's observer is set up from the sensors' data sheets. Both
read them from the same schema fields (ROS parameters ``gnss.*`` and ``gyro.*``).

Error model of each measured coordinate (x and y of the DGNSS in m, psi of the gyrocompass
in rad; earth frame NED): ``measurement = truth + bias + white``, white ~ N(0, white_std^2)
independent per sample, bias a first-order Gauss-Markov process with stationary standard
deviation ``bias_std`` and correlation time ``bias_time_s``, discretised exactly at the
step dt: ``b_k = exp(-dt/T) b_k-1 + bias_std sqrt(1 - exp(-2 dt/T)) n_k``.

Defaults: DGNSS 1 Hz, white 0.02 m, bias 0.035 m over 300 s (the decimetre class, 0.1 m
horizontal at 95 %, of a DP DGNSS with a precise correction service); gyrocompass 10 Hz,
white 0.1 deg, bias 0.25 deg over 1200 s (IMO A.424(XI), ISO 8728). Sources and reasoning:
docs/observer.md, "Sensors".
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from dps_common import schema
from dps_common.schema import group, setting

__all__ = ["SENSORS", "GnssFigures", "GyroFigures", "SensorFigures", "gauss_markov_phi",
           "sample_period_steps"]

#: Sensor names (dps_common.faults ``sensor:``) in the order of their measured coordinates.
SENSORS = ("gnss", "gyro")


@dataclass
class GnssFigures:
    """Position reference (DGNSS): rate and error figures per horizontal axis (x, y NED)."""

    rate_hz: float = setting(1.0, "fix rate; 1 / (rate dt) must be a whole number of steps",
                             "Hz", above=0.0, max=1000.0)
    white_std_m: float = setting(0.02, "white noise per axis (x north, y east)", "m",
                                 min=0.0, max=100.0)
    bias_std_m: float = setting(0.035, "Gauss-Markov bias per axis, stationary std", "m",
                                min=0.0, max=100.0)
    bias_time_s: float = setting(300.0, "Gauss-Markov bias correlation time", "s",
                                 above=0.0, max=1.0e7)

    @property
    def total_std(self):
        """Standard deviation per axis of one fix (white and bias together), m."""
        return math.hypot(self.white_std_m, self.bias_std_m)


@dataclass
class GyroFigures:
    """Heading reference (gyrocompass): rate and error figures of psi."""

    rate_hz: float = setting(10.0, "heading rate; 1 / (rate dt) must be a whole number of "
                             "steps", "Hz", above=0.0, max=1000.0)
    white_std_deg: float = setting(0.1, "white noise of the heading", "deg", min=0.0,
                                   max=90.0)
    bias_std_deg: float = setting(0.25, "Gauss-Markov bias of the heading, stationary std",
                                  "deg", min=0.0, max=90.0)
    bias_time_s: float = setting(1200.0, "Gauss-Markov bias correlation time", "s",
                                 above=0.0, max=1.0e7)

    @property
    def total_std(self):
        """Standard deviation of one heading (white and bias together), rad."""
        return math.radians(math.hypot(self.white_std_deg, self.bias_std_deg))


@dataclass
class SensorFigures:
    """Figures of the DGNSS (``gnss.*``) and the gyrocompass (``gyro.*``)."""

    gnss: GnssFigures = group(GnssFigures, "DGNSS position reference (x, y, NED)")
    gyro: GyroFigures = group(GyroFigures, "gyrocompass heading reference (psi)")

    def validate(self):
        """Raise SettingError (one line) on a bad setting; return self."""
        return schema.validate(self)

    def white_std(self):
        """White-noise std of the measured coordinates (x m, y m, psi rad)."""
        return (self.gnss.white_std_m, self.gnss.white_std_m,
                math.radians(self.gyro.white_std_deg))

    def bias_std(self):
        """Gauss-Markov bias std of the measured coordinates (x m, y m, psi rad)."""
        return (self.gnss.bias_std_m, self.gnss.bias_std_m,
                math.radians(self.gyro.bias_std_deg))

    def bias_time(self):
        """Gauss-Markov correlation times of the measured coordinates (s)."""
        return (self.gnss.bias_time_s, self.gnss.bias_time_s, self.gyro.bias_time_s)

    def periods(self, dt):
        """Sample periods in steps of dt: {'gnss': n, 'gyro': n} (ValueError if not whole)."""
        return {"gnss": sample_period_steps("gnss.rate_hz", self.gnss.rate_hz, dt),
                "gyro": sample_period_steps("gyro.rate_hz", self.gyro.rate_hz, dt)}


def sample_period_steps(name, rate_hz, dt):
    """Return the steps of dt between two samples at ``rate_hz`` (ValueError if not whole).

    A sensor samples at the steps k with k % n == 0, n = 1 / (rate dt) >= 1.
    """
    n = 1.0 / (float(rate_hz) * float(dt))
    whole = round(n)
    if whole < 1 or abs(n - whole) > 1e-9 * max(1.0, n):
        raise ValueError(f"{name} = {rate_hz:g} Hz: 1 / (rate x dt) = {n:.6g} steps with "
                         f"dt = {dt:g} s; it must be a whole number >= 1 (e.g. "
                         f"{1.0 / dt:g} Hz or {0.1 / dt:g} Hz)")
    return int(whole)


def gauss_markov_phi(dt, time_s):
    """Per-step factors (phi, sqrt(1 - phi^2)) of the exact Gauss-Markov discretisation."""
    phi = math.exp(-float(dt) / float(time_s))
    return phi, math.sqrt(max(0.0, -math.expm1(-2.0 * float(dt) / float(time_s))))
