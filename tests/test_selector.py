"""The command selector's changeover logic (dps_control.selector), without ROS.

Time is given explicitly (the wall time the node would pass), so every deadline is exact.
Each test states what a broken selector would do differently: forward the dead or bad
controller, change over too early or never, forget the restarted controller's state.
"""
import numpy as np
import pytest
from dps_control.selector import Selector, SelectorSettings, tau_problem

TAU_MAX = np.array([1.0e6, 1.0e6, 1.0e7])
T = 0.5          # answer timeout
HB = 0.3         # heartbeat timeout


def make(**changes):
    s = SelectorSettings(**{"answer_timeout_s": T, "heartbeat_timeout_s": HB,
                            "startup_timeout_s": 5.0, **changes})
    return Selector(s, -TAU_MAX, TAU_MAX)


def tau(k):
    return [100.0 * k, -10.0 * k, 5.0]


class Loop:
    """Drives a selector like a lockstep loop: state k, the answers, polls."""

    def __init__(self, sel):
        self.sel, self.now, self.sent, self.events = sel, 0.0, [], []
        self.beating = {}      # name -> incarnation: heartbeats at every poll

    def beat(self, name, incarnation=1, synced=True, healthy=True):
        m = self.sel.members[name]
        last = -1 if m.last_step is None else m.last_step
        self.sel.on_heartbeat(name, incarnation, healthy, synced, last, "", self.now)

    def collect(self):
        fwd, ev = self.sel.take()
        self.sent += fwd
        self.events += ev
        return fwd, ev

    def step(self, k, answer=("a", "b"), taus=None):
        self.sel.on_state(k, self.now)
        for name in answer:
            value = (taus or {}).get(name, tau(k))
            self.sel.on_answer(name, k, value, (name, k), self.now)
        self.now += 0.001
        return self.collect()

    def wait(self, seconds, dt=0.02):
        end = self.now + seconds
        while self.now < end:
            self.now += dt
            for name, inc in self.beating.items():
                self.beat(name, inc)
            self.sel.poll(self.now)
        return self.collect()


def test_forwards_the_online_answer_of_every_step_once():
    loop = Loop(make())
    for k in range(5):
        loop.step(k)
    assert loop.sent == [("a", k) for k in range(5)]
    assert [(e.event, e.reason, e.standby) for e in loop.events] == [
        ("start", "", ""), ("standby_ready", "ready", "b")]


def test_a_missed_answer_changes_over_after_the_deadline_not_before():
    loop = Loop(make())
    for k in range(3):
        loop.step(k)
    loop.step(3, answer=("b",))
    fwd, _ = loop.wait(T - 0.05)
    assert fwd == [], "no changeover before the deadline"
    fwd, ev = loop.wait(0.1)
    assert fwd == [("b", 3)], "b's answer to the same step"
    change = [e for e in ev if e.event == "changeover"]
    assert len(change) == 1 and change[0].reason == "missed" and change[0].subject == "a"
    assert change[0].online == "b" and change[0].step == 3 and change[0].held_steps == 0
    assert change[0].standby == "" and change[0].changeovers == 1
    loop.step(4, answer=("b",))
    assert loop.sent[-1] == ("b", 4)


def test_a_late_answer_of_the_old_online_is_not_forwarded_again():
    loop = Loop(make())
    loop.step(0)
    loop.step(1, answer=("b",))
    loop.wait(T + 0.05)
    loop.sel.on_answer("a", 1, tau(1), ("a", 1), loop.now)
    loop.step(2, answer=("a", "b"))
    assert loop.sent == [("a", 0), ("b", 1), ("b", 2)]


def test_realtime_counts_the_steps_held_and_forwards_the_newest_answer():
    loop = Loop(make())
    loop.step(0)
    for k in range(1, 9):                 # states keep coming, a is dead
        loop.sel.on_state(k, loop.now)
        loop.sel.on_answer("b", k, tau(k), ("b", k), loop.now)
        loop.wait(0.1)
    ev = [e for e in loop.events if e.event == "changeover"]
    assert len(ev) == 1 and ev[0].held_steps == ev[0].step - 1
    assert loop.sent[0] == ("a", 0) and loop.sent[1] == ("b", ev[0].step)


@pytest.mark.parametrize("bad, reason", [([np.nan, 0.0, 0.0], "nonfinite"),
                                         ([0.0, 2.0e6, 0.0], "out_of_limits")])
def test_a_bad_tau_is_never_forwarded_and_changes_over_at_once(bad, reason):
    loop = Loop(make())
    loop.step(0)
    fwd, ev = loop.step(1, taus={"a": bad})
    assert fwd == [("b", 1)]
    assert [(e.event, e.reason) for e in ev] == [("changeover", reason)]
    # a stays out: a good answer from it later does not make it the standby again
    loop.step(2)
    assert loop.sel.standby(loop.now) == ""


def test_a_bad_tau_of_the_standby_disqualifies_it():
    loop = Loop(make())
    loop.step(0)
    _, ev = loop.step(1, taus={"b": [np.inf, 0, 0]})
    assert [(e.event, e.reason, e.subject) for e in ev] == [("standby_lost", "nonfinite", "b")]
    loop.step(2, answer=("b",))
    loop.wait(T + 0.1)
    assert loop.sent[-1] == ("a", 1), "no changeover to a disqualified standby"


def test_with_no_standby_the_online_answer_is_forwarded_whatever_it_is():
    loop = Loop(make())
    loop.step(0)
    loop.step(1, answer=("a",))
    loop.wait(T + 0.1)                  # b missed: no standby
    fwd, _ = loop.step(2, answer=("a",), taus={"a": [np.nan, 0, 0]})
    assert fwd == [("a", 2)]


def test_unhealthy_heartbeat_changes_over_and_a_healthy_one_restores_the_standby():
    loop = Loop(make())
    sel = loop.sel
    for name in "ab":
        sel.on_heartbeat(name, 1, True, True, -1, "", loop.now)
    loop.step(0)
    sel.on_heartbeat("a", 1, False, True, 0, "input rejected", loop.now)
    fwd, ev = loop.step(1)
    assert fwd == [("b", 1)]
    assert ev[0].event == "changeover" and ev[0].reason == "unhealthy"
    sel.on_heartbeat("a", 1, True, True, 1, "", loop.now)
    sel.on_heartbeat("b", 1, True, True, 1, "", loop.now)
    loop.collect()
    assert sel.standby(loop.now) == "a"


def test_a_silent_heartbeat_changes_over_before_the_answer_deadline():
    loop = Loop(make())
    sel = loop.sel
    sel.on_heartbeat("a", 1, True, True, -1, "", 0.0)
    sel.on_heartbeat("b", 1, True, True, -1, "", 0.0)
    loop.step(0)
    loop.sel.on_state(1, loop.now)
    sel.on_answer("b", 1, tau(1), ("b", 1), loop.now)
    t = 0.0
    while t < HB + 0.05:                 # b keeps beating, a has stopped
        t += 0.02
        sel.on_heartbeat("b", 1, True, True, 1, "", loop.now + t)
        sel.poll(loop.now + t)
    fwd, ev = loop.collect()
    assert fwd == [("b", 1)] and ev[-1].reason == "heartbeat"


def test_a_restarted_controller_is_standby_only_once_it_says_it_is_synced():
    loop = Loop(make())
    sel = loop.sel
    loop.beating = {"a": 1, "b": 1}
    loop.wait(0.05)
    loop.step(0)
    del loop.beating["a"]                  # a dies
    loop.step(1, answer=("b",))
    loop.wait(T)
    assert sel.online == "b" and loop.sent[-1] == ("b", 1)
    # a new incarnation of a: not synced yet, its answers do not make it the standby
    loop.beat("a", 2, synced=False)
    loop.step(2)
    loop.beat("a", 2, synced=False)
    assert sel.standby(loop.now) == ""
    loop.collect()
    loop.beat("a", 2, synced=True)
    _, ev = loop.collect()
    assert [(e.event, e.reason, e.standby) for e in ev] == [("standby_ready", "rejoined", "a")]
    # b dies: back to a
    loop.beating = {"a": 2}
    loop.step(3, answer=("a",))
    loop.wait(T + 0.1)
    assert loop.sent[-1] == ("a", 3) and sel.online == "a"
    assert [e.reason for e in loop.events if e.event == "changeover"] == ["heartbeat"] * 2


def test_a_member_that_only_missed_recovers_when_it_catches_up():
    loop = Loop(make())
    sel = loop.sel
    loop.step(0)
    loop.step(1, answer=("a",))
    loop.wait(T + 0.1)                 # b missed step 1
    assert sel.standby(loop.now) == ""
    sel.on_heartbeat("b", 1, True, True, 0, "", loop.now)      # still behind
    assert sel.standby(loop.now) == ""
    loop.sel.on_answer("b", 1, tau(1), ("b", 1), loop.now)
    sel.on_heartbeat("b", 1, True, True, 1, "", loop.now)
    loop.collect()
    assert sel.standby(loop.now) == "b"
    assert loop.events[-1].event == "standby_ready" and loop.events[-1].reason == "recovered"


def test_at_the_start_a_step_goes_out_once_both_answered_it_or_after_the_startup_timeout():
    loop = Loop(make())
    fwd, _ = loop.step(0, answer=("b",))
    assert fwd == []
    loop.wait(1.0)
    assert loop.sent == [], "no changeover in the start phase"
    loop.sel.on_answer("a", 0, tau(0), ("a", 0), loop.now)
    loop.collect()
    assert loop.sent == [("a", 0)]
    alone = Loop(make())
    alone.step(0, answer=("a",))
    alone.wait(4.9)
    assert alone.sent == []
    alone.wait(0.2)
    assert alone.sent == [("a", 0)]


def test_a_resent_state_is_answered_again():
    loop = Loop(make())
    loop.step(0)
    loop.sel.on_state(0, loop.now)
    fwd, _ = loop.collect()
    assert fwd == [("a", 0)]


def test_differing_answers_raise_one_diverged_event_and_no_changeover():
    loop = Loop(make())
    loop.step(0)
    _, ev = loop.step(1, taus={"b": [1.0, 2.0, 3.0]})
    assert [e.event for e in ev] == ["diverged"]
    loop.step(2, taus={"b": [1.0, 2.0, 3.0]})
    assert loop.sel.online == "a" and loop.sent[-1] == ("a", 2)


def test_tau_problem():
    assert tau_problem([0, 0, 0], -TAU_MAX, TAU_MAX) is None
    assert tau_problem(TAU_MAX, -TAU_MAX, TAU_MAX) is None
    assert tau_problem([np.nan, 0, 0], -TAU_MAX, TAU_MAX) == "nonfinite"
    assert tau_problem([0, 0], -TAU_MAX, TAU_MAX) == "nonfinite"
    assert tau_problem([0, 0, -1.01e7], -TAU_MAX, TAU_MAX) == "out_of_limits"
