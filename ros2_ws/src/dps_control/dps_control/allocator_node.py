"""thrust_allocator: the controller's tau -> one command per thruster (dps_control.allocation).

Subscribes `tau` (dps_msgs/ControlForce) and `thrusters/state` (dps_msgs/ThrusterState:
measured thrust, angle and availability, from plant_node with actuation:=thrusters);
publishes, for every step k, `thrusters/allocation` (dps_msgs/ThrustAllocation: the demand,
the allocated force and the part not attained) and then `thrusters/command`
(dps_msgs/ThrusterCommand: rpm and angle per thruster), both stamped like state k.

Step k is answered once both the tau and the thrusters/state of step k are there, strictly
in step order (a lockstep run is deterministic and equals the in-memory loop's actuation
"thrusters"); a repeat is answered with the last answer again; availability is learnt from
thrusters/state. A tau holding NaN/Inf is rejected and zero allocated; a thrusters/state
of the wrong size or stamp stops the node with one line. Parameters: `dt`,
`thrusters_file` ('' = the vessel file's layout), the allocation (AllocatorConfig:
`solver`, `error_weight`, `priority`, `rate_factor`; read-only) and `body_frame`. Manual:
docs/nodes.md.
"""
from dataclasses import dataclass

import numpy as np
from dps_common import topics
from dps_common.marine import Timing
from dps_common.node import SuiteNode, run
from dps_common.params import ParameterError
from dps_common.schema import setting
from dps_common.thrusters import ThrusterFileSettings, load_layout
from dps_msgs.msg import ControlForce, ThrustAllocation, ThrusterCommand, ThrusterState

from dps_control.allocation import Allocator, AllocatorConfig

MAX_PENDING = 10000  # bound on buffered unpaired taus / thruster states


@dataclass
class AllocatorNodeSettings:
    """Settings of the thrust_allocator node itself (the allocation's are AllocatorConfig)."""

    body_frame: str = setting(topics.BODY_FRAME, "frame id of the allocation and commands")


class ThrustAllocatorNode(SuiteNode):
    """Thin ROS wrapper of dps_control.allocation.Allocator (one vessel)."""

    SETTINGS = ((Timing, ""), (ThrusterFileSettings, ""), (AllocatorConfig, ""),
                (AllocatorNodeSettings, ""))

    def __init__(self, **node_kwargs):
        super().__init__("thrust_allocator", **node_kwargs)
        self.dt = self.declare_settings(Timing).dt
        layout_file = self.declare_settings(ThrusterFileSettings).thrusters_file
        config = self.declare_settings(AllocatorConfig)
        self.settings = self.declare_settings(AllocatorNodeSettings)
        try:
            self.layout = load_layout(layout_file or None)
            self.allocator = Allocator(self.layout, self.dt, config)
        except ValueError as exc:
            raise ParameterError(" ".join(str(exc).split())) from None
        self.taus, self.states = {}, {}
        self.last_step = None
        self.rejected = 0
        self.repeated = 0
        qos_out, qos_in = topics.publisher_qos(), topics.subscription_qos()
        self.pub_alloc = self.counted_publisher(ThrustAllocation, topics.THRUST_ALLOCATION,
                                                qos_out)
        self.pub_cmd = self.counted_publisher(ThrusterCommand, topics.THRUSTER_COMMAND, qos_out)
        self.create_subscription(ControlForce, topics.TAU, self.on_tau, qos_in)
        self.create_subscription(ThrusterState, topics.THRUSTER_STATE, self.on_state, qos_in)
        self.alloc_msg = ThrustAllocation()
        self.cmd_msg = ThrusterCommand()
        for m in (self.alloc_msg, self.cmd_msg):
            m.header.frame_id = self.settings.body_frame
        self.get_logger().info(
            f"thrust allocation ready: {self.layout.m} thrusters ({self.layout.name}), solver "
            f"{config.solver}, priority {config.priority}, dt={self.dt} s; waiting for "
            f"'{topics.TAU}' and '{topics.THRUSTER_STATE}'")

    # -- pairing ----------------------------------------------------------------------
    def _repeat(self):
        """Publish the last answer again (allocation, then command)."""
        if self.last_step is not None:
            self.repeated += 1
            self.pub_alloc.publish(self.alloc_msg)
            self.pub_cmd.publish(self.cmd_msg)

    def on_tau(self, msg):
        """Buffer a tau until its thrusters/state is there; answer a repeat again."""
        if self.last_step is not None and msg.step <= self.last_step:
            if msg.step == self.last_step:
                self._repeat()
            return
        self.taus[msg.step] = msg
        self.drain()

    def on_state(self, msg):
        """Buffer a thrusters/state; a repeat (or resend of a waiting one): the last answer."""
        if self.last_step is not None and msg.step <= self.last_step:
            if msg.step == self.last_step:
                self._repeat()
            return
        if msg.step in self.states:
            self._repeat()          # resent by the plant: someone missed our last answer
            return
        if not self.stamp_ok(msg, "thrusters/state"):
            return
        if len(msg.thrust) != self.layout.m or len(msg.available) != self.layout.m \
                or len(msg.angle) != self.layout.m:
            self.fail(f"thrusters/state of step {msg.step} has {len(msg.thrust)} thrusters, "
                      f"the layout {self.layout.m} ({self.layout.source}): give plant_node "
                      f"and thrust_allocator the same thrusters_file")
            return
        self.states[msg.step] = msg
        self.drain()

    def drain(self):
        """Answer every step whose tau and thrusters/state are both there, in step order."""
        for step in sorted(k for k in self.taus if k in self.states):
            if self.done:
                return
            self.answer(self.taus.pop(step), self.states.pop(step))
        for buf in (self.taus, self.states):
            while len(buf) > MAX_PENDING:
                del buf[min(buf)]
            for k in [k for k in buf if self.last_step is not None and k <= self.last_step]:
                del buf[k]

    # -- allocation -------------------------------------------------------------------
    def answer(self, tau_msg, state):
        """Allocate one step and publish the allocation, then the command."""
        tau = np.array(tau_msg.tau, dtype=float)
        if not np.all(np.isfinite(tau)):
            self.rejected += 1
            self.get_logger().warn(f"rejected tau of step {tau_msg.step} holding NaN/Inf "
                                   f"({tau.tolist()}); allocating zero (rejected so far: "
                                   f"{self.rejected})")
            tau = np.zeros(3)
        a = self.allocator.allocate(tau, np.array(state.thrust, dtype=float),
                                    np.array(state.angle, dtype=float),
                                    np.array(state.available, dtype=bool))
        if a.status != "solved":
            self.get_logger().warn(f"step {state.step}: {a.status}; used the clipped "
                                   f"pseudo-inverse")
        self.last_step = state.step
        m = self.alloc_msg
        m.header.stamp = tau_msg.header.stamp
        m.step = state.step
        m.tau_demand = a.tau_demand.tolist()
        m.tau_allocated = a.tau_allocated.tolist()
        m.tau_unattained = a.tau_unattained.tolist()
        m.available = [bool(v) for v in a.available]
        m.status = a.status
        self.pub_alloc.publish(m)
        c = self.cmd_msg
        c.header.stamp = tau_msg.header.stamp
        c.step = state.step
        c.rpm = a.rpm.tolist()
        c.angle = a.angle.tolist()
        c.thrust = a.thrust.tolist()
        self.pub_cmd.publish(c)


def main(args=None):
    """Entry point of thrust_allocator."""
    raise SystemExit(run(ThrustAllocatorNode, "thrust_allocator", args))


if __name__ == "__main__":
    main()
