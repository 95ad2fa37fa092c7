"""run_core's compiled path: the objects of a run laid out as arrays for loop_kernels.

``eligible(plant, ctrl, measure, actuate)`` says whether a run's parts are all the suite's
own (a registered law, the stage kinds true/observer and generalized/thrusters, the
allocation's compiled solver) and the kernels compiled; ``run(...)`` then runs the whole
loop in dps_loop.loop_kernels.run_steps, CHUNK steps per call (the sensors' normals are
drawn between calls, block by block as SensorModel draws them), and returns run_core's
result dict. It leaves the objects in the state the step-by-step path would (plant,
controller, sensors, observer, allocators), which gives the same bits (tests/
test_loop_compiled.py).
"""
import numpy as np
from dps_common import jit
from dps_common.marine import observed_eta
from dps_control.kernel_laws import KernelLaw
from dps_sim.plant import Plant
from dps_sim.thrusters import ThrusterPlant

from dps_loop import loop_kernels as lk
from dps_loop.actuation import ThrusterActuation
from dps_loop.observation import ESTIMATE_KEYS, SensorsAndObserver
from dps_loop.stages import DirectForce, TrueState

__all__ = ["eligible", "run", "CHUNK"]

#: steps per kernel call (the sensors' block of normals)
CHUNK = 1024


def eligible(plant, ctrl, measure, actuate):
    """Return whether the compiled loop can run these parts (see the module docstring)."""
    if not jit.ENABLED or not isinstance(ctrl, KernelLaw):
        return False
    if type(measure) not in (TrueState, SensorsAndObserver):
        return False
    if type(actuate) is DirectForce:
        return type(plant) is Plant
    return (type(actuate) is ThrusterActuation and type(plant) is ThrusterPlant
            and all(a.config.solver == "active_set" for a in actuate.allocators))


def _observer_arrays(measure, B, n):
    """Return the observer's and sensors' arrays (dummies without the observer stage)."""
    if not isinstance(measure, SensorsAndObserver):
        z = np.zeros((B, 1, 6))
        flags = np.zeros(n, dtype=bool)
        return None, (z, np.zeros(9), np.zeros((B, 3)), flags, flags, np.zeros((B, 18)),
                      np.zeros((B, 18, 18)), np.zeros((18, 18)), np.zeros((3, 3)),
                      np.zeros((18, 18)), np.zeros(37))
    sm, ekf = measure.sensors, measure.observer
    flags = sm.flag_arrays(n)
    ekf.x, ekf.P = np.zeros((B, 18)), np.zeros((B, 18, 18))
    return flags, (None, sm.SP, sm.bias, flags[0], flags[2], ekf.x, ekf.P, ekf.Fc, ekf.Minv,
                   ekf.Qh, ekf.OV)


def _thruster_arrays(plant, actuate, B):
    """Return the thrusters' and allocators' arrays (dummies with the generalized force)."""
    if not isinstance(actuate, ThrusterActuation):
        return (np.zeros((16, 1)), np.zeros((0, 4)), np.zeros((B, 1)), np.zeros((B, 1)),
                np.zeros(6), np.zeros(1), np.zeros((1, 1, 3)), np.zeros(1, dtype=np.int64),
                np.zeros((B, 3)))
    a0 = actuate.allocators[0]
    AS = np.stack([a.state for a in actuate.allocators])
    return (plant.table, plant.fault_rows, plant.rpm.copy(), plant.alpha.copy(), a0.data,
            a0.step_fraction, a0.poly, a0.npoly, AS)


def run(sc, plant, ctrl, measure, actuate, ref, n):
    """Run n steps compiled; ``ref`` = (eta_d, eta_d_dot) (n, 3) each. Returns arrays."""
    B, env = plant.batch, plant.environment
    thrusters = isinstance(actuate, ThrusterActuation)
    observer = isinstance(measure, SensorsAndObserver)
    m = plant.layout.m if thrusters else 0
    width, offsets = lk.record_width(observer, m)
    rec = np.zeros((B, n, width))
    X, last_tau = plant._x.copy(), plant.last_tau.copy()
    REF = np.ascontiguousarray(np.concatenate(ref, axis=1))
    flags, (z, SP, bias, gnss_ok, gyro_ok, ox, oP, Fc, Minv, Qh, OV) = _observer_arrays(
        measure, B, n)
    TL, FT, rpm, alpha, AD, stepf, POLY, NPOLY, AS = _thruster_arrays(plant, actuate, B)
    P = ctrl.params()
    for k0 in range(0, n, CHUNK):
        if observer:
            measure.sensors.normals(k0)
            z = np.ascontiguousarray(measure.sensors._block)
        lk.run_steps(k0, min(k0 + CHUNK, n), X, plant._Mi, plant.D_true, env.W, env.E, env.EI,
                     env.group, env.work, plant._tau_min, plant._tau_max, ctrl.kernel_law, P,
                     ctrl.theta, ctrl.n_blocked, ctrl._integ, ctrl._pend, ctrl.feedback, REF,
                     observer, z, SP, bias, gnss_ok, gyro_ok, ox, oP, Fc, Minv, Qh, OV,
                     thrusters, TL, FT, rpm, alpha, AD, stepf, POLY, NPOLY, AS, sc.dt,
                     last_tau, offsets, rec)
    _leave_state(plant, measure, actuate, X, last_tau, rpm, alpha, AS, n)
    return _result(rec, X, offsets, observer, m, flags)


def _leave_state(plant, measure, actuate, X, last_tau, rpm, alpha, AS, n):
    """Put the final state back into the objects, as the step-by-step path leaves them."""
    plant._x, plant.k, plant.t, plant.last_tau = X, plant.k + n, (plant.k + n) * plant.dt, \
        last_tau
    if isinstance(measure, SensorsAndObserver) and n:
        measure.sensors.k = measure.observer.k = n - 1
    if isinstance(actuate, ThrusterActuation):
        plant.rpm, plant.alpha = rpm, alpha
        plant._apply_faults()
        plant.thrust = plant._thrust(plant.rpm)
        for a, state in zip(actuate.allocators, AS):
            a.state[:] = state


def _result(rec, X, offsets, observer, m, flags):
    """run_core's arrays from the record rows and the final state."""
    B, n, _ = rec.shape
    out = {}
    for key, col in (("eta", lk.R_ETA), ("nu", lk.R_NU)):
        a = np.empty((B, n + 1, 3))
        a[:, :n] = rec[:, :, col:col + 3]
        out[key] = a
    out["eta"][:, n] = observed_eta(X[:, 0:3])
    out["nu"][:, n] = X[:, 3:6]
    for key, col in (("tau", lk.R_TAU), ("tau_cmd", lk.R_CMD), ("disturbance", lk.R_DIST)):
        out[key] = rec[:, :, col:col + 3].copy()
    out["saturated"] = rec[:, :, lk.R_SAT:lk.R_SAT + 3] > 0
    for i, key in enumerate(("s", "delta_rc", "theta_min", "theta_max", "theta_norm")):
        out[key] = rec[:, :, lk.R_STATUS + 3 * i:lk.R_STATUS + 3 * i + 3].copy()
    if observer:
        o = int(offsets[0])
        for i, key in enumerate(ESTIMATE_KEYS):
            out[key] = rec[:, :, o + 3 * i:o + 3 * i + 3].copy()
        meas = o + lk.O_MEAS
        out["gnss"] = rec[:, :, meas:meas + 2].copy()
        out["gyro"] = rec[:, :, meas + 2].copy()
        for key, f in zip(("gnss_valid", "gnss_dropout", "gyro_valid", "gyro_dropout"), flags):
            out[key] = f
    if m:
        o = int(offsets[1])
        for i, key in enumerate(("thrust", "rpm", "angle", "available", "thrust_cmd",
                                 "rpm_cmd", "angle_cmd")):
            out[key] = rec[:, :, o + i * m:o + (i + 1) * m].copy()
        out["available"] = out["available"] > 0
        for i, key in enumerate(("tau_allocated", "tau_unattained", "tau_applied")):
            out[key] = rec[:, :, o + 7 * m + 3 * i:o + 7 * m + 3 * i + 3].copy()
    return out
