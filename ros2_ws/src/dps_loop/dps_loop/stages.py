"""The stages of the in-memory loop: what the controller measures and how its command acts.

A stage is a small class built as ``cls(scenario, plant)`` with ``outputs(B, n)`` (the arrays
it adds to run_core's result) and, for step k, ``observe(k, eta, nu, out)`` (measurement:
the state the controller is given) or ``apply(k, res, out)`` (actuation: the command reaches
the hull and the plant integrates step k). A new kind is one class and one entry in
MEASUREMENTS or ACTUATIONS (Scenario.measurement, Scenario.actuation name them):

- measurement ``true``: the published true state; ``observer``: sensors, then the
  wave-filtering observer (dps_loop.observation);
- actuation ``generalized``: the saturated tau on the hull (the paper's loop); ``thrusters``:
  the thrust allocation and the thruster plant (dps_loop.actuation).
"""
from dps_loop.actuation import ThrusterActuation
from dps_loop.observation import SensorsAndObserver

__all__ = ["MEASUREMENTS", "ACTUATIONS", "TrueState", "DirectForce", "make_stage"]


class TrueState:
    """Measurement stage ``true``: the controller gets the published true state."""

    def __init__(self, sc, plant):
        self.plant = plant

    def outputs(self, B, n):
        """No arrays beyond the true state the loop records anyway."""
        return {}

    def observe(self, k, eta, nu, out):
        """(eta, nu) the controller uses at step k, from the published state."""
        return eta, nu


class DirectForce:
    """Actuation stage ``generalized``: the plant applies the saturated tau to the hull."""

    def __init__(self, sc, plant):
        self.plant = plant

    def outputs(self, B, n):
        """No arrays beyond tau, tau_cmd and saturated."""
        return {}

    def apply(self, k, res, out):
        """Integrate step k with the controller's saturated tau."""
        self.plant.step(res.tau)


#: measurement stage kinds (Scenario.measurement) and actuation stage kinds
#: (Scenario.actuation): name -> class(sc, plant)
MEASUREMENTS = {"true": TrueState, "observer": SensorsAndObserver}


ACTUATIONS = {"generalized": DirectForce, "thrusters": ThrusterActuation}


def make_stage(registry, kind, what, sc, plant):
    """Build the stage of ``kind`` from a registry, or raise a one-line ValueError naming it."""
    if kind not in registry:
        raise ValueError(f"scenario {sc.name}: unknown {what} {kind!r}; expected one of "
                         f"{', '.join(registry)}")
    return registry[kind](sc, plant)

