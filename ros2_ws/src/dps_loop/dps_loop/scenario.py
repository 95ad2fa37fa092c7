"""The paper's case studies as scenarios (spec section 5): path, duration, seas, stages (pure).

``scenario(case, **changes)`` returns case 1 (Table 3 path, Table 2 seas), case 2 (Table 5,
+-20 % model uncertainty), case 3 (single-failure station keeping on the thrusters, the
worst thruster failing at 1800 s) or case 4 (the same station keeping with a redundant
controller pair, the online controller crashing at 1800 s: DP-2 control failure); a
``Scenario`` names everything ``dps_loop.core.run_core`` and ``scripts/run_case.sh`` need
to run it (the kinds of measurement and actuation stage of dps_loop.stages among them).
"""
from dataclasses import dataclass, field, replace

import numpy as np
from dps_common.faults import Fault
from dps_common.marine import DEFAULT_DT
from dps_common.thrusters import load_layout
from dps_control.attainable import worst_single_failure
from dps_control.paths import case_duration, case_path
from dps_sim.environment import EnvironmentConfig
from dps_sim.plant import PlantConfig
from dps_sim.seastate import mean_load

CASES = ("case1", "case2", "case3", "case4")
#: Case 3: the worst single thruster fails at this time (s); case 4: the online controller.
CASE3_FAILURE_S = 1800.0


@dataclass(frozen=True)
class Scenario:
    """One case study: path, duration, seas, reference mode, faults and loop stages.

    Path table (time_s, x_m, y_m, psi_rad), duration, seas, uncertainty, the reference mode
    (the reference model, or the paper's raw waypoint steps: ``raw_steps``, waypoint_node's
    parameter of the same name), the faults (dps_common.faults.Fault) and the kinds of
    measurement and actuation stage.
    """

    name: str
    path: np.ndarray
    duration_s: float
    environment: EnvironmentConfig = field(default_factory=EnvironmentConfig)
    uncertainty: float = 0.0
    dt: float = DEFAULT_DT
    raw_steps: bool = False
    faults: tuple = ()
    measurement: str = "true"
    actuation: str = "generalized"
    initial_eta: tuple = (0.0, 0.0, 0.0)     # (x m, y m, psi deg), PlantConfig.initial_eta
    thrusters_file: str = ""                 # thruster layout ('' = the Northern Clipper)
    allocator: object = None                 # dps_control.allocation.AllocatorConfig or None
    sensors: object = None    # measurement "observer": SensorFigures (None: defaults)
    observer: object = None   # measurement "observer": ObserverConfig (None: defaults)
    redundant: bool = False   # a redundant controller pair (dps_loop.redundancy)

    @property
    def n_steps(self):
        """Steps of the whole scenario."""
        return int(round(self.duration_s / self.dt))

    def plant_config(self):
        """Return the plant's settings for this scenario."""
        return PlantConfig(dt=self.dt, uncertainty=self.uncertainty, environment=self.environment,
                           initial_eta=tuple(float(v) for v in self.initial_eta))


def scenario(case, **changes):
    """Return scenario 'case1' or 'case2', keyword arguments replacing fields.

    'case1': Table 3, 8700 s, Table 2 seas; 'case2': Table 5, 10800 s + tail, seas plus
    +-20 % parameter uncertainty. Keyword arguments replace fields (e.g. ``raw_steps=True``
    for the paper's raw waypoint steps).
    """
    key = case if isinstance(case, str) else f"case{int(case)}"
    if key not in CASES:
        raise ValueError(f"unknown case {case!r}; expected 1, 2, 3, 4 or case1 ... case4")
    if key == "case3":
        return case3_scenario(**changes)
    if key == "case4":
        return case4_scenario(**changes)
    base = Scenario(name=key, path=case_path(key), duration_s=float(case_duration(key)),
                    uncertainty=0.2 if key == "case2" else 0.0)
    return replace(base, **changes)


def case3_scenario(**changes):
    """Case 3, single-failure station keeping with the thrusters (DP class 2).

    Hold (0 m, 0 m, 20 deg) from the start in the Table 2 seas for 3600 s with actuation
    ``thrusters``; at t = 1800 s the worst single thruster fails to zero thrust. The worst
    is found by dps_control.attainable.worst_single_failure (the smallest holding margin
    against the mean environmental load at that pose) for the layout of
    ``thrusters_file``, unless ``faults`` is given. Keyword arguments replace fields.
    """
    path = case_path("case3")
    base = Scenario(name="case3", path=path, duration_s=float(case_duration("case3")),
                    actuation="thrusters",
                    initial_eta=(float(path[0, 1]), float(path[0, 2]),
                                 float(np.degrees(path[0, 3]))))
    sc = replace(base, **{k: v for k, v in changes.items() if k != "faults"})
    if "faults" in changes:
        return replace(sc, faults=tuple(changes["faults"]))
    load = mean_load(sc.environment, sc.path[0, 1:4])
    worst = worst_single_failure(load_layout(sc.thrusters_file), load)
    return replace(sc, faults=(Fault(time_s=CASE3_FAILURE_S, mode="zero", thruster=worst),))


def case4_scenario(**changes):
    """Case 4, DP-2 control failure: case 3's station keeping with a redundant controller pair.

    The pose, seas, thrusters and 3600 s of case 3, every thruster intact; at t = 1800 s the
    online controller (a) crashes and its standby (b) takes over. Keyword arguments replace
    fields (``faults`` replaces the crash).
    """
    faults = changes.pop("faults", (Fault(time_s=CASE3_FAILURE_S, mode="crash",
                                          controller="a"),))
    sc = case3_scenario(**changes, faults=tuple(faults))
    return replace(sc, name="case4", redundant=changes.get("redundant", True))
