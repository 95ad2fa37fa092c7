"""Controller node: RAFC (rafc_node) and the baselines fuzzy, mcf, afc, pid from one code.

Subscribes `state` (dps_msgs/VesselState) and `reference` (dps_msgs/Reference); publishes
`tau` (dps_msgs/ControlForce answering the state's step), `tau_wrench`
(geometry_msgs/WrenchStamped mirror, body frame) and `controller/status`.

State k is answered with the reference of the same step k, whichever arrives first, strictly
in step order and exactly once; a repeat of the last answered state gets the same command
again. A state holding NaN/Inf is rejected: the last valid command is held for at most
`hold_time_s`, then zero. A state whose stamp disagrees with `dt` stops the node with one
line. With `actuation:=thrusters` the node also subscribes `thrusters/allocation` and the
anti-windup uses the force really attained; state k + 1 is answered once the allocation of
step k is there, so the run stays deterministic.

Parameters: `controller` (a registered law, a plugin's entry point name or `module:Class`:
docs/plugins.md), `dt`, `actuation`, the nominal vessel (`M`, `D`, `tau_max`,
`tau_min`), the law's gains (its class's gains_class; live: `ros2 param set /rafc_node
kappa 0.5` applies from the next step, a bad value is refused with its reason),
`hold_time_s` and `wrench_every` (live), `body_frame`. In a redundant pair (`pair_name` a
or b, namespace controller_a / controller_b) the node also publishes a heartbeat, serves
its state and, restarted with `rejoin:=true`, takes the other member's state before it
answers (dps_control.redundancy_node, which also applies the controller faults of
`faults`). Manual: docs/nodes.md, docs/redundancy.md.
"""

from dataclasses import dataclass, make_dataclass

import numpy as np
from dps_common import schema, topics
from dps_common.marine import Timing, VesselConfig
from dps_common.node import SuiteNode, run
from dps_common.params import ParameterError
from dps_common.schema import setting
from dps_msgs.msg import ControlForce, ControllerStatus, Reference, ThrustAllocation, VesselState
from geometry_msgs.msg import WrenchStamped

from dps_control import laws
from dps_control.controllers import CONTROLLERS, make_controller
from dps_control.plugins import gains_class, law_class
from dps_control.redundancy_node import PairMember, PairSettings

MAX_PENDING = 10000  # bound on buffered unpaired states/references


@dataclass
class ControlNodeSettings:
    """Settings of the controller node itself (the law's gains: its class's gains_class)."""

    hold_time_s: float = setting(1.0, "after a bad state, hold the last command this long, "
                                 "then command zero", "s", min=0.0, max=3600.0, live=True)
    body_frame: str = setting(topics.BODY_FRAME, "frame id of the wrench mirror")
    wrench_every: int = setting(1, "publish the wrench mirror of tau (tau_wrench) at the "
                                "steps k with k % wrench_every == 0 (0 = never; `tau` goes "
                                "out at every step)", min=0, max=1000000, live=True)
    actuation: str = setting("generalized", "generalized: tau acts on the hull (box "
                             "anti-windup); thrusters: a thrust allocation follows and the "
                             "anti-windup uses its attained force (thrusters/allocation)",
                             choices=("generalized", "thrusters"))


def law_settings(default):
    """Make the settings class holding the one read-only parameter ``controller``.

    Its default is the law the executable is named after (or the plugin chosen).
    """
    names = CONTROLLERS if default in CONTROLLERS else (*CONTROLLERS, default)
    return make_dataclass("ControlLaw", [(
        "controller", str, setting(default, "control law (a registered name, a plugin's "
                                   "name or module:Class)", choices=names))])


class ControlNode(SuiteNode):
    """Thin ROS wrapper of dps_control.controllers (one vessel)."""

    SETTINGS = ((Timing, ""), (VesselConfig, ""), (ControlNodeSettings, ""), (PairSettings, ""))
    EXTRA_PARAMETERS = ("faults",)      # the pair's controller faults (PairMember)

    @classmethod
    def parameter_names(cls, default_controller="rafc", **fixed):
        """Return the names of law ``default_controller``: ours, its gains, ``controller``."""
        return super().parameter_names(**fixed) | {"controller"} | {
            row.name for row in schema.settings(gains_class(default_controller))}

    def __init__(self, default_controller="rafc", node_name=None, shared_process=False,
                 **node_kwargs):
        super().__init__(node_name or laws.node_name(default_controller), **node_kwargs)
        # which law (and so which gains) is known only once `controller` is read
        chosen = self.declare_parameter("controller", default_controller).value
        self.undeclare_parameter("controller")
        try:
            law_class(chosen)   # a registered law, a plugin or module:Class (one line if not)
        except ValueError as exc:
            raise ParameterError(f"parameter 'controller' = {chosen!r}: {exc}") from None
        self.name = self.declare_settings(law_settings(chosen)).controller
        self.dt = self.declare_settings(Timing).dt
        self.vessel = vessel = self.declare_settings(VesselConfig)
        self.settings = self.declare_settings(ControlNodeSettings, apply=self._set_node)

        def build(gains):
            return make_controller(self.name, vessel.M, vessel.D, vessel.tau_max,
                                   vessel.tau_min, dt=self.dt, batch=1, gains=gains)
        gains = self.declare_settings(gains_class(self.name), apply=self._set_gains,
                                      check=build)
        try:
            self.controller = build(gains)
        except ValueError as exc:
            raise ParameterError(" ".join(str(exc).split())) from None

        self.thrusters = self.settings.actuation == "thrusters"
        if self.thrusters:
            self.controller.use_applied_force(True)
        self._load_kernels(build(gains))
        self.applied_step = -1  # last step whose attained force the law has taken
        self.states = {}
        self.references = {}
        self.allocations = {}   # thrusters mode: attained force by step, until the law takes it
        self.last_step = None
        self.last_valid = None  # (t, tau, tau_cmd, saturated) of the last valid command
        self.rejected_states = 0
        self.repeated = 0       # repeated states answered again (lockstep resends)
        # the pair's parameters are declared before the first publisher checks the overrides
        self.pair = PairMember(self, shared_process)
        qos_out, qos_in = topics.publisher_qos(), topics.subscription_qos()
        self.pub_tau = self.counted_publisher(ControlForce, topics.TAU, qos_out)
        self.pub_status = self.counted_publisher(ControllerStatus, topics.STATUS, qos_out)
        self.pub_wrench = self.counted_publisher(WrenchStamped, topics.WRENCH, qos_out)
        self.create_subscription(VesselState, topics.STATE, self.on_state, qos_in)
        self.create_subscription(Reference, topics.REFERENCE, self.on_reference, qos_in)
        if self.thrusters:
            self.create_subscription(ThrustAllocation, topics.THRUST_ALLOCATION,
                                     self.on_allocation, qos_in)
        self.tau_msg = ControlForce()
        self.tau_msg_step = None   # the step tau_msg answers (a repeat gets it again)
        self.status_msg = ControllerStatus()
        self.status_msg.controller = self.name
        self.wrench_msg = WrenchStamped()
        self.wrench_msg.header.frame_id = self.settings.body_frame
        self.get_logger().info(f"controller {self.name} ready (dt={self.dt} s); waiting for "
                               f"'{topics.STATE}' and '{topics.REFERENCE}'")

    def _load_kernels(self, spare):
        """Run a spare copy of the law once, so its compiled kernels are loaded before ready.

        Loading numba's cache takes a moment at a kernel's first call; a realtime plant does
        not wait for the first answer, so that moment must not fall on the first state.
        """
        spare.use_applied_force(self.thrusters)
        zero = np.zeros(3)
        spare.update(zero, zero, zero, zero)
        spare.applied(zero)

    def _set_gains(self, gains):
        self.controller.set_gains(gains)
        self.get_logger().info(f"gains changed: {schema.to_mapping(gains)}")

    def _set_node(self, settings):
        self.settings = settings

    # -- pairing ----------------------------------------------------------------------
    def on_state(self, msg):
        """Buffer a state until its reference is there; answer a repeated step again.

        A repeat of the last answered step is answered again (the plant resends a state whose
        answer it did not get).
        """
        if self.last_step is not None and msg.step <= self.last_step:
            if msg.step == self.last_step and self.tau_msg_step == msg.step:
                self.repeated += 1
                self.pub_tau.publish(self.tau_msg)
            return
        if not self.stamp_ok(msg, "state"):
            return
        self.states[msg.step] = msg
        self.drain()

    def on_reference(self, msg):
        """Buffer a reference until its state is there."""
        if self.last_step is not None and msg.step <= self.last_step:
            return
        self.references[msg.step] = msg
        self.drain()

    def on_allocation(self, msg):
        """Thrusters mode: the law takes the attained force of the step it last answered.

        Kept by step until then (a controller catching up after a rejoin takes them later).
        """
        if msg.step <= self.applied_step or msg.step in self.allocations:
            return          # a repeat
        tau = np.array(msg.tau_allocated, dtype=float)
        if not np.all(np.isfinite(tau)):
            self.fail(f"thrusters/allocation of step {msg.step}: tau_allocated is not finite "
                      f"({tau.tolist()})")
            return
        self.allocations[msg.step] = tau
        self.take_allocation()
        self.drain()

    def take_allocation(self):
        """Give the law the attained force of the step it answered last, once it is there."""
        last = self.last_step
        if last is not None and self.applied_step < last and last in self.allocations:
            self.controller.applied(self.allocations.pop(last))
            self.applied_step = last
        for k in [k for k in self.allocations if k <= self.applied_step]:
            del self.allocations[k]
        while len(self.allocations) > MAX_PENDING:
            del self.allocations[min(self.allocations)]

    def _ready(self, step):
        """Thrusters mode: state k waits for the allocation of step k - 1."""
        return not self.thrusters or step == 0 or self.applied_step >= step - 1

    def drain(self):
        """Answer every state whose reference is there, in ascending step order."""
        for step in sorted(k for k in self.states if k in self.references):
            if not self._ready(step) or not self.pair.may_answer():
                break
            self.answer(self.states.pop(step), self.references.pop(step))
            if self.thrusters:
                self.take_allocation()
        for buf in (self.states, self.references):
            while len(buf) > MAX_PENDING:
                del buf[min(buf)]
            for k in [k for k in buf if self.last_step is not None and k <= self.last_step]:
                del buf[k]

    # -- control ------------------------------------------------------------------------
    def answer(self, state, ref):
        """Publish tau and the wrench (the status too when valid) for one step's pair.

        A state or reference holding NaN/Inf is rejected (logged, counted): the last valid tau
        is held for up to hold_time_s, zero after that.
        """
        t = topics.seconds_from_stamp(state.header.stamp)
        if not self.pair.before_answer(state.step, t):
            return
        eta, nu = np.array(state.eta), np.array(state.nu)
        eta_d, eta_d_dot = np.array(ref.eta_d), np.array(ref.eta_d_dot)
        if all(np.all(np.isfinite(a)) for a in (eta, nu, eta_d, eta_d_dot)):
            out = self.controller.update(eta, nu, eta_d, eta_d_dot)
            tau, tau_cmd, sat = out.tau[0], out.tau_cmd[0], out.saturated[0]
            self.last_valid = (t, tau, tau_cmd, sat)
            status = out.status
        else:
            status = None
            self.rejected_states += 1
            self.get_logger().warn(
                f"rejected state/reference of step {state.step} holding NaN/Inf "
                f"(eta={eta.tolist()}, nu={nu.tolist()}); rejected so far: "
                f"{self.rejected_states}")
            if (self.last_valid is not None
                    and t - self.last_valid[0] <= self.settings.hold_time_s):
                _, tau, tau_cmd, sat = self.last_valid
            else:
                tau = tau_cmd = np.zeros(3)
                sat = np.zeros(3, dtype=bool)
        self.last_step = state.step
        tau, tau_cmd = self.pair.output(t, tau, tau_cmd)
        m = self.tau_msg
        m.header.stamp = state.header.stamp
        m.step = state.step
        m.tau = tau.tolist()
        m.tau_cmd = tau_cmd.tolist()
        m.saturated = [bool(v) for v in sat]
        self.tau_msg_step = state.step
        self.pub_tau.publish(m)
        self.pair.answered(state.step)
        every = self.settings.wrench_every
        if every and not state.step % every:
            w = self.wrench_msg
            w.header.stamp = state.header.stamp
            w.wrench.force.x, w.wrench.force.y = float(tau[0]), float(tau[1])
            w.wrench.torque.z = float(tau[2])
            self.pub_wrench.publish(w)
        if status is not None:  # after tau: the plant waits for tau, not for the status
            self.publish_status(state, status)

    def publish_status(self, state, status):
        """Publish the controller status of the step of `state` (vessel 0 of `status`)."""
        s = self.status_msg
        s.header.stamp = state.header.stamp
        s.step = state.step
        s.s = status["s"][0].tolist()
        s.delta_rc = status["delta_rc"][0].tolist()
        s.theta_min = status["theta_min"][0].tolist()
        s.theta_max = status["theta_max"][0].tolist()
        s.theta_norm = status["theta_norm"][0].tolist()
        s.projection_active = [bool(v) for v in status["projection_active"][0]]
        self.pub_status.publish(s)


def _main(controller):
    """Entry point of <controller>_node."""
    raise SystemExit(run(ControlNode, laws.node_name(controller), None,
                         default_controller=controller))


def main():
    """Run control_node (the law is its parameter ``controller``, default rafc)."""
    raise SystemExit(run(ControlNode, "control_node", None, default_controller="rafc",
                         node_name="control_node"))


def __getattr__(name):
    """``main_<law>``: the entry point of each registered law's executable (setup.py)."""
    law = name[len("main_"):] if name.startswith("main_") else None
    if law in laws.LAWS:
        return lambda: _main(law)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


if __name__ == "__main__":
    main()
