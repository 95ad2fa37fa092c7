"""Command selector of a redundant controller pair: which answer becomes `tau` (pure).

Two controllers, "a" and "b", run the same deterministic law on the same inputs and both
answer every state; the selector forwards the online one's answer and changes over to the
standby when the online one misses its answer (none within ``answer_timeout_s`` of wall
time after the state: ``missed``; no heartbeat within ``heartbeat_timeout_s`` once it sent
one: ``heartbeat``), answers a non-finite or out-of-limit tau (``nonfinite``,
``out_of_limits``) or reports itself unhealthy (``unhealthy``). The standby is a member that
answered, is not disqualified and, with heartbeats, says it is healthy and synced. One that
missed comes back when caught up (``recovered``), one that answered a bad tau only as a
restarted incarnation that took the online one's state (``rejoined``). Until both answered
a first step together a step goes out only once both answered it (``startup_timeout_s``);
with no standby the online answers go out whatever they are; two differing valid answers
raise ``diverged``. Rules and reasons in full: docs/redundancy.md.

Every call takes the wall time ``now`` (s, monotonic); ``take()`` returns what to publish:
the answers to forward (their payloads, in order) and the status events (SelectorStatus).
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
from dps_common import schema
from dps_common.faults import PAIR
from dps_common.schema import setting

__all__ = ["PAIR", "SelectorSettings", "Event", "Selector", "tau_problem"]

KEEP = 256             # answers kept per member
MAX_STATES = 100000    # arrival times kept at most (the deadlines need the recent ones)
#: reasons that disqualify a member until a new incarnation of it rejoins
BAD_ANSWER = ("nonfinite", "out_of_limits")


@dataclass
class SelectorSettings:
    """Settings of the command selector (wall times: the deadlines are on the machine)."""

    initial: str = setting("a", "the controller online at the start", choices=PAIR)
    answer_timeout_s: float = setting(0.5, "the online controller misses a step when its "
                                      "answer has not come this long after the state",
                                      "s", above=0.0, max=60.0, live=True)
    heartbeat_timeout_s: float = setting(0.3, "a controller that sent heartbeats misses "
                                         "when none came for this long", "s", above=0.0,
                                         max=60.0, live=True)
    startup_timeout_s: float = setting(10.0, "at the start, wait this long for both "
                                       "controllers to answer the same step, then go on "
                                       "with one", "s", min=0.0, max=600.0)


@dataclass
class Event:
    """One selector status (dps_msgs/SelectorStatus; see its .msg for the fields)."""

    step: int
    event: str
    reason: str
    online: str
    standby: str
    subject: str = ""
    held_steps: int = 0
    changeovers: int = 0
    detail: str = ""


@dataclass
class _Member:
    name: str
    answers: OrderedDict = field(default_factory=OrderedDict)  # step -> (tau, payload, problem)
    first_step: int | None = None
    last_step: int | None = None
    incarnation: int | None = None
    beat_at: float | None = None
    healthy: bool = True
    synced: bool | None = None      # None: no heartbeat yet
    detail: str = ""
    failed: str | None = None       # why it may not take over (None: it may)
    back: str = ""                  # why it may again (rejoined, recovered), once


def tau_problem(tau, tau_min, tau_max):
    """Return "nonfinite", "out_of_limits" or None for one tau (3,) against the limits."""
    tau = np.asarray(tau, dtype=float)
    if tau.shape != (3,) or not np.isfinite(tau).all():
        return "nonfinite"
    tol = 1e-9 * (np.abs(tau_max) + np.abs(tau_min)) + 1e-9
    if np.any(tau > tau_max + tol) or np.any(tau < tau_min - tol):
        return "out_of_limits"
    return None


class Selector:
    """The changeover logic (see the module docstring)."""

    def __init__(self, settings, tau_min, tau_max):
        self.settings = schema.validate(settings, "selector")
        self.tau_min = np.asarray(tau_min, dtype=float)
        self.tau_max = np.asarray(tau_max, dtype=float)
        self.members = {n: _Member(n) for n in PAIR}
        self.online = self.settings.initial
        self.current = -1                 # newest step seen (state or answer)
        self.state_at = OrderedDict()     # step -> wall time its state arrived (recent)
        self.newest_state = -1
        self.first_state_at = None
        self.forwarded = None             # (step, member, payload) forwarded last
        self.first_forwarded = None
        self.paired = False
        self.change = None                # changeover waiting for its first forward
        self.changeovers = 0
        self.diverged = False
        self._standby = ""
        self._forwards, self._events = [], []
        self._emit(None, "start", "", f"{self.online} online")

    # -- what the node reads -------------------------------------------------------------
    def take(self):
        """Return (payloads to forward, events) gathered since the last call."""
        out = (self._forwards, self._events)
        self._forwards, self._events = [], []
        return out

    def standby(self, now):
        """Name of the member ready to take over, or ""."""
        other = self.members[self._other(self.online)]
        return other.name if self._available(other, now) else ""

    @property
    def done(self):
        """The step forwarded last (-1: none yet)."""
        return self.forwarded[0] if self.forwarded else -1

    # -- inputs --------------------------------------------------------------------------
    def on_state(self, step, now):
        """Take a state (the deadlines count from here); answer a repeat again."""
        if step <= self.newest_state:
            if step == self.done:       # a resent state whose answer went out already
                self._forwards.append(self.forwarded[2])
            return
        self.newest_state = step
        if self.first_state_at is None:
            self.first_state_at = now
        self.current = max(self.current, step)
        self.state_at[step] = now
        horizon = 2.0 * self.settings.answer_timeout_s
        while len(self.state_at) > MAX_STATES or len(self.state_at) > 1 and (
                next(iter(self.state_at)) <= self.done and
                now - next(iter(self.state_at.values())) > horizon):
            self.state_at.popitem(last=False)
        self._advance(now)

    def on_answer(self, name, step, tau, payload, now):
        """Take member ``name``'s answer to ``step`` (payload: the message to forward)."""
        m = self.members[name]
        if m.last_step is not None and step <= m.last_step:
            return              # a repeat, or older than an answer taken (steps ascend)
        problem = tau_problem(tau, self.tau_min, self.tau_max)
        m.answers[step] = (np.array(tau, dtype=float), payload, problem)
        while len(m.answers) > KEEP:
            m.answers.popitem(last=False)
        m.first_step = step if m.first_step is None else m.first_step
        m.last_step = step if m.last_step is None else max(m.last_step, step)
        self.current = max(self.current, step)
        if problem and m.failed is None:
            self._fail(m, problem, f"{name} answered step {step} with tau "
                                   f"{np.asarray(tau, dtype=float).tolist()}", now)
        self._check_divergence(step, now)
        self._advance(now)

    def on_heartbeat(self, name, incarnation, healthy, synced, last_step, detail, now):
        """Take a heartbeat: liveness, health, sync (a new incarnation: a restart)."""
        m = self.members[name]
        if m.incarnation is not None and incarnation != m.incarnation:
            # a restarted process: nothing of the old one holds until it says it is synced
            m.answers.clear()
            m.first_step = m.last_step = None
            m.failed = "restarted"
        m.incarnation = incarnation
        m.beat_at = now
        m.healthy, m.synced, m.detail = bool(healthy), bool(synced), str(detail)
        if m.failed in ("restarted", "missed", "heartbeat") and m.synced and m.healthy \
                and last_step >= self.newest_state:
            # synced and caught up: its state is the pair's (it computed every step)
            m.back = "rejoined" if m.failed == "restarted" else "recovered"
            m.failed = None
        if name == self.online and not m.healthy:
            self._online_lost("unhealthy", f"{name} reports itself unhealthy: {m.detail}", now)
        self._advance(now)

    def poll(self, now):
        """Check the deadlines (call often, e.g. every 20 ms)."""
        s = self.settings
        for m in self.members.values():
            if m.failed is None and m.beat_at is not None and \
                    now - m.beat_at > s.heartbeat_timeout_s:
                self._fail(m, "heartbeat", f"no heartbeat of {m.name} for "
                                           f"{now - m.beat_at:.3f} s", now)
        if not self.paired and self.first_state_at is not None and \
                now - self.first_state_at > s.startup_timeout_s:
            self.paired = True
        due = newest = None                 # oldest unforwarded and newest late state
        for k, at in self.state_at.items():
            if now - at <= s.answer_timeout_s:
                break
            newest = k
            if due is None and k > self.done:
                due = k
        online = self.members[self.online]
        if self.paired and due is not None and online.failed is None and \
                due not in online.answers:
            self._fail(online, "missed", f"{online.name} gave no answer to step {due} "
                                         f"within {s.answer_timeout_s:g} s", now)
        other = self.members[self._other(self.online)]
        if newest is not None and other.failed is None and other.last_step is not None and \
                other.last_step < newest:
            self._fail(other, "missed", f"standby {other.name} gave no answer to step "
                                        f"{newest} within {s.answer_timeout_s:g} s", now)
        self._advance(now)

    # -- the logic -----------------------------------------------------------------------
    @staticmethod
    def _other(name):
        return PAIR[1] if name == PAIR[0] else PAIR[0]

    def _available(self, m, now):
        if m.failed is not None or m.last_step is None or not m.healthy:
            return False
        if m.synced is None:            # no heartbeats: it answered the pair's first step
            return self.first_forwarded is None or m.first_step <= self.first_forwarded
        return m.synced and now is not None and \
            now - m.beat_at <= self.settings.heartbeat_timeout_s

    def _fail(self, m, reason, detail, now):
        m.failed = reason
        if m.name == self.online:
            self._online_lost(reason, detail, now)
        else:
            self._standby_changed(now, reason, detail)

    def _online_lost(self, reason, detail, now):
        """Change over to the standby if there is one (else stay, saying so once)."""
        if self.change is not None:
            return
        new = self.standby(now)
        if not new:
            self._standby_changed(now, reason, detail)
            return
        self.change = (self.online, reason, detail, self.done)
        self.online = new
        self.changeovers += 1

    def _standby_changed(self, now, reason="", detail=""):
        standby = self.standby(now)
        if standby == self._standby or self.change is not None:
            return      # (a changeover's own event says who is standby)
        other = self.members[self._other(self.online)]
        if standby:
            why, other.back = other.back or "ready", ""
            self._emit(now, "standby_ready", why, detail or f"{standby} is ready", other.name)
        else:
            self._emit(now, "standby_lost", reason or other.failed or "", detail or
                       f"{other.name}: {other.detail or other.failed or 'not ready'}",
                       other.name)

    def _emit(self, now, event, reason, detail, subject="", held=0, step=None):
        self._standby = self.standby(now) if now is not None else ""
        self._events.append(Event(max(self.current, 0) if step is None else step, event,
                                  reason, self.online, self._standby, subject, held,
                                  self.changeovers, " ".join(str(detail).split())))

    def _check_divergence(self, step, now):
        a, b = (self.members[n].answers.get(step) for n in PAIR)
        if self.diverged or a is None or b is None or a[2] or b[2]:
            return
        if not np.array_equal(a[0], b[0]):
            self.diverged = True
            self._emit(now, "diverged", "", f"a and b answered step {step} differently: "
                                            f"{a[0].tolist()} and {b[0].tolist()}", step=step)

    def _advance(self, now):
        """Forward the online member's newest answer that is due, if any."""
        online = self.members[self.online]
        if online.failed is not None and self.change is None and self.standby(now):
            self._online_lost(online.failed, f"{online.name} is out ({online.failed}); "
                                             f"{self.standby(now)} is ready", now)
            online = self.members[self.online]
        step = next(reversed(online.answers), None)      # its newest answer
        if step is not None and step > self.done:
            problem = online.answers[step][2]
            if problem and self.change is None and self.standby(now):
                self._online_lost(problem, f"{online.name} answered step {step} badly", now)
                return self._advance(now)
            if self.paired or self._both_answered(step):
                self._forward(step, online, now)
        self._standby_changed(now)

    def _both_answered(self, step):
        if all(step in self.members[n].answers for n in PAIR):
            self.paired = True
        return self.paired

    def _forward(self, step, member, now):
        payload = member.answers[step][1]
        self.forwarded = (step, member.name, payload)
        if self.first_forwarded is None:
            self.first_forwarded = step
        self._forwards.append(payload)
        if self.change is not None:
            old, reason, detail, last = self.change
            self.change = None
            held = max(0, step - last - 1) if last >= 0 else 0
            self._emit(now, "changeover", reason, detail, old, held, step)
