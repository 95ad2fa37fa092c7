"""The in-memory closed loop of a scenario, ``run_core``: the ROS lockstep loop without ROS.

``run_core`` steps exactly what the ROS lockstep loop steps, in the same order and with the
same floating-point operations. Step k of the loop, and the stage that does each part
(dps_loop.stages):

1. measurement (``MEASUREMENTS[sc.measurement]``): what the controller is given as the
   state of step k; ``true``: the published true state (heading wrapped, as plant_node
   publishes it);
2. the reference of step k (dps_control.paths.ReferenceGenerator, as waypoint_node);
3. the controller's update;
4. actuation (``ACTUATIONS[sc.actuation]``): how the command reaches the hull and the
   plant integrates step k; ``generalized``: the saturated tau_k applied directly to the
   hull (the paper's loop).

With a redundant controller pair (``sc.redundant``, case 4) the selector's rules say whose
answer step k forwards (dps_loop.redundancy.PairModel): always the law's, so the trajectory
is that of one controller; the result has the selector's events (``changeovers``).

A recorded lockstep run of the same scenario and seed therefore equals this run bit for
bit (tests/test_control_node.py, tests/test_pipeline.py). When every part is the suite's
own (dps_loop.compiled.eligible) the whole loop runs as one compiled kernel over steps and
vessels (dps_loop.loop_kernels), calling the kernels the classes and nodes call step by
step, so both paths give the same bits (tests/test_loop_compiled.py); otherwise (e.g. a
controller object of your own) the loop steps the objects here.
"""
import numpy as np
from dps_common import stamps
from dps_common.marine import VesselConfig, observed_eta
from dps_control.controllers import make_controller
from dps_control.paths import ReferenceGenerator, reference_arrays
from dps_sim.plant import Plant

from dps_loop import compiled
from dps_loop.redundancy import PairModel, check_pair_faults
from dps_loop.stages import ACTUATIONS, MEASUREMENTS, make_stage

__all__ = ["run_core"]


def run_core(sc, controller="rafc", seeds=(0,), n_steps=None, controller_params=None,
             engine="auto"):
    """Run the closed loop of `sc` with `controller` for B = len(seeds) vessels (batch form).

    `controller` is a name of dps_control.controllers.CONTROLLERS (built on the nominal
    model with `controller_params`) or a controller object already built for batch B (e.g.
    one deliberately broken for a negative control). `engine`: "auto" (the compiled loop
    when eligible) or "steps" (step the objects, as the ROS nodes do).

    Returns a dict of arrays: t (n+1,) (step times as their stamps give them back), eta, nu
    (B, n+1, 3) for the states 0..n; for the steps 0..n-1: tau, tau_cmd (B, n, 3),
    saturated (B, n, 3), disturbance (B, n, 3) (the load d = wave + wind + current the plant
    applied at the start of step k, body frame N, N, N*m: M nu_dot + D nu = tau + d),
    eta_d, eta_d_dot, eta_target (n, 3), waypoint_index (n,), status entries
    theta_min/max/norm, s, delta_rc (B, n, 3), what the measurement and actuation
    stages add and, with a redundant pair, ``changeovers`` (per vessel, the selector's
    events as dicts: step, time_s, event, reason, online, standby, subject, held_steps).
    """
    seeds = [int(s) for s in np.atleast_1d(seeds)]
    n = sc.n_steps if n_steps is None else int(n_steps)
    B = len(seeds)
    check_pair_faults(sc, sc.faults)
    make_plant = getattr(ACTUATIONS.get(sc.actuation), "make_plant", None)
    plant = make_plant(sc, seeds) if make_plant else Plant(sc.plant_config(), seeds)
    v = VesselConfig()
    pair = PairModel(sc, v.tau_min, v.tau_max, B) if sc.redundant else None
    if isinstance(controller, str):
        ctrl = make_controller(controller, v.M, v.D, v.tau_max, v.tau_min, dt=sc.dt,
                               batch=B, **(controller_params or {}))
    else:
        ctrl = controller
        if getattr(ctrl, "batch", None) != B:
            raise ValueError(f"controller object: built for batch {getattr(ctrl, 'batch', None)}"
                             f", but {B} seed(s) given")
    measure = make_stage(MEASUREMENTS, sc.measurement, "measurement", sc, plant)
    actuate = make_stage(ACTUATIONS, sc.actuation, "actuation", sc, plant)
    if hasattr(actuate, "bind_controller"):
        actuate.bind_controller(ctrl)
    if engine not in ("auto", "steps"):
        raise ValueError(f"run_core: engine = {engine!r}: expected auto or steps")
    if engine == "auto" and compiled.eligible(plant, ctrl, measure, actuate):
        eta_d, eta_d_dot, target, index = reference_arrays(sc.path, sc.dt, n,
                                                           raw_steps=sc.raw_steps)
        out = compiled.run(sc, plant, ctrl, measure, actuate, (eta_d, eta_d_dot), n)
        out.update({"t": _times(n, sc.dt), "eta_d": eta_d, "eta_d_dot": eta_d_dot,
                    "eta_target": target, "waypoint_index": index})
    else:
        out = _steps(sc, plant, ctrl, measure, actuate, n)
    if pair is not None:
        # the pair forwards the law's answer or fails the run: it only reads tau
        for k in range(n):
            pair.step(k, out["tau"][:, k])
        out["changeovers"] = pair.events
    return out


def _times(n, dt):
    """Return the times of the states 0 .. n as their stamps give them back (n + 1,)."""
    return stamps.step_times(np.arange(n + 1), dt)


def _steps(sc, plant, ctrl, measure, actuate, n):
    """Run the loop stepping the objects (see the module docstring)."""
    B = plant.batch
    gen = ReferenceGenerator(sc.path, sc.dt, raw_steps=sc.raw_steps)
    out = {
        "t": _times(n, sc.dt),
        "eta": np.empty((B, n + 1, 3)), "nu": np.empty((B, n + 1, 3)),
        "tau": np.empty((B, n, 3)), "tau_cmd": np.empty((B, n, 3)),
        "saturated": np.empty((B, n, 3), dtype=bool), "disturbance": np.empty((B, n, 3)),
        "eta_d": np.empty((n, 3)), "eta_d_dot": np.empty((n, 3)),
        "eta_target": np.empty((n, 3)), "waypoint_index": np.empty(n, dtype=np.int64),
    }
    out.update(measure.outputs(B, n))
    out.update(actuate.outputs(B, n))
    status_keys = ("s", "delta_rc", "theta_min", "theta_max", "theta_norm")
    for key in status_keys:
        out[key] = np.empty((B, n, 3))
    for k in range(n):
        eta = observed_eta(plant.eta)
        nu = plant.nu.copy()
        out["eta"][:, k], out["nu"][:, k] = eta, nu
        eta_c, nu_c = measure.observe(k, eta, nu, out)
        ref = gen.advance_to(k)
        res = ctrl.update(eta_c, nu_c, ref.eta_d, ref.eta_d_dot)
        out["tau"][:, k], out["tau_cmd"][:, k], out["saturated"][:, k] = (
            res.tau, res.tau_cmd, res.saturated)
        out["eta_d"][k], out["eta_d_dot"][k] = ref.eta_d, ref.eta_d_dot
        out["eta_target"][k], out["waypoint_index"][k] = ref.eta_target, ref.index
        for key in status_keys:
            out[key][:, k] = res.status[key]
        actuate.apply(k, res, out)
        loads = plant.last_loads
        out["disturbance"][:, k] = loads["wave"] + loads["wind"] + loads["current"]
    out["eta"][:, n] = observed_eta(plant.eta)
    out["nu"][:, n] = plant.nu
    return out

