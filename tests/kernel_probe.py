"""Short runs through every compiled kernel, for the interpreted == compiled check.

``python tests/kernel_probe.py OUT.npz`` writes the arrays of ``probe()``; tests/
test_kernels.py runs it once with DPS_NO_JIT=1 (the kernels interpreted: plain Python on
the same code) and compares with the same probe compiled, bit for bit. Each entry is short
(the interpreted kernels are slow) but passes every branch a full run takes: waves with
the mean and the slowly varying drift, saturation, every law with and without the applied
force, the thrusters with a fault, sensors with a dropout, the observer, the allocation
with a failed thruster, the compiled loop.
"""
import sys
from dataclasses import replace

import numpy as np
import srcpath

srcpath.add_to_sys_path()
from dps_common.faults import faults_from_list  # noqa: E402
from dps_common.kmath import sincos_into, wrap  # noqa: E402
from dps_common.vessel import default_vessel  # noqa: E402
from dps_common.thrusters import load_layout  # noqa: E402
from dps_control.allocation import Allocator  # noqa: E402
from dps_control.controllers import CONTROLLERS, make_controller  # noqa: E402
from dps_control.observer import WaveFilterEKF  # noqa: E402
from dps_control.paths import reference_arrays  # noqa: E402
from dps_sim.environment import Environment, EnvironmentConfig  # noqa: E402
from dps_sim.plant import Plant, PlantConfig  # noqa: E402
from dps_sim.sensors import SensorModel  # noqa: E402
from dps_sim.thrusters import ThrusterPlant  # noqa: E402

VESSEL = default_vessel()


def _trig():
    rng = np.random.default_rng(1)
    x = np.concatenate([(rng.random(400) - 0.5) * 10.0 ** rng.integers(-3, 7, 400),
                        np.arange(-8, 9) * (np.pi / 4), [0.0, -0.0, 1e-300, 5e6]])
    s, c = np.empty_like(x), np.empty_like(x)
    sincos_into(x, x.size, s, c, np.empty_like(x))
    return {"trig/sin": s, "trig/cos": c, "trig/wrap": np.array([wrap(float(v)) for v in x])}


def _environment():
    cfg = EnvironmentConfig(wave_drift_enabled=True, wave_drift_slowly_varying=True, hs=2.0,
                            n_frequencies=8, n_directions=4)
    out = {}
    for name, c in (("slow", cfg), ("mean", replace(cfg, wave_drift_slowly_varying=False)),
                    ("paper", EnvironmentConfig())):
        env = Environment(c, seeds=[3, 4])
        rng = np.random.default_rng(2)
        rows = [np.concatenate(env.evaluate(t, rng.uniform(-50, 50, (2, 3)))[1:])
                for t in (0.0, 12.3, 901.0)]
        out[f"environment/{name}"] = np.array(rows)
    return out


def _plant():
    cfg = PlantConfig(uncertainty=0.2, initial_nu=(0.3, -0.1, 0.05))
    p = Plant(cfg, seeds=[5, 6])
    rng = np.random.default_rng(3)
    for _ in range(6):
        p.step(rng.uniform(-3e6, 3e6, (2, 3)))
    t = ThrusterPlant(PlantConfig(), seeds=[1], faults=["time_s=0.3 thruster=2 mode=zero"])
    for _ in range(6):
        t.step_thrusters(rng.uniform(-300, 300, 6))
    return {"plant/x": p._x, "plant/loads": np.concatenate(list(p.last_loads.values()), 1),
            "thrusters/x": t._x, "thrusters/rpm": t.rpm, "thrusters/tau": t.last_tau}


def _controllers():
    out = {}
    rng = np.random.default_rng(4)
    for name in CONTROLLERS:
        for feedback in (False, True):
            c = make_controller(name, VESSEL.M, VESSEL.D, VESSEL.tau_max, batch=2)
            c.use_applied_force(feedback)
            rows = []
            for _ in range(8):
                eta, nu = rng.normal(0, [5, 5, 0.5], (2, 3)), rng.normal(0, 0.3, (2, 3))
                r = c.update(eta, nu, rng.normal(0, 3, 3), rng.normal(0, 0.1, 3))
                rows.append(np.concatenate([r.tau_cmd, r.status["s"],
                                            r.status["theta_norm"]], 1))
                c.applied(r.tau * 0.9)
            key = f"control/{name}/{'fed' if feedback else 'box'}"
            out[key] = np.array(rows)
            for sname, arr in c.state_arrays().items():
                out[f"{key}/{sname}"] = np.asarray(arr, dtype=float)
    return out


def _reference():
    table = np.array([[0.0, 0.0, 0.0, 0.0], [0.5, 20.0, -10.0, 1.0], [3.0, -5.0, 5.0, -2.5]])
    eta_d, eta_d_dot, _, _ = reference_arrays(table, 0.1, 60)
    fast = reference_arrays(table, 2.0, 40)                   # onto the speed limits
    return {"reference/eta_d": eta_d, "reference/eta_d_dot": eta_d_dot,
            "reference/limited": np.concatenate(fast[:2], 1)}


def _observer():
    sm = SensorModel(seeds=(2, 3), dt=0.1,
                     faults=faults_from_list(["time_s=0.5 until_s=0.9 sensor=gnss mode=dropout"]))
    ekf = WaveFilterEKF(dt=0.1, batch=2)
    truth = np.array([[5.0, 3.0, 0.7], [-2.0, 1.0, -3.1]])
    rows = []
    for k in range(14):
        meas = sm.measure(k, truth)
        est = ekf.update(k, meas, np.full((2, 3), 1e5))
        rows.append(np.concatenate([meas.position, meas.heading[:, None], est.eta, est.nu,
                                    est.bias, est.eta_std, est.nu_std], 1))
    return {"observer/rows": np.array(rows), "observer/P": ekf.P}


def _allocation():
    out = {}
    for name in ("northern_clipper.yaml", "example_azimuth_thrusters.yaml"):
        lay = load_layout(str(load_layout(None).source).replace("northern_clipper.yaml", name))
        al = Allocator(lay, 0.1)
        rng = np.random.default_rng(5)
        rows = []
        for _ in range(5):
            available = rng.random(lay.m) > 0.2
            a = al.allocate(rng.uniform(-1, 1, 3) * lay.capacity() * 0.5,
                            np.abs(rng.uniform(-1, 1, lay.m)) * lay.T_max * 0.3,
                            rng.uniform(-3, 3, lay.m), available)
            rows.append(np.concatenate([a.thrust, a.angle, a.tau_allocated, [a.objective]]))
        out[f"allocation/{name}"] = np.array(rows)
    return out


PARTS = (_trig, _environment, _plant, _controllers, _reference, _observer, _allocation)


def probe():
    """Return every part's arrays by name."""
    out = {}
    for part in PARTS:
        out.update(part())
    return out


if __name__ == "__main__":
    np.savez(sys.argv[1], **probe())
