"""command_selector: the online controller of a redundant pair answers the plant (ROS node).

Subscribes `state` (dps_msgs/VesselState: the deadlines count from its arrival) and, for
each member n of the pair (a, b), `controller_<n>/tau` (dps_msgs/ControlForce),
`controller_<n>/controller/status` (dps_msgs/ControllerStatus) and
`controller_<n>/controller/heartbeat` (dps_msgs/ControllerHeartbeat). Publishes `tau` (the
online member's answer, the message as it came), `controller/status` (the online member's
status of each forwarded step), `tau_wrench` (the mirror of tau, every `wrench_every`
steps) and `selector/status` (dps_msgs/SelectorStatus, at every change; each is logged).
The changeover rules are dps_control.selector's; this node only translates messages and
passes the wall time (monotonic) in, polling the deadlines every POLL_S.

Parameters: `dt`, the nominal vessel's `tau_min`/`tau_max` (the limits a tau must keep),
SelectorSettings (`initial`, `answer_timeout_s`, `heartbeat_timeout_s` (live),
`startup_timeout_s`) and SelectorNodeSettings (`wrench_every` live, `body_frame`).
"""
import time
from collections import OrderedDict
from dataclasses import dataclass

from dps_common import topics
from dps_common.faults import PAIR
from dps_common.marine import Timing, VesselConfig
from dps_common.node import SuiteNode, run
from dps_common.schema import setting
from dps_msgs.msg import (
    ControlForce,
    ControllerHeartbeat,
    ControllerStatus,
    SelectorStatus,
    VesselState,
)
from geometry_msgs.msg import WrenchStamped

from dps_control.selector import Selector, SelectorSettings

NAME = "command_selector"
POLL_S = 0.02
KEEP_STATUS = 256     # statuses kept per member until forwarded


@dataclass
class SelectorNodeSettings:
    """Settings of the selector node itself (the changeover rules: SelectorSettings)."""

    wrench_every: int = setting(1, "publish the wrench mirror of the forwarded tau at the "
                                "steps k with k % wrench_every == 0 (0 = never)", min=0,
                                max=1000000, live=True)
    body_frame: str = setting(topics.BODY_FRAME, "frame id of the wrench mirror")


class SelectorNode(SuiteNode):
    """Thin ROS wrapper of dps_control.selector.Selector."""

    SETTINGS = ((Timing, ""), (VesselConfig, ""), (SelectorSettings, ""),
                (SelectorNodeSettings, ""))

    def __init__(self, **node_kwargs):
        super().__init__(NAME, **node_kwargs)
        self.dt = self.declare_settings(Timing).dt
        vessel = self.declare_settings(VesselConfig)
        rules = self.declare_settings(SelectorSettings, apply=self._set_rules)
        self.settings = self.declare_settings(SelectorNodeSettings, apply=self._set_node)
        self.selector = Selector(rules, vessel.tau_min, vessel.tau_max)
        qos_out, qos_in = topics.publisher_qos(), topics.subscription_qos()
        self.pub_tau = self.counted_publisher(ControlForce, topics.TAU, qos_out)
        self.pub_status = self.counted_publisher(ControllerStatus, topics.STATUS, qos_out)
        self.pub_wrench = self.counted_publisher(WrenchStamped, topics.WRENCH, qos_out)
        self.pub_selector = self.counted_publisher(SelectorStatus, topics.SELECTOR_STATUS,
                                                   qos_out)
        self.statuses = {n: OrderedDict() for n in PAIR}
        self.status_step = -1
        self.create_subscription(VesselState, topics.STATE, self.on_state, qos_in)
        for n in PAIR:
            ns = topics.pair_namespace(n)
            self.create_subscription(ControlForce, f"{ns}/{topics.TAU}",
                                     lambda m, n=n: self.on_tau(n, m), qos_in)
            self.create_subscription(ControllerStatus, f"{ns}/{topics.STATUS}",
                                     lambda m, n=n: self.on_status(n, m), qos_in)
            self.create_subscription(ControllerHeartbeat, f"{ns}/{topics.HEARTBEAT}",
                                     lambda m, n=n: self.on_heartbeat(n, m), qos_in)
        self.wrench = WrenchStamped()
        self.wrench.header.frame_id = self.settings.body_frame
        self.create_timer(POLL_S, self.on_poll)
        self.publish()
        self.get_logger().info(f"command selector ready: {rules.initial} online, answer "
                               f"deadline {rules.answer_timeout_s:g} s, heartbeat timeout "
                               f"{rules.heartbeat_timeout_s:g} s")

    def _set_rules(self, rules):
        self.selector.settings = rules

    def _set_node(self, settings):
        self.settings = settings

    # -- inputs --------------------------------------------------------------------------
    def on_state(self, msg):
        """Take a state: the deadlines of its step count from now."""
        if self.stamp_ok(msg, "state"):
            self.selector.on_state(msg.step, time.monotonic())
            self.publish()

    def on_tau(self, name, msg):
        """Take a member's answer."""
        self.selector.on_answer(name, msg.step, msg.tau, msg, time.monotonic())
        self.publish()

    def on_status(self, name, msg):
        """Keep a member's status; forward it once its step is forwarded."""
        buf = self.statuses[name]
        buf[msg.step] = msg
        while len(buf) > KEEP_STATUS:
            buf.popitem(last=False)
        self.forward_statuses()

    def on_heartbeat(self, name, msg):
        """Take a member's heartbeat."""
        self.selector.on_heartbeat(name, msg.incarnation, msg.healthy, msg.synced,
                                   msg.last_step, msg.detail, time.monotonic())
        self.publish()

    def on_poll(self):
        """Check the deadlines."""
        self.selector.poll(time.monotonic())
        self.publish()

    # -- outputs -------------------------------------------------------------------------
    def publish(self):
        """Publish what the selector decided: forwarded answers, then status events."""
        forwards, events = self.selector.take()
        every = self.settings.wrench_every
        for msg in forwards:
            self.pub_tau.publish(msg)
            if every and not msg.step % every:
                w = self.wrench
                w.header.stamp = msg.header.stamp
                w.wrench.force.x, w.wrench.force.y = float(msg.tau[0]), float(msg.tau[1])
                w.wrench.torque.z = float(msg.tau[2])
                self.pub_wrench.publish(w)
        for e in events:
            self.publish_event(e)
        if forwards:
            self.forward_statuses()

    def forward_statuses(self):
        """Forward the statuses of the forwarded steps, from the member online now."""
        done = self.selector.done
        buf = self.statuses[self.selector.online]
        for step in [k for k in buf if self.status_step < k <= done]:
            self.pub_status.publish(buf[step])
            self.status_step = step
        for b in self.statuses.values():
            for k in [k for k in b if k <= self.status_step]:
                del b[k]

    def publish_event(self, e):
        """Publish and log one selector status."""
        m = SelectorStatus()
        topics.stamp_from_seconds(m.header.stamp, e.step * self.dt)
        m.step, m.event, m.reason = int(e.step), e.event, e.reason
        m.online, m.standby, m.subject = e.online, e.standby, e.subject
        m.held_steps, m.changeovers, m.detail = int(e.held_steps), int(e.changeovers), e.detail
        self.pub_selector.publish(m)
        text = (f"{e.event}{' (' + e.reason + ')' if e.reason else ''} at step {e.step}: "
                f"online {e.online}, standby {e.standby or 'none'}"
                f"{', held ' + str(e.held_steps) + ' step(s)' if e.event == 'changeover' else ''}"
                f"; {e.detail}")
        if e.event in ("changeover", "standby_lost", "diverged"):
            self.get_logger().warn(text)
        else:   # (rclpy: one severity per call site)
            self.get_logger().info(text)


def main(args=None):
    """Entry point of command_selector."""
    raise SystemExit(run(SelectorNode, NAME, args))


if __name__ == "__main__":
    main()
