"""A redundant controller pair without ROS: state export and import, faults, case 4.

The controllers' state export/import, the state message's layout, controller faults, case 4
in the in-memory loop and its changeover score.
"""
import json
from dataclasses import replace

import numpy as np
import pytest
from dps_common.faults import Fault, FaultError, faults_from_list, format_fault, parse_fault
from dps_common.marine import VesselConfig
from dps_control import pairstate
from dps_control.controllers import CONTROLLERS, STATE_VERSION, make_controller

V = VesselConfig()


def _drive(ctrl, steps, seed=0, feedback=False):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps):
        eta = rng.normal(0, [8.0, 8.0, 0.3])
        nu = rng.normal(0, [0.5, 0.5, 0.02])
        res = ctrl.update(eta, nu, [0.0, 0.0, 0.3], [0.0, 0.0, 0.0])
        if feedback:
            ctrl.applied(0.7 * res.tau[0])
        out.append(res.tau[0].copy())
    return np.array(out)


def _make(law, feedback=False):
    c = make_controller(law, V.M, V.D, V.tau_max, V.tau_min)
    c.use_applied_force(feedback)
    return c


@pytest.mark.parametrize("feedback", [False, True])
@pytest.mark.parametrize("law", CONTROLLERS)
def test_a_fresh_controller_with_the_exported_state_answers_bit_for_bit_alike(law, feedback):
    """Export after 300 steps, import into a fresh one: the next 300 answers are identical.

    A fresh controller without the import answers differently (for the laws with a state),
    so the check can fail.
    """
    online = _make(law, feedback)
    _drive(online, 300, seed=1, feedback=feedback)
    state = online.export_state()
    assert state["version"] == STATE_VERSION and state["law"] == law
    rejoined, fresh = _make(law, feedback), _make(law, feedback)
    rejoined.import_state(state)
    ahead = _drive(online, 300, seed=2, feedback=feedback)
    assert np.array_equal(_drive(rejoined, 300, seed=2, feedback=feedback), ahead)
    if online.state_fields:
        assert not np.array_equal(_drive(fresh, 300, seed=2, feedback=feedback), ahead)


@pytest.mark.parametrize("law", ["rafc", "mcf", "pid"])
def test_exported_while_an_update_is_pending_it_is_the_state_before_that_step(law):
    """With the force really applied, the state excludes the pending step.

    The rejoining controller computes that step itself and the two agree from there on.
    """
    online, rejoined = _make(law, True), _make(law, True)
    _drive(online, 100, seed=3, feedback=True)
    args = ([3.0, -2.0, 0.25], [0.1, 0.0, 0.001], [0.0, 0.0, 0.3], [0.0, 0.0, 0.0])
    tau = online.update(*args).tau[0]
    state = online.export_state()
    online.applied(0.5 * tau)
    rejoined.import_state(state)
    assert np.array_equal(rejoined.update(*args).tau[0], tau)
    rejoined.applied(0.5 * tau)
    assert np.array_equal(_drive(rejoined, 100, seed=4, feedback=True),
                          _drive(online, 100, seed=4, feedback=True))


def test_export_is_a_copy_and_bad_states_are_refused_without_change():
    c = _make("rafc")
    _drive(c, 50)
    state = c.export_state()
    state["theta"][:] = 0.0
    assert not np.array_equal(c.theta, state["theta"]), "a copy, not a view"
    before = c.export_state()
    bad = [({**before, "version": STATE_VERSION + 1}, "version"),
           ({**before, "law": "afc"}, "law 'afc'"),
           ({k: v for k, v in before.items() if k != "n_blocked"}, "state arrays"),
           ({**before, "theta": before["theta"][:, :2]}, "shape"),
           ({**before, "theta": np.full_like(before["theta"], np.nan)}, "NaN"),
           ({**before, "n_blocked": before["n_blocked"] + 0.5}, "not of type")]
    for state, needle in bad:
        with pytest.raises(ValueError) as exc:
            c.import_state(state)
        assert needle in str(exc.value) and "\n" not in str(exc.value)
        assert np.array_equal(c.theta, before["theta"])


def test_the_state_message_layout_round_trips_exactly():
    c = _make("rafc")
    _drive(c, 80)
    arrays = {f"law.{k}": v for k, v in c.export_state().items() if k not in ("version", "law")}
    arrays["node.hold"] = np.arange(10.0)
    names, ndims, dims, data = pairstate.pack(arrays)
    back = pairstate.unpack(names, ndims, dims, data)
    assert list(back) == list(arrays)
    for k in arrays:
        assert np.array_equal(back[k], arrays[k]) and back[k].shape == arrays[k].shape
    for bad in ((names, ndims, dims[:-1], data), (names, ndims, dims, data[:-1]),
                (names, ndims, dims, np.append(data, 1.0))):
        with pytest.raises(pairstate.PairStateError):
            pairstate.unpack(*bad)


def test_config_difference_names_what_differs():
    from dps_control.controllers import gains_for
    one = pairstate.config_text("rafc", 0.1, V, gains_for("rafc"), "generalized")
    other = pairstate.config_text("rafc", 0.1, V, gains_for("rafc", kappa=0.5), "generalized")
    assert pairstate.config_difference(one, one) == ""
    assert "gains.kappa" in pairstate.config_difference(one, other)


def test_controller_faults_parse_format_and_are_checked():
    faults = faults_from_list(["time_s=1800 controller=a mode=crash",
                               {"time_s": 10, "until_s": 20, "controller": "b",
                                "mode": "unhealthy"}])
    assert faults[1] == Fault(time_s=1800.0, mode="crash", controller="a")
    for f in faults:
        assert parse_fault(format_fault(f)) == f
    assert faults[0].target == ("controller", "b")
    for entry, needle in (("time_s=1 controller=a mode=melt", "for a controller"),
                          ("time_s=1 until_s=2 controller=a mode=crash", "no until_s"),
                          ("time_s=1 controller=a thruster=1 mode=crash", "exactly one")):
        with pytest.raises(FaultError) as exc:
            faults_from_list([entry])
        assert needle in str(exc.value)
    from dps_common.faults import PAIR, check_targets
    with pytest.raises(ValueError, match="unknown controller 'c'"):
        check_targets(faults_from_list(["time_s=1 controller=c mode=crash"]), controllers=PAIR)


# ----------------------------------------------------------------------------- case 4 core
def _case4(**changes):
    from dps_loop.scenario import scenario
    return scenario(4, duration_s=240.0, **changes)


@pytest.fixture(scope="module")
def plain_run():
    from dps_loop.core import run_core
    return run_core(replace(_case4(), redundant=False, faults=()), "rafc", [0, 1])


@pytest.mark.parametrize("mode, reason", [("crash", "heartbeat"), ("nonfinite", "nonfinite"),
                                          ("limits", "out_of_limits"),
                                          ("unhealthy", "unhealthy")])
def test_a_fault_of_the_online_controller_changes_over_and_nothing_else(plain_run, mode,
                                                                         reason):
    """The pair's trajectory is one controller's; the selector changes over at the fault."""
    from dps_loop.core import run_core
    sc = _case4(faults=(Fault(time_s=120.0, mode=mode, controller="a"),))
    run = run_core(sc, "rafc", [0, 1])
    for key in ("eta", "nu", "tau"):
        assert np.array_equal(run[key], plain_run[key]), key
    for events in run["changeovers"]:
        changes = [e for e in events if e["event"] == "changeover"]
        assert [(e["subject"], e["online"], e["reason"], e["step"]) for e in changes] == [
            ("a", "b", reason, 1200)]


def test_a_fault_of_the_standby_only_loses_the_standby():
    from dps_loop.core import run_core
    run = run_core(_case4(faults=(Fault(time_s=60.0, mode="crash", controller="b"),)),
                   "rafc", [0])
    events = run["changeovers"][0]
    assert not [e for e in events if e["event"] == "changeover"]
    assert events[-1]["event"] == "standby_lost" and events[-1]["standby"] == ""


def test_the_core_refuses_what_it_cannot_model():
    from dps_loop.core import run_core
    from dps_loop.scenario import scenario
    with pytest.raises(ValueError, match="no redundant controller pair"):
        run_core(scenario(1, duration_s=10.0, faults=(Fault(time_s=5.0, mode="crash",
                                                            controller="a"),)), "rafc", [0])
    both = (Fault(time_s=5.0, mode="crash", controller="a"),
            Fault(time_s=8.0, mode="crash", controller="b"))
    with pytest.raises(ValueError, match="double failure"):
        run_core(_case4(faults=both), "rafc", [0])


def test_case4_scores_the_changeover_from_the_trajectory():
    from dps_eval.score import score_core_run
    from dps_loop.core import run_core
    sc = _case4(faults=(Fault(time_s=120.0, mode="crash", controller="a"),))
    run = run_core(sc, "rafc", [0])
    m = score_core_run(run, 0, sc, case=4, controller="rafc", seed=0)
    c = m["changeover"]
    assert (c["time_s"], c["from"], c["to"], c["reason"], c["held_steps"]) == (
        120.0, "a", "b", "heartbeat", 0)
    t, eta = run["t"], run["eta"][0]
    dist = np.hypot(eta[:, 0], eta[:, 1])            # case 4 holds (0 m, 0 m)
    after = (t >= 120.0) & (t <= 180.0)
    before = (t >= 60.0) & (t < 120.0)
    assert c["max_deviation_m"] == pytest.approx(dist[after].max(), rel=0, abs=0)
    assert c["max_deviation_before_m"] == pytest.approx(dist[before].max(), rel=0, abs=0)
    assert json.loads(json.dumps(m, allow_nan=False))["changeover"] == c


def test_run_case_pair_commands_params_and_restart(tmp_path):
    """run_case's pair: both members get the controller's --params section, a restart rejoins.

    The section goes under the members' namespaced names (ROS matches them exactly); a
    restarted member's command drops its faults and asks it to rejoin.
    """
    from types import SimpleNamespace

    import yaml
    pytest.importorskip("rclpy")
    from dps_tools.pair import pair_commands, pair_params, restart_command
    params = tmp_path / "p.yaml"
    params.write_text("rafc_node:\n  ros__parameters:\n    kappa: 0.55\n"
                      "plant_node:\n  ros__parameters:\n    seed: 3\n")
    path = pair_params(str(params), "rafc_node", tmp_path)
    assert yaml.safe_load(open(path)) == {
        f"/controller_{n}/rafc_node": {"ros__parameters": {"kappa": 0.55}} for n in "ab"}
    assert pair_params(str(params), "pid_node", tmp_path) is None
    args = SimpleNamespace(observer=False, params=str(params))
    faults = faults_from_list(["time_s=5 controller=a mode=crash"])
    (la, na, ca), (lb, nb, cb) = pair_commands(["/x/rafc_node", "--ros-args", "-p", "k:=1"],
                                               "rafc_node", args, faults, tmp_path)
    assert (la, na, lb, nb) == ("controller_a", "/controller_a/rafc_node", "controller_b",
                                "/controller_b/rafc_node")
    assert "__ns:=/controller_a" in ca and "pair_name:=a" in ca and path in ca
    assert "faults:=['time_s=5.0 controller=a mode=crash']" in ca
    assert not any(c.startswith("faults:=") for c in cb)
    again = restart_command(ca)
    assert not any(c.startswith("faults:=") for c in again)
    assert again[-2:] == ["-p", "rejoin:=true"] and again[:-2] == [
        c for i, c in enumerate(ca) if not (c.startswith("faults:=") or
                                            (c == "-p" and ca[i + 1].startswith("faults:=")))]


def test_lockstep_selector_gets_the_longer_deadlines_unless_the_params_file_sets_them(tmp_path):
    """A lockstep run's selector waits LOCKSTEP_DEADLINES, realtime keeps the defaults.

    And what a stall of that length does: with the realtime defaults a member silent for
    0.38 s before its first answer is out (changeover at step 0, no fault), with the
    lockstep deadlines it is not.
    """
    from types import SimpleNamespace

    pytest.importorskip("rclpy")
    from dps_control.selector import Selector, SelectorSettings
    from dps_tools.pair import LOCKSTEP_DEADLINES, selector_command

    def cmd(rate, params=None):          # run_case's ROS arguments hold the --params file
        args = SimpleNamespace(observer=False, rate=rate)
        ros = ["--ros-args", *(["--params-file", params] if params else [])]
        return selector_command(lambda pkg, exe: exe, ros, args, False)[2]
    lock = cmd(None)
    assert [a for a in lock if "timeout_s:=" in a] == [
        f"{k}:={v}" for k, v in LOCKSTEP_DEADLINES.items()]
    assert not any("timeout_s" in a for a in cmd(1.0))
    params = tmp_path / "p.yaml"
    params.write_text("command_selector:\n  ros__parameters:\n    heartbeat_timeout_s: 0.7\n")
    assert [a for a in cmd(None, str(params)) if "timeout_s" in a] == [
        f"answer_timeout_s:={LOCKSTEP_DEADLINES['answer_timeout_s']}"]
    params.write_text("/**:\n  ros__parameters:\n    answer_timeout_s: 4.0\n")
    assert [a for a in cmd(None, str(params)) if "timeout_s" in a] == [
        f"heartbeat_timeout_s:={LOCKSTEP_DEADLINES['heartbeat_timeout_s']}"]

    def changeovers(**deadlines):
        s = Selector(SelectorSettings(**deadlines), -np.ones(3), np.ones(3))
        for name in "ab":
            s.on_heartbeat(name, 1, True, True, -1, "", 0.0)
        s.on_state(0, 0.05)
        s.on_heartbeat("b", 1, True, True, -1, "", 0.3)
        s.on_answer("b", 0, np.zeros(3), "b0", 0.35)
        s.poll(0.38)                            # a silent since t = 0 (a stalled process)
        s.on_heartbeat("a", 1, True, True, -1, "", 0.39)
        s.on_answer("a", 0, np.zeros(3), "a0", 0.4)
        forwards, events = s.take()
        return forwards, [e.event for e in events]
    assert changeovers() == (["b0"], ["start", "standby_ready", "changeover"])
    assert changeovers(**LOCKSTEP_DEADLINES) == (["a0"], ["start", "standby_ready"])


def test_pair_watch_restarts_a_crashed_member_once_the_selector_said_it_is_out(monkeypatch):
    """The restart waits for a changeover or standby_lost naming the member after its exit.

    Else the new incarnation's first heartbeat could reach the selector before its
    heartbeat deadline and make the changeover's reason `restarted`; NOTICE_WAIT_S bounds
    the wait.
    """
    from types import SimpleNamespace

    from dps_tools import pair as P

    class Proc:
        def __init__(self, code=None):
            self.returncode = code

        def poll(self):
            return self.returncode
    started, said = [], []

    def sup():
        return SimpleNamespace(
            procs=[("controller_a", ["/controller_a/rafc_node"], Proc(-9), "a.log"),
                   ("controller_b", ["/controller_b/rafc_node"], Proc(), "b.log")],
            sim_t=75.0, commands={"controller_a": ["x", "-p", "faults:=['crash']"]},
            _start=lambda label, names, cmd, append: started.append((label, cmd)))
    w = P.PairWatch(sup(), said.append)
    w.on_status(SimpleNamespace(event="changeover", subject="a"))   # before the exit
    assert w.check() is None and not started and w.pending("controller_a")
    w.on_status(SimpleNamespace(event="standby_ready", subject="a"))
    w.on_status(SimpleNamespace(event="changeover", subject="b"))
    assert w.check() is None and not started
    w.on_status(SimpleNamespace(event="changeover", subject="a"))
    assert w.check() is None
    assert started == [("controller_a", ["x", "-p", "rejoin:=true"])]
    assert not w.pending("controller_a") and "controller_a exited (signal 9)" in said[-1]
    monkeypatch.setattr(P, "NOTICE_WAIT_S", 0.0)
    started.clear()
    w = P.PairWatch(sup(), said.append)
    assert w.check() is None and len(started) == 1       # no notice: restarted after the wait
