"""run_core's compiled loop equals its step-by-step loop (the objects, as the nodes step them).

Every law, both measurement stages (true state; sensors and the observer) and both
actuation stages (the generalized force; the allocation and the thrusters, with a thruster
failing during the run), a batch of two vessels with different seeds: every array of the
result is the same in every bit, and the objects are left in the same state. The step path
calls the same kernels one step at a time through the classes, so this shows the compiled
loop adds no arithmetic of its own. A controller object of the caller's that is not a
kernel law runs on the step path (negative control: it is not taken by the compiled one).
"""
from dataclasses import replace

import numpy as np
import pytest
from dps_common import jit
from dps_common.faults import Fault
from dps_common.vessel import default_vessel
from dps_control.controllers import CONTROLLERS, make_controller
from dps_loop import compiled
from dps_loop.core import run_core
from dps_loop.scenario import scenario

pytestmark = pytest.mark.skipif(not jit.ENABLED, reason="the kernels are not compiled")
VESSEL = default_vessel()
STEPS = 3100                     # three chunks of the compiled loop, the first waypoint step


def _scenario(measurement, actuation):
    sc = scenario(3) if actuation == "thrusters" else scenario(1)
    sc = replace(sc, measurement=measurement)
    if actuation == "thrusters":
        sc = replace(sc, faults=(Fault(time_s=150.0, mode="zero", thruster=4),
                                 Fault(time_s=200.0, until_s=250.0, mode="stuck", thruster=1)))
    return sc


def _same(a, b):
    assert sorted(a) == sorted(b)
    bad = [k for k in a if not np.array_equal(a[k], b[k], equal_nan=True)
           or np.asarray(a[k]).dtype != np.asarray(b[k]).dtype]
    assert not bad, bad


@pytest.mark.parametrize("measurement", ["true", "observer"])
@pytest.mark.parametrize("actuation", ["generalized", "thrusters"])
def test_compiled_loop_equals_the_step_loop_rafc(measurement, actuation):
    sc = _scenario(measurement, actuation)
    n = STEPS if measurement == "true" else 1100
    fast = run_core(sc, "rafc", seeds=[2, 5], n_steps=n)
    slow = run_core(sc, "rafc", seeds=[2, 5], n_steps=n, engine="steps")
    _same(fast, slow)
    assert np.ptp(fast["eta"][:, :, 0]) > 0.0


@pytest.mark.parametrize("law", [c for c in CONTROLLERS if c != "rafc"])
def test_compiled_loop_equals_the_step_loop_every_law(law):
    sc = scenario(2)
    _same(run_core(sc, law, seeds=[0, 3], n_steps=STEPS),
          run_core(sc, law, seeds=[0, 3], n_steps=STEPS, engine="steps"))
    sc3 = replace(_scenario("true", "thrusters"), duration_s=60.0)
    _same(run_core(sc3, law, seeds=[1]), run_core(sc3, law, seeds=[1], engine="steps"))


def test_objects_are_left_as_the_step_loop_leaves_them():
    sc = _scenario("observer", "thrusters")
    runs = []
    for engine in ("auto", "steps"):
        c = make_controller("afc", VESSEL.M, VESSEL.D, VESSEL.tau_max, batch=1)
        run_core(sc, c, seeds=[4], n_steps=1200, engine=engine)
        runs.append((c.theta.copy(), c.n_blocked.copy()))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])
    assert runs[0][1].sum() > 0 or not np.array_equal(runs[0][0], make_controller(
        "afc", VESSEL.M, VESSEL.D, VESSEL.tau_max).theta)


def test_a_controller_of_the_callers_runs_on_the_step_path():
    class Halved:
        """A law of the caller's: the RAFC's force halved (not a kernel law)."""

        def __init__(self):
            self.inner = make_controller("rafc", VESSEL.M, VESSEL.D, VESSEL.tau_max)
            self.batch = 1

        def update(self, *args):
            out = self.inner.update(*args)
            out.tau = out.tau * 0.5
            return out

    c = Halved()
    assert not compiled.eligible(None, c, None, None)
    got = run_core(scenario(1), c, seeds=[0], n_steps=400)
    ref = run_core(scenario(1), "rafc", seeds=[0], n_steps=400)
    assert not np.array_equal(got["tau"], ref["tau"])
    assert np.allclose(got["tau"][:, 0], 0.5 * ref["tau"][:, 0])
