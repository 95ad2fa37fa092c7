"""A redundant controller pair in the in-memory loop: who answered, and when it changed over.

Over ROS (scripts/run_case.sh --redundant, case 4) two controllers run the same law on the
same inputs and the command selector forwards the online one's answer. In the loop without
ROS the law is computed once: both members would compute the same numbers, bit for bit
(tests/test_redundancy_ros.py shows it over ROS), so a fault of one member (a crash, a
non-finite or out-of-limit answer, an unhealthy report) leaves the trajectory unchanged,
which is the point of the pair. ``PairModel`` runs the selector's own rules
(dps_control.selector) on a virtual clock to say what the selector would do at each step:
at step k every live member answers (a faulted one as its fault makes it), the deadlines
of that step pass before step k + 1, and the forwarded answer must be the law's. The events
are those selector/status reports (time, from, to, reason; held_steps 0 as in lockstep).

A crashed member stays down here (run_case restarts it and it rejoins once its process is
up, a matter of wall time this loop has no clock for), so faults of both members, a double
failure beyond DP class 2's single one, are refused.
"""
import numpy as np
from dps_common import stamps
from dps_common.faults import (LIMITS_FACTOR, PAIR, check_targets, controller_faults,
                               format_fault)
from dps_control.selector import Selector, SelectorSettings

__all__ = ["PairModel", "FAULT_TARGETS", "check_pair_faults"]

#: fault targets the pair models (dps_common.faults.Fault.target kinds)
FAULT_TARGETS = ("controller",)
STEP_S = 1.0        # virtual wall time of one step (s): every deadline passes within it
BEATS = (0.25, 0.5, 0.75)   # within a step: heartbeats of the live members, then a poll


def check_pair_faults(sc, faults):
    """Raise a one-line ValueError for controller faults the scenario cannot model."""
    mine = controller_faults(faults)
    if not mine:
        return
    if not getattr(sc, "redundant", False):
        raise ValueError(f"'{format_fault(mine[0])}': scenario {sc.name} has no redundant "
                         f"controller pair (case 4 has; run_case.sh --redundant over ROS)")
    check_targets(mine, controllers=PAIR)
    if len({f.controller for f in mine}) > 1:
        raise ValueError(f"'{format_fault(mine[0])}' and '{format_fault(mine[-1])}': faults "
                         f"of both controllers of the pair are a double failure (DP class 2 "
                         f"covers one)")


class PairModel:
    """The selector of a redundant pair, stepped with the loop (see the module docstring).

    Virtual wall time: step k's state and answers come at k * STEP_S, every live member
    beats then and at BEATS of the step, each followed by a check of the deadlines (the
    selector's default settings, as command_selector has them), so a crash is noticed by its
    silent heartbeat within the step, as over ROS.
    """

    def __init__(self, sc, tau_min, tau_max, batch):
        check_pair_faults(sc, sc.faults)
        self.dt = sc.dt
        self.faults = controller_faults(sc.faults)
        self.tau_max = np.asarray(tau_max, dtype=float)
        self.selectors = [Selector(SelectorSettings(), tau_min, tau_max) for _ in range(batch)]
        self.events = [[] for _ in range(batch)]
        self.down = set()

    def _member(self, name, t, tau):
        """(alive, healthy, answer) of member ``name`` at time t under its faults."""
        healthy = True
        for f in self.faults:
            if f.controller != name or not f.active(t):
                continue
            if f.mode == "crash":
                self.down.add(name)
            elif f.mode == "nonfinite":
                tau = np.full(3, np.nan)
            elif f.mode == "limits":
                tau = LIMITS_FACTOR * self.tau_max
            elif f.mode == "unhealthy":
                healthy = False
        return name not in self.down, healthy, tau

    def step(self, k, tau):
        """Step k with the law's answer tau (B, 3); raise if the pair would not give it."""
        t = stamps.step_time(k, self.dt)
        now = k * STEP_S
        for b, sel in enumerate(self.selectors):
            sel.on_state(k, now)
            health = {}
            for name in PAIR:
                alive, healthy, value = self._member(name, t, tau[b])
                if alive:
                    health[name] = healthy
                    sel.on_heartbeat(name, 1, healthy, True, k - 1, "", now)
                    sel.on_answer(name, k, value, (name, value), now)
            for beat in BEATS:
                for name, healthy in health.items():
                    sel.on_heartbeat(name, 1, healthy, True, k, "", now + beat * STEP_S)
                sel.poll(now + beat * STEP_S)
            forwards, events = sel.take()
            self.events[b] += [_event(e, self.dt) for e in events]
            if not forwards:
                raise ValueError(f"step {k}: no controller of the pair answered (both down)")
            if not np.array_equal(forwards[-1][1], tau[b]):
                raise ValueError(f"step {k}: the selector forwarded {forwards[-1][1]} of "
                                 f"{forwards[-1][0]}, not the law's answer {tau[b]}")


def _event(e, dt):
    """Return a selector event as the dict a bag's selector/status gives (dps_eval)."""
    return {"step": e.step, "time_s": stamps.step_time(e.step, dt), "event": e.event,
            "reason": e.reason, "online": e.online, "standby": e.standby,
            "subject": e.subject, "held_steps": e.held_steps}
