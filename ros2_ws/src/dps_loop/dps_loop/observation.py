"""Measurement stage ``observer`` of the in-memory loop: sensors, then the observer (no ROS).

Step k, exactly as the ROS lockstep loop does it (sensor_node, then observer_node, then the
controller remapped to ``state_estimate``):

1. the sensors (dps_sim.sensors.SensorModel, seeded from the plant's seeds) measure the
   published true pose of step k (heading wrapped, as plant_node publishes it);
2. the observer (dps_control.observer.WaveFilterEKF, on the nominal vessel) predicts from
   step k-1 with the thrust the plant applied over it (the published state's ``tau``,
   zero at step 0) and corrects with what was measured;
3. the controller gets the observer's LF estimate (eta_hat, nu_hat).

Settings: ``Scenario.sensors`` (dps_common.sensing.SensorFigures, None: defaults),
``Scenario.observer`` (dps_control.observer.ObserverConfig), the dropouts from
``Scenario.faults``.
"""
from dataclasses import replace

import numpy as np
from dps_common.faults import check_targets
from dps_common.sensing import SENSORS, SensorFigures
from dps_common.vessel import default_vessel
from dps_control.observer import ObserverConfig, WaveFilterEKF
from dps_sim.seastate import wave_motion_std
from dps_sim.sensors import SensorModel

__all__ = ["SensorsAndObserver", "ESTIMATE_KEYS", "MEASUREMENT_KEYS", "observer_for_sea",
           "DESIGN_HEADING_DEG"]

#: Heading the shipped wave-model figures were computed at (ObserverConfig.wave_motion_std:
#: the Table 2 sea at psi = 20 deg, case 3's held heading), deg.
DESIGN_HEADING_DEG = 20.0
#: the nominal vessel the observer runs on (the suite's vessel file)
VESSEL = default_vessel()

#: (B, n, 3) arrays of the observer per step (run_core result keys)
ESTIMATE_KEYS = ("eta_hat", "nu_hat", "eta_wave", "nu_wave", "bias", "eta_std", "nu_std")
#: per-step measurement arrays: position (B, n, 2), heading (B, n), flags (n,)
MEASUREMENT_KEYS = ("gnss", "gyro", "gnss_valid", "gnss_dropout", "gyro_valid",
                    "gyro_dropout")


class SensorsAndObserver:
    """Measurement stage ``observer`` (see the module docstring)."""

    #: fault targets this stage models (dps_common.faults.Fault.target kinds)
    FAULT_TARGETS = ("sensor",)

    @staticmethod
    def check_faults(sc, faults):
        """Raise a one-line ValueError for a sensor fault naming no sensor of the suite."""
        check_targets(faults, sensors=SENSORS)

    def __init__(self, sc, plant):
        figures = getattr(sc, "sensors", None) or SensorFigures()
        config = getattr(sc, "observer", None) or ObserverConfig()
        self.plant = plant
        self.sensors = SensorModel(figures, plant.seeds, sc.faults, sc.dt)
        self.observer = WaveFilterEKF(config, figures, VESSEL.M, VESSEL.D, dt=sc.dt,
                                      batch=plant.batch)
        self._zero = np.zeros((plant.batch, 3))

    def outputs(self, B, n):
        """Observer estimates (B, n, 3), measurements and their flags per step."""
        out = {key: np.empty((B, n, 3)) for key in ESTIMATE_KEYS}
        out["gnss"] = np.empty((B, n, 2))
        out["gyro"] = np.empty((B, n))
        for key in ("gnss_valid", "gnss_dropout", "gyro_valid", "gyro_dropout"):
            out[key] = np.empty(n, dtype=bool)
        return out

    def observe(self, k, eta, nu, out):
        """(eta_hat, nu_hat) of step k for the controller; records the stage's arrays."""
        tau_prev = self.plant.last_tau if k > 0 else self._zero
        meas = self.sensors.measure(k, eta)
        est = self.observer.update(k, meas, tau_prev)
        for key, value in zip(ESTIMATE_KEYS, (est.eta, est.nu, est.eta_wave, est.nu_wave,
                                              est.bias, est.eta_std, est.nu_std)):
            out[key][:, k] = value
        out["gnss"][:, k] = meas.position
        out["gyro"][:, k] = meas.heading
        out["gnss_valid"][k], out["gnss_dropout"][k] = meas.gnss_valid, meas.gnss_dropout
        out["gyro_valid"][k], out["gyro_dropout"][k] = meas.gyro_valid, meas.gyro_dropout
        return est.eta, est.nu


def observer_for_sea(environment, psi=0.0, base=None):
    """Return an ObserverConfig whose wave model is tuned to a sea state (as the defaults are).

    ``environment``: the sea (dps_sim.environment.EnvironmentConfig); ``psi``: the heading
    held, rad. The wave model's peak frequency w0 is the sea's wp in every coordinate and
    its motion std the open-loop wave-frequency motion of the nominal vessel in that sea at
    that heading (dps_sim.seastate.wave_motion_std; the defaults are it for the Table 2 sea
    at psi = 20 deg); everything else from ``base`` (default: ObserverConfig()).
    """
    base = ObserverConfig() if base is None else base
    sx, sy, spsi = (float(v) for v in wave_motion_std(environment, VESSEL.M, VESSEL.D, psi))
    wp = float(environment.wp)
    return replace(base, wave_frequency=(wp, wp, wp),
                   wave_motion_std=(sx, sy, float(np.degrees(spsi)))).validate()


def measurement_kinds(observer):
    """Measurement stages of compare's ``--observer off|on|both``."""
    kinds = {"off": ("true",), "on": ("observer",), "both": ("true", "observer")}
    if observer not in kinds:
        raise ValueError(f"observer = {observer!r}: expected off, on or both")
    return kinds[observer]


