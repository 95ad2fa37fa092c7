"""waypoint_node: streams the desired path in step with the plant's time.

Publishes `path` (nav_msgs/Path, transient local: the raw waypoints, stamped with their
times) once, and for every `state` (dps_msgs/VesselState) step k one `reference`
(dps_msgs/Reference, step k, the same stamp): the reference-model output at t_k = k * dt,
a pure function of k (dps_control.paths.ReferenceGenerator). When t_k reaches the path's end
time the reference carries `finished = true` and the node logs "path finished" once.

Ahead (``send_ahead``, default true): the reference of step k+1 is published together with
that of step k, when state k arrives, so it is already at the controller when state k+1
comes; the lockstep round trip is then plant -> controller -> plant, without the waypoint
hop in series. A controller pairs state and reference by step (rafc_node does), so the
numbers do not change. A repeat of the last state is answered with both references again.

Operator setpoint (``setpoints``, default true): a geometry_msgs/PoseStamped on `setpoint`
(from Foxglove's 3D or Publish panel, or any node; rclpy's default QoS is accepted) makes
the reference model steer to that pose from the next step not yet served (the path's later
waypoints are dropped; each setpoint replaces the one before). Frames: `earth_frame` (NED,
or an empty frame_id) or topics.VIEW_FRAME (ENU, what a z-up 3D view publishes); a zero
quaternion keeps the current heading. Each one is logged with the step it holds from; a
setpoint in another frame or with NaN is refused with a warning naming it. Without
setpoints a lockstep run is deterministic; a setpoint's step depends on when it came (the
bag records it and the references that followed).
"""
import math

from dataclasses import dataclass

from dps_common import topics
from dps_common.marine import Timing, enu_to_ned, quaternion_to_yaw, yaw_to_quaternion
from dps_common.node import SuiteNode, run
from dps_common.params import ParameterError
from dps_common.schema import setting
from dps_msgs.msg import Reference, VesselState
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path

from dps_control.paths import PathConfig, PathError, ReferenceGenerator
from dps_control.reference import ReferenceConfig


@dataclass
class WaypointNodeSettings:
    """Settings of the waypoint node itself (the path and the reference model have theirs)."""

    max_step_jump: int = setting(1000000, "ignore a state more than this many steps ahead of "
                                 "the last one served (a foreign or corrupt message)",
                                 "steps", min=1, max=2**31 - 1)
    earth_frame: str = setting(topics.EARTH_FRAME, "frame id of the path and references")
    send_ahead: bool = setting(True, "with the reference of state k, publish that of step "
                               "k+1 (off the lockstep critical path; the controller pairs by "
                               "step)")
    setpoints: bool = setting(True, "take operator setpoints (geometry_msgs/PoseStamped on "
                              "`setpoint`): from the next step on, the reference steers to "
                              "the latest one instead of the path")


class WaypointNode(SuiteNode):
    """Serves the reference of every state step (dps_control.paths.ReferenceGenerator)."""

    SETTINGS = ((Timing, ""), (PathConfig, ""), (ReferenceConfig, ""), (WaypointNodeSettings, ""))

    def __init__(self, **node_kwargs):
        super().__init__("waypoint_node", **node_kwargs)
        self.dt = self.declare_settings(Timing).dt
        path = self.declare_settings(PathConfig)
        reference = self.declare_settings(ReferenceConfig)
        self.settings = self.declare_settings(WaypointNodeSettings)
        try:
            table = path.table()
            self.generator = ReferenceGenerator(table, self.dt, tail_s=path.tail_s,
                                                config=reference)
        except (PathError, ValueError) as exc:
            raise ParameterError(" ".join(str(exc).split())) from None
        self.finished_logged = False
        self.repeated = 0
        self.pub_ref = self.counted_publisher(Reference, topics.REFERENCE,
                                              topics.publisher_qos())
        self.pub_path = self.counted_publisher(Path, topics.PATH, topics.latched_qos())
        self.create_subscription(VesselState, topics.STATE, self.on_state,
                                 topics.subscription_qos())
        if self.settings.setpoints:
            self.create_subscription(PoseStamped, topics.SETPOINT, self.on_setpoint,
                                     topics.subscription_qos())
        self.publish_path(table)
        self.msg = Reference()           # the reference of the last state served
        self.msg.header.frame_id = self.settings.earth_frame
        self.ahead = Reference()         # and, with send_ahead, of the step after it
        self.ahead.header.frame_id = self.settings.earth_frame
        self.ahead_step = None
        self.served = None               # the last state step served
        self.get_logger().info(
            f"path {path.path}: {len(table)} waypoints, finished at "
            f"t = {self.generator.end_time:.0f} s")

    def publish_path(self, table):
        """Publish the raw waypoints as a nav_msgs/Path, each stamped with its time."""
        path = Path()
        path.header.frame_id = self.settings.earth_frame
        for t, x, y, psi in table:
            pose = PoseStamped()
            pose.header.frame_id = self.settings.earth_frame
            topics.stamp_from_seconds(pose.header.stamp, float(t))
            pose.pose.position.x, pose.pose.position.y = float(x), float(y)
            q = pose.pose.orientation
            q.x, q.y, q.z, q.w = yaw_to_quaternion(psi)
            path.poses.append(pose)
        self.pub_path.publish(path)

    def on_state(self, state):
        """Publish the reference of the state's step (again, for a repeat of the last)."""
        last = self.served
        if last is not None and state.step <= last:
            if state.step == last:
                self.repeated += 1
                self.pub_ref.publish(self.msg)   # a resent state: the same answer again
                if self.ahead_step is not None:
                    self.pub_ref.publish(self.ahead)
            return  # a step already served (e.g. a replayed state)
        if state.step - (last + 1 if last is not None else 0) > self.settings.max_step_jump:
            self.get_logger().warn(
                f"ignored state of step {state.step}: more than max_step_jump = "
                f"{self.settings.max_step_jump} steps after step {last}")
            return
        if not self.stamp_ok(state, "state"):
            return
        k = self.served = state.step
        if self.ahead_step == k:     # served ahead: the same message, already published
            self.msg, self.ahead = self.ahead, self.msg
        else:
            self._fill(self.msg, k, self.generator.advance_to(k))
            self.pub_ref.publish(self.msg)
        self.ahead_step = None
        if self.settings.send_ahead:
            self._fill(self.ahead, k + 1, self.generator.advance_to(k + 1))
            self.ahead_step = k + 1
            self.pub_ref.publish(self.ahead)
        if self.msg.finished and not self.finished_logged:
            self.finished_logged = True
            self.get_logger().info(f"path finished at t = {k * self.dt:.1f} s (step {k})")

    def on_setpoint(self, msg):
        """Hold the operator's setpoint from the next step not yet served (see the docstring)."""
        frame = msg.header.frame_id
        p, q = msg.pose.position, msg.pose.orientation
        keep = q.x == 0.0 and q.y == 0.0 and q.z == 0.0 and q.w == 0.0
        yaw = 0.0 if keep else quaternion_to_yaw(q.x, q.y, q.z, q.w)
        if frame in ("", self.settings.earth_frame):
            eta = [p.x, p.y, yaw]
        elif frame == topics.VIEW_FRAME:
            eta = list(enu_to_ned(p.x, p.y, yaw))
        else:
            self.get_logger().warn(f"refused setpoint in frame '{frame}': give "
                                   f"'{self.settings.earth_frame}' (NED) or "
                                   f"'{topics.VIEW_FRAME}' (ENU)")
            return
        if keep:
            current = self.generator.station if self.generator.station is not None else (
                self.generator.sample.eta_target if self.generator.sample is not None
                else self.generator.schedule.table[0, 1:4])
            eta[2] = float(current[2])
        try:
            k = self.generator.hold(eta)
        except ValueError as exc:
            self.get_logger().warn(f"refused {' '.join(str(exc).split())}")
            return
        x, y, psi = self.generator.station
        self.get_logger().info(f"setpoint x = {x:.2f} m, y = {y:.2f} m, psi = "
                               f"{math.degrees(psi):.1f} deg (NED): held from step {k}")

    def _fill(self, m, k, sample):
        """Write the reference ``sample`` of step k (stamp t_k = k dt) into message m."""
        topics.stamp_from_seconds(m.header.stamp, k * self.dt)
        m.step = k
        m.eta_d = sample.eta_d.tolist()
        m.eta_d_dot = sample.eta_d_dot.tolist()
        m.eta_target = sample.eta_target.tolist()
        m.waypoint_index = int(sample.index)
        m.finished = bool(sample.finished)


def main(args=None):
    """Entry point of waypoint_node."""
    raise SystemExit(run(WaypointNode, "waypoint_node", args))


if __name__ == "__main__":
    main()
