"""Controller node: RAFC (rafc_node) and the baselines fuzzy, mcf, afc, pid from one code.

Subscribes `state` (dps_msgs/VesselState) and `reference` (dps_msgs/Reference); publishes
`tau` (dps_msgs/ControlForce answering the state's step), `tau_wrench`
(geometry_msgs/WrenchStamped mirror, body frame) and `controller/status`.

State k is answered with the reference of the same step k (Reference.step), whichever of the
two arrives first, and states are processed strictly in step order, so the commands do not
depend on message arrival order. Every step is answered exactly once. A state holding
NaN/Inf is rejected and logged: the last valid command is held for at most `hold_time_s`
(simulated time), then zero is commanded; the adaptive laws do not run on it.
"""

import numpy as np
from dps_msgs.msg import ControlForce, ControllerStatus, Reference, VesselState
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node

from dps_common import topics
from dps_common.marine import NC_D, NC_M, NC_TAU_MAX
from dps_common.node import CountingPublisher, log_published, run
from dps_common.params import Param, ParameterError, declare_all
from dps_control.controllers import CONTROLLERS, PARAMETERS, make_controller

MAX_PENDING = 10000  # bound on buffered unpaired states/references


def common_table(controller):
    return (
        Param("controller", controller, "control law", choices=CONTROLLERS),
        Param("dt", 0.1, "controller sample time Ts (must equal the plant's dt)", "s",
              1e-4, 10.0),
        Param("M", [float(v) for v in NC_M.ravel()], "nominal inertia matrix M, row-major 3x3", "kg, kg*m, kg*m^2"),
        Param("D", [float(v) for v in NC_D.ravel()], "nominal damping matrix D, row-major 3x3", "N*s/m, N*s, N*m*s"),
        Param("tau_max", [float(v) for v in NC_TAU_MAX], "thruster limits tau_max (X, Y, N)", "N, N, N*m"),
        Param("tau_min", [-float(v) for v in NC_TAU_MAX], "thruster limits tau_min (X, Y, N)",
              "N, N, N*m"),
        Param("hold_time_s", 1.0, "after a bad state, hold the last command this long, then zero",
              "s", 0.0, 3600.0),
        Param("body_frame", topics.BODY_FRAME, "frame id of the wrench mirror"),
    )


def gain_table(controller):
    """Param rows for every gain and bound of `controller` (from the core's table)."""
    return tuple(Param(name, float(p.default), p.description, p.unit, p.min, p.max)
                 for name, p in PARAMETERS[controller].items())


class ControlNode(Node):
    """Thin ROS wrapper of dps_control.controllers (one vessel)."""

    def __init__(self, default_controller="rafc", node_name=None):
        super().__init__(node_name or f"{default_controller}_node")
        name_param = self.declare_parameter("controller", default_controller).value
        self.undeclare_parameter("controller")
        if name_param not in CONTROLLERS:
            raise ParameterError(f"parameter 'controller' = {name_param!r}: unknown controller; "
                                 f"expected one of {', '.join(CONTROLLERS)}")
        self.p = declare_all(self, common_table(name_param) + gain_table(name_param))
        self.name = self.p["controller"]
        self.dt = self.p["dt"]
        gains = {k: self.p[k] for k in PARAMETERS[self.name]}
        M = np.array(self.p["M"]).reshape(3, 3)
        D = np.array(self.p["D"]).reshape(3, 3)
        tau_max, tau_min = np.array(self.p["tau_max"]), np.array(self.p["tau_min"])
        bad = np.nonzero(tau_min >= tau_max)[0]
        if bad.size:
            i = int(bad[0])
            raise ParameterError(f"parameter 'tau_min' = {self.p['tau_min']}: tau_min[{i}] must "
                                 f"be < tau_max[{i}] = {tau_max[i]:g}")
        try:
            self.controller = make_controller(self.name, M, D, tau_max, tau_min, dt=self.dt,
                                              batch=1, **gains)
        except ValueError as exc:
            raise ParameterError(str(exc).splitlines()[0]) from None

        self.states = {}
        self.references = {}
        self.last_step = None
        self.last_valid = None  # (t, tau, tau_cmd, saturated) of the last valid command
        self.rejected_states = 0
        qos = topics.stream_qos()
        self.pub_tau = CountingPublisher(
            self.create_publisher(ControlForce, topics.TAU, qos))
        self.pub_status = CountingPublisher(
            self.create_publisher(ControllerStatus, topics.STATUS, qos))
        self.pub_wrench = CountingPublisher(
            self.create_publisher(WrenchStamped, topics.WRENCH, qos))
        self.create_subscription(VesselState, topics.STATE, self.on_state, qos)
        self.create_subscription(Reference, topics.REFERENCE, self.on_reference, qos)
        self.tau_msg = ControlForce()
        self.status_msg = ControllerStatus()
        self.status_msg.controller = self.name
        self.wrench_msg = WrenchStamped()
        self.wrench_msg.header.frame_id = self.p["body_frame"]
        self.get_logger().info(f"controller {self.name} ready (dt={self.dt} s); waiting for "
                               f"'{topics.STATE}' and '{topics.REFERENCE}'")

    # -- pairing ----------------------------------------------------------------------
    def on_state(self, msg):
        if self.last_step is not None and msg.step <= self.last_step:
            return  # already answered
        self.states[msg.step] = msg
        self.drain()

    def on_reference(self, msg):
        if self.last_step is not None and msg.step <= self.last_step:
            return
        self.references[msg.step] = msg
        self.drain()

    def drain(self):
        """Answer every state whose reference is there, in ascending step order."""
        for step in sorted(k for k in self.states if k in self.references):
            self.answer(self.states.pop(step), self.references.pop(step))
        for buf in (self.states, self.references):
            while len(buf) > MAX_PENDING:
                del buf[min(buf)]
            for k in [k for k in buf if self.last_step is not None and k <= self.last_step]:
                del buf[k]

    # -- control ------------------------------------------------------------------------
    def answer(self, state, ref):
        t = topics.seconds_from_stamp(state.header.stamp)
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
            if self.last_valid is not None and t - self.last_valid[0] <= self.p["hold_time_s"]:
                _, tau, tau_cmd, sat = self.last_valid
            else:
                tau = tau_cmd = np.zeros(3)
                sat = np.zeros(3, dtype=bool)
        self.last_step = state.step
        m = self.tau_msg
        m.header.stamp = state.header.stamp
        m.step = state.step
        m.tau = tau.tolist()
        m.tau_cmd = tau_cmd.tolist()
        m.saturated = [bool(v) for v in sat]
        self.pub_tau.publish(m)
        w = self.wrench_msg
        w.header.stamp = state.header.stamp
        w.wrench.force.x, w.wrench.force.y = float(tau[0]), float(tau[1])
        w.wrench.torque.z = float(tau[2])
        self.pub_wrench.publish(w)
        if status is not None:  # after tau: the plant waits for tau, not for the status
            self.publish_status(state, status)

    def publish_status(self, state, status):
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

    def close(self):
        """Log what this node published (run() calls this on the way out)."""
        log_published(self, [self.pub_tau, self.pub_status, self.pub_wrench])


def _main(controller):
    raise SystemExit(run(ControlNode, f"{controller}_node", None, default_controller=controller))


def main_rafc():
    _main("rafc")


def main_afc():
    _main("afc")


def main_fuzzy():
    _main("fuzzy")


def main_mcf():
    _main("mcf")


def main_pid():
    _main("pid")


if __name__ == "__main__":
    main_rafc()
