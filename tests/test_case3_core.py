"""Case 3 in memory (actuation "thrusters"): scenario, worst failure, anti-windup, metrics.

Oracles: the thrust allocation QP (a different method from the capability LPs) brackets
each holding margin; a batch of vessels equals single runs; hand-made trajectories for the
station metrics.
"""
from dataclasses import replace

import numpy as np
import pytest
from dps_common.thrusters import load_layout
from dps_common.vessel import default_vessel
from dps_control.allocation import Allocator, AllocatorConfig
from dps_control.controllers import make_controller
from dps_eval.station import station_metrics
from dps_loop.core import run_core
from dps_loop.scenario import CASE3_FAILURE_S, scenario
from dps_control.attainable import failure_margins, holding_margin, worst_single_failure
from dps_sim.seastate import mean_load
from dps_loop import actuation

VESSEL = default_vessel()

LAY = load_layout(None)


def _short(fail_at=5.0, **changes):
    sc = scenario(3, **changes)
    return replace(sc, faults=tuple(replace(f, time_s=fail_at) for f in sc.faults))


def test_case3_scenario_fails_the_thruster_with_the_smallest_margin():
    sc = scenario(3)
    assert sc.actuation == "thrusters" and sc.duration_s == 3600.0
    assert sc.initial_eta == (0.0, 0.0, 20.0) and sc.path.shape == (1, 4)
    (f,) = sc.faults
    assert (f.time_s, f.mode) == (CASE3_FAILURE_S, "zero")
    load = mean_load(sc.environment, sc.path[0, 1:4])
    margins = dict(failure_margins(LAY, load))
    assert f.thruster == worst_single_failure(LAY, load) == min(margins, key=margins.get)


@pytest.mark.parametrize("down", [None, 4, 0])
def test_holding_margin_agrees_with_the_allocation_qp(down):
    """Just inside the LP's margin the QP attains -lambda d; just outside it cannot."""
    load = mean_load(scenario(3).environment, scenario(3).path[0, 1:4])
    available = np.ones(LAY.m, bool)
    if down is not None:
        available[down] = False
    lam = holding_margin(LAY, load, available)
    assert 1.0 < lam < 100.0
    cap = LAY.capacity()
    for factor, attained in ((0.98, True), (1.02, False)):
        al = Allocator(LAY, 0.1, AllocatorConfig(rate_factor=0.0, error_weight=1e8))
        a = al.allocate(-factor * lam * load, np.zeros(LAY.m), LAY.alpha0, available)
        err = np.max(np.abs(a.tau_unattained) / cap)
        assert (err < 1e-4) == attained, (factor, err)


def test_batched_thruster_runs_equal_single_runs():
    sc = _short()
    both = run_core(sc, "pid", [0, 1], n_steps=120)
    one = run_core(sc, "pid", [1], n_steps=120)
    for key in ("eta", "thrust", "rpm_cmd", "tau_allocated"):
        assert np.array_equal(both[key][1], one[key][0]), key


def test_attained_force_reaches_the_anti_windup_in_the_closed_loop(monkeypatch):
    """Anti-windup against the attained force, not only the paper's box.

    Start 8 m off station: the command exceeds what the thrusters give (sway 0.8 MN) for
    much longer than it exceeds the paper's box (2.27 MN); with the attained force the AFC
    adaptation is frozen on many more steps, and the runs differ.
    """
    sc = _short(fail_at=1e6, initial_eta=(0.0, 8.0, 20.0))

    def run(feedback):
        ctrl = make_controller("afc", VESSEL.M, VESSEL.D, VESSEL.tau_max, -VESSEL.tau_max,
                               dt=sc.dt)
        if not feedback:
            monkeypatch.setattr(actuation.ThrusterActuation, "bind_controller",
                                lambda self, c: None)
        out = run_core(sc, ctrl, [0], n_steps=400)
        monkeypatch.undo()
        return ctrl, out
    fed, out_fed = run(True)
    box, out_box = run(False)
    box_steps = int(out_box["saturated"].sum())
    short_steps = int(np.sum(np.abs(out_fed["tau_unattained"][0]) > 1e-3 * VESSEL.tau_max))
    assert short_steps > 3 * box_steps, (short_steps, box_steps)
    assert box.n_blocked.sum() <= box_steps
    assert fed.n_blocked.sum() > 2 * box.n_blocked.sum() + 20, (fed.n_blocked, box.n_blocked)
    assert not np.array_equal(out_fed["eta"], out_box["eta"])


def test_station_metrics_on_a_hand_made_run():
    t = np.arange(0.0, 10.0, 1.0)
    eta = np.zeros((10, 3))
    eta[6:8, 0] = [6.0, 8.0]                    # beyond 5 m at t = 6, 7 s
    eta[2, 1] = 3.0                             # before the failure
    thrust = np.full((10, 2), 100.0)
    thrust[4:, 1] = 0.0
    available = np.ones((10, 2), bool)
    available[4:, 1] = False
    m = station_metrics(t, eta, np.zeros(3), available, thrust, np.array([200.0, 400.0]),
                        names=["a", "b"])
    f = m["failure"]
    assert (f["thruster"], f["name"], f["time_s"]) == (1, "b", 4.0)
    assert f["max_deviation_m"] == 8.0 and f["max_deviation_before_m"] == 3.0
    assert f["time_outside_m"] == {"radius_m": 5.0, "seconds": 2.0}
    assert f["recovered"] and f["max_thrust_after_failure_N"] == 0.0
    th = m["thrusters"]
    assert th["utilisation"]["per_thruster"] == pytest.approx([0.5, 0.1])
    assert th["thrust_variation_N"]["per_thruster"] == [0.0, 100.0]
    want = np.mean([0.5 ** 1.5 + (0.25 ** 1.5 if k < 4 else 0.0) for k in range(10)])
    assert th["power_proxy"] == pytest.approx(want)


def test_metrics_md_separates_its_blocks_so_no_line_joins_a_table():
    from dps_eval.score import metrics_markdown, score_core_run
    sc = _short(fail_at=2.0)
    run = run_core(sc, "pid", [0], n_steps=40)
    metrics = score_core_run(run, 0, sc, case=3, controller="pid", seed=0)
    text = metrics_markdown(metrics, "case 3, pid, seed 0")
    assert "| failed thruster |" in text and "Thrust variation sum |d tau|" in text
    lines = text.split("\n")
    for above, line in zip(lines, lines[1:]):
        # a table row may only be followed by another row or a blank line (GitHub markdown
        # reads a plain line right under a table as one more row)
        if above.startswith("|"):
            assert line == "" or line.startswith("|"), (above, line)
        if line.startswith("|") and not above.startswith("|"):
            assert above == "", (above, line)
