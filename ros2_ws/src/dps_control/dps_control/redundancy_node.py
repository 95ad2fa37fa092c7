"""A controller's side of a redundant pair: heartbeat, state service, rejoin and faults.

``PairMember(node)`` serves a ControlNode (dps_control.control_node) whose ``pair_name`` is
a or b (namespace controller_a / controller_b; '' = not in a pair: nothing is created). It
publishes ``controller/heartbeat`` (dps_msgs/ControllerHeartbeat) every
``heartbeat_period_s`` of wall time and when its health changes, and serves
``controller/get_state`` (dps_msgs/GetControllerState): the law's ``export_state()`` and
the node's hold memory after its last complete step. A fresh controller is synced while it
answers 0, 1, 2, ... without a gap; one started with ``rejoin:=true`` buffers what it
receives, asks the other member (``peer_service``, default
``<parent namespace>/controller_<other>/controller/get_state``) until its buffers follow on
from that state's step, takes it over (another law, layout or configuration is refused in
one line) and answers from the next step, bit for bit like the online one.

Faults (parameter ``faults``, dps_common.faults, this member's only), from the first state at
or after ``time_s``: ``crash`` SIGKILLs the process (sharing a process: leaves the graph),
``nonfinite`` answers NaN, ``limits`` LIMITS_FACTOR x tau_max, ``unhealthy`` reports itself
unhealthy (until ``until_s`` where given).
"""
import os
import signal
import time
from dataclasses import dataclass

import numpy as np
from dps_common import faults as faultlib
from dps_common import topics
from dps_common.params import ParameterError
from dps_common.schema import setting
from dps_msgs.msg import ControllerHeartbeat
from dps_msgs.srv import GetControllerState

from dps_control import pairstate
from dps_control.controllers import STATE_VERSION

ASK_TIMEOUT_S = 5.0     # rejoin: a state request unanswered this long is asked again


@dataclass
class PairSettings:
    """Settings of a controller as a member of a redundant pair."""

    pair_name: str = setting("", "this controller's name in a redundant pair ('' = none)",
                             choices=("",) + faultlib.PAIR)
    heartbeat_period_s: float = setting(0.05, "period of controller/heartbeat (wall time)",
                                        "s", above=0.0, max=10.0)
    rejoin: bool = setting(False, "take the other member's state before answering (a "
                           "controller restarted during the run)")
    peer_service: str = setting("", "the other member's state service ('' = <parent "
                                "namespace>/controller_<other>/controller/get_state)")


def default_peer_service(namespace, name):
    """``<parent of namespace>/controller_<other>/controller/get_state``."""
    other = faultlib.PAIR[1] if name == faultlib.PAIR[0] else faultlib.PAIR[0]
    parent = namespace.rstrip("/").rpartition("/")[0]
    return f"{parent}/{topics.pair_namespace(other)}/{topics.STATE_SERVICE}"


class PairMember:
    """The pair side of one ControlNode (see the module docstring)."""

    def __init__(self, node, shared_process=False):
        self.node = node
        self.settings = s = node.declare_settings(PairSettings)
        self.shared_process = shared_process
        self._faults(node.declare_faults("time_s=1800 controller=a mode=crash"))
        self.enabled = bool(s.pair_name)
        self.name = s.pair_name
        self.crashed = False
        self.rejoining = bool(s.rejoin) and self.enabled
        self.synced = not self.rejoining
        self.expected = None if self.rejoining else 0      # next step to answer
        self.detail = "rejoining: waiting for the other member's state" if \
            self.rejoining else ""
        self.healthy = True
        self.t = 0.0
        if not self.enabled:
            return
        self.incarnation = (time.time_ns() ^ (os.getpid() << 32)) & (2**64 - 1)
        self.sequence = 0
        self.beat = ControllerHeartbeat()
        self.beat.name = self.name
        self.beat.incarnation = self.incarnation
        self.pub = node.counted_publisher(ControllerHeartbeat, topics.HEARTBEAT,
                                          topics.publisher_qos())
        self.service = node.create_service(GetControllerState, topics.STATE_SERVICE,
                                           self.on_get_state)
        node.create_timer(s.heartbeat_period_s, self.on_timer)
        self.peer = s.peer_service or default_peer_service(node.get_namespace(), self.name)
        self.future, self.asked_at, self.refusals = None, None, 0
        if self.rejoining:
            self.client = node.create_client(GetControllerState, self.peer)
            node.get_logger().info(f"rejoin: waiting for the state of {self.peer}")

    def _faults(self, faults):
        other = [f for f in faults if f.controller is None]
        if other:
            raise ParameterError(f"parameter 'faults' = {self.node.fault_text}: a controller "
                                 f"takes controller faults only, not "
                                 f"'{faultlib.format_fault(other[0])}'")
        for f in faults:
            if f.controller != self.settings.pair_name:
                raise ParameterError(f"parameter 'faults': '{faultlib.format_fault(f)}' names "
                                     f"controller {f.controller}, this one is "
                                     f"{self.settings.pair_name or 'not in a pair'} "
                                     f"(pair_name)")
        self.faults = faults

    # -- hooks of the control node -----------------------------------------------------
    def may_answer(self):
        """Return False while rejoining or after a crash (the node only buffers)."""
        return not (self.rejoining or self.crashed)

    def before_answer(self, step, t):
        """Apply the faults acting at time t (s); return False if the node must not answer."""
        self.t = t
        if any(f.mode == "crash" and f.active(t) for f in self.faults) and not self.crashed:
            self.crash(step)
        healthy = not any(f.mode == "unhealthy" and f.active(t) for f in self.faults)
        if healthy != self.healthy:
            self.healthy = healthy
            self.send_heartbeat()
        return not self.crashed

    def output(self, t, tau, tau_cmd):
        """Return the answer (tau, tau_cmd) as the faults acting at t make it."""
        for f in self.faults:
            if f.active(t) and f.mode == "nonfinite":
                return np.full(3, np.nan), np.full(3, np.nan)
            if f.active(t) and f.mode == "limits":
                big = faultlib.LIMITS_FACTOR * self.node.controller.tau_max
                return big.copy(), big.copy()
        return tau, tau_cmd

    def answered(self, step):
        """Count an answer: a step out of sequence means the state is no longer the pair's."""
        if not self.enabled:
            return
        if self.expected is not None and step != self.expected and self.synced:
            self.synced = False
            self.detail = (f"answered step {step} after {self.expected - 1}: steps skipped, "
                           f"its state is no longer the pair's (restart it with "
                           f"rejoin:=true)")
            self.node.get_logger().warn(self.detail)
            self.send_heartbeat()
        self.expected = step + 1

    # -- heartbeat ------------------------------------------------------------------------
    def on_timer(self):
        """Heartbeat; while rejoining, the next step of the rejoin."""
        if self.crashed:
            return
        if self.rejoining:
            self._rejoin()
        self.send_heartbeat()

    def send_heartbeat(self):
        """Publish one heartbeat now."""
        b = self.beat
        topics.stamp_from_seconds(b.header.stamp, time.time())
        self.sequence += 1
        b.sequence = self.sequence
        last = self.node.last_step
        b.last_step = -1 if last is None else int(last)
        b.healthy = self.healthy
        b.synced = self.synced
        b.detail = self.detail if not self.healthy or not self.synced else ""
        if not self.healthy:
            b.detail = "reports itself unhealthy (fault)"
        self.pub.publish(b)

    # -- the state -------------------------------------------------------------------------
    def config(self):
        """config_text of this controller (what a state's sender must share)."""
        n = self.node
        return pairstate.config_text(n.name, n.dt, n.vessel, n.controller.gains,
                                     n.settings.actuation)

    def complete_step(self):
        """Return the last step whose update is complete (-1: none)."""
        n = self.node
        last = -1 if n.last_step is None else n.last_step
        return min(last, n.applied_step) if n.thrusters else last

    def on_get_state(self, request, response):
        """Service: the state after the last complete step (ok False while not synced)."""
        if not self.synced or self.crashed:
            response.ok = False
            response.detail = self.detail or "not synced"
            return response
        n = self.node
        arrays = {f"law.{k}": v for k, v in n.controller.export_state().items()
                  if k not in ("version", "law")}
        if n.last_valid is not None:
            t, tau, tau_cmd, sat = n.last_valid
            arrays["node.hold"] = np.concatenate([[t], tau, tau_cmd, np.asarray(sat, float)])
        st = response.state
        st.layout_version = pairstate.LAYOUT_VERSION
        st.state_version = STATE_VERSION
        st.law, st.config, st.step = n.name, self.config(), int(self.complete_step())
        names, ndims, dims, data = pairstate.pack(arrays)
        st.names, st.ndims, st.dims, st.data = names, ndims, dims, data.tolist()
        response.ok, response.detail = True, ""
        n.get_logger().info(f"state of step {st.step} given to {request.requester or '?'}")
        return response

    def _rejoin(self):
        n = self.node
        now = time.monotonic()
        if self.future is not None:
            if not self.future.done():
                if now - self.asked_at > ASK_TIMEOUT_S:
                    self.future = None
                return
            response, self.future = self.future.result(), None
            if response is not None:
                self._take(response)
            return
        buffers = [n.states, n.references] + ([n.allocations] if n.thrusters else [])
        if any(not b for b in buffers) or not self.client.service_is_ready():
            return
        request = GetControllerState.Request()
        request.requester = f"{n.get_namespace().rstrip('/')}/{n.get_name()}"
        self.future, self.asked_at = self.client.call_async(request), now

    def _take(self, response):
        """Take the state over once the buffers follow on from its step."""
        n = self.node
        if not response.ok:
            self.refusals += 1
            if self.refusals == 1:
                n.get_logger().warn(f"rejoin: {self.peer} cannot give its state yet: "
                                    f"{response.detail}")
            return
        st = response.state
        if st.layout_version != pairstate.LAYOUT_VERSION:
            n.fail(f"rejoin: state layout {st.layout_version} from {self.peer}, this "
                   f"controller reads layout {pairstate.LAYOUT_VERSION}")
            return
        difference = pairstate.config_difference(self.config(), st.config)
        if difference:
            n.fail(f"rejoin: refused the state of {self.peer}: {difference}")
            return
        c = int(st.step)
        buffers = [n.states, n.references] + ([n.allocations] if n.thrusters else [])
        if any(min(b) > c + 1 for b in buffers):
            return                          # a gap: ask again (the other one is further on)
        try:
            arrays = pairstate.unpack(st.names, st.ndims, st.dims, st.data)
            law = {k[4:]: v for k, v in arrays.items() if k.startswith("law.")}
            n.controller.import_state({"version": st.state_version, "law": st.law, **law})
        except ValueError as exc:
            n.fail(f"rejoin: refused the state of {self.peer}: {' '.join(str(exc).split())}")
            return
        hold = arrays.get("node.hold")
        n.last_valid = None if hold is None else (float(hold[0]), hold[1:4], hold[4:7],
                                                  hold[7:10].astype(bool))
        n.last_step = None if c < 0 else c
        n.applied_step = c
        for buf in buffers:             # what the state already holds
            for k in [k for k in buf if k <= c]:
                del buf[k]
        self.rejoining, self.synced, self.detail, self.expected = False, True, "", c + 1
        n.get_logger().info(f"rejoined: took the state of step {c} from {self.peer}")
        n.drain()

    # -- crash ----------------------------------------------------------------------------
    def crash(self, step):
        """Fault crash at ``step``: SIGKILL the process, or leave the graph when shared."""
        self.node.get_logger().error(f"fault: crash at step {step}")
        if not self.shared_process:
            os.kill(os.getpid(), signal.SIGKILL)
        self.crashed = True
        n = self.node
        n._counted = []   # SuiteNode.close: no publisher left to wait for
        for kind, destroy in (("publishers", n.destroy_publisher),
                              ("subscriptions", n.destroy_subscription),
                              ("timers", n.destroy_timer), ("services", n.destroy_service),
                              ("clients", n.destroy_client)):
            for entity in list(getattr(n, kind)):
                destroy(entity)
