"""Compile every kernel of the suite into numba's cache: ``python -m dps_loop.warm``.

scripts/setup.sh runs it for the source tree and for the colcon install (numba keeps their
cache entries apart by path), so that no node and no test compiles: a kernel compiles once
per argument type, and this drives each entry point with the types the suite uses (the
classes, the ROS nodes through them, and run_core's compiled loop with every stage kind).
Prints the time it took; a second run with the cache filled takes a few seconds.
"""
import sys
import time
from dataclasses import replace

import numpy as np
from dps_common import jit
from dps_common.faults import Fault
from dps_common.kmath import sincos, wrap
from dps_common.thrusters import load_layout
from dps_common.vessel import default_vessel
from dps_control.allocation import Allocator, AllocatorConfig, QPProblem, make_backend
from dps_control.controllers import CONTROLLERS, make_controller
from dps_control.paths import reference_arrays
from dps_control.reference import ReferenceModel
from dps_sim.environment import Environment

from dps_loop.core import run_core
from dps_loop.scenario import scenario

__all__ = ["warm", "main"]


def _laws():
    v = default_vessel()
    for name in CONTROLLERS:
        for feedback in (False, True):
            c = make_controller(name, v.M, v.D, v.tau_max)
            c.use_applied_force(feedback)
            out = c.update(np.ones(3), np.zeros(3), np.zeros(3), np.zeros(3))
            c.applied(out.tau)


def _allocation():
    for name in ("northern_clipper.yaml", "example_azimuth_thrusters.yaml"):
        lay = load_layout(str(load_layout(None).source).replace("northern_clipper.yaml", name))
        for solver in ("active_set", "quadprog"):
            a = Allocator(lay, 0.1, AllocatorConfig(solver=solver))
            a.allocate(np.array([1e5, 1e5, 1e6]), np.zeros(lay.m), lay.alpha0,
                       np.ones(lay.m, dtype=bool))
    solver = make_backend("active_set")
    H = np.eye(2) * 2.0
    solver.solve(QPProblem(H, np.ones(2), -np.ones(2), np.ones(2)))
    solver.solve(QPProblem(H, np.ones(2), np.full(2, -np.inf), np.full(2, np.inf),
                           np.array([[1.0, 0.0]]), np.array([1.0])))


def _loops():
    fault = (Fault(time_s=1.0, mode="zero", thruster=0),)
    for case in (1, 3):
        for measurement in ("true", "observer"):
            sc = replace(scenario(case, faults=fault) if case == 3 else scenario(case),
                         measurement=measurement)
            run_core(sc, "rafc", seeds=[0], n_steps=30)
            run_core(sc, "pid", seeds=[0, 1], n_steps=30, engine="steps")


def warm():
    """Drive every kernel once (see the module docstring); return the seconds it took."""
    t0 = time.perf_counter()
    sincos(0.5)
    wrap(4.0)
    ReferenceModel().step((1.0, 2.0, 0.5))
    reference_arrays(scenario(1).path, 0.1, 10)
    Environment(seeds=[0]).loads(1.0, np.zeros(3))
    _laws()
    _allocation()
    _loops()
    return time.perf_counter() - t0


def main(argv=None):
    """Warm the cache and print how long it took."""
    if not jit.ENABLED:
        print("warm: the kernels are interpreted here (DPS_NO_JIT / NUMBA_DISABLE_JIT); "
              "nothing to compile")
        return 0
    seconds = warm()
    print(f"warm: the kernels' cache in {jit.cache_dir()} is ready ({seconds:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
