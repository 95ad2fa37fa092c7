"""waypoint_node: streams the desired path in step with the plant's time.

Publishes `path` (nav_msgs/Path, transient local: the raw waypoints, stamped with their
times) once, and for every `state` (dps_msgs/VesselState) step k one `reference`
(dps_msgs/Reference, step k, the same stamp): the reference-model output at t_k = k * dt,
a pure function of k (dps_control.paths.ReferenceGenerator). When t_k reaches the path's end
time the reference carries `finished = true` and the node logs "path finished" once.
"""
import math

from dps_msgs.msg import Reference, VesselState
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.node import Node

from dps_common import topics
from dps_common.node import CountingPublisher, log_published, run
from dps_common.params import Param, ParameterError, declare_all
from dps_control.paths import TAIL_S, PathError, ReferenceGenerator, case_path, load_path

TABLE = (
    Param("path", "case1", "path: case1 (paper Table 3), case2 (Table 5) or file",
          choices=("case1", "case2", "file")),
    Param("path_file", "", "CSV or YAML path file (time_s, x_m, y_m, psi_deg), with path:=file"),
    Param("dt", 0.1, "plant step (reference sample time)", "s", 1e-4, 10.0),
    Param("tail_s", TAIL_S, "time after the last waypoint until the path is finished", "s",
          0.0, 1.0e6),
    Param("omega", [0.25, 0.25, 0.05], "reference-model natural frequencies (x, y, psi)",
          "rad/s"),
    Param("v_max", 0.5, "reference speed limit (xy norm)", "m/s", 1e-3, 20.0),
    Param("r_max_deg", 0.4, "reference yaw-rate limit", "deg/s", 1e-3, 90.0),
    Param("raw_steps", False, "use the raw waypoints as reference (no filter)"),
    Param("max_step_jump", 1000000, "ignore a state more than this many steps ahead of the "
          "last one served (a foreign or corrupt message)", "steps", 1, 2**31 - 1),
    Param("earth_frame", topics.EARTH_FRAME, "frame id of the path"),
)


def path_table(values):
    try:
        if values["path"] == "file":
            if not values["path_file"]:
                raise ParameterError("parameter 'path_file' = '': give a CSV/YAML file with "
                                     "path:=file")
            return load_path(values["path_file"])
        return case_path(values["path"])
    except PathError as exc:
        raise ParameterError(str(exc).splitlines()[0]) from None


class WaypointNode(Node):
    def __init__(self):
        super().__init__("waypoint_node")
        self.p = declare_all(self, TABLE)
        for i, w in enumerate(self.p["omega"]):
            if not w > 0:
                raise ParameterError(f"parameter 'omega' = {self.p['omega']}: element {i} "
                                     f"must be > 0")
        table = path_table(self.p)
        try:
            self.generator = ReferenceGenerator(
                table, self.p["dt"], tail_s=self.p["tail_s"], omega=self.p["omega"],
                v_max=self.p["v_max"], r_max_deg=self.p["r_max_deg"],
                raw_steps=self.p["raw_steps"])
        except ValueError as exc:
            raise ParameterError(str(exc).splitlines()[0]) from None
        self.finished_logged = False
        self.pub_ref = CountingPublisher(
            self.create_publisher(Reference, topics.REFERENCE, topics.stream_qos()))
        self.pub_path = CountingPublisher(
            self.create_publisher(Path, topics.PATH, topics.latched_qos()))
        self.create_subscription(VesselState, topics.STATE, self.on_state, topics.stream_qos())
        self.publish_path(table)
        self.msg = Reference()
        self.msg.header.frame_id = self.p["earth_frame"]
        self.get_logger().info(
            f"path {self.p['path']}: {len(table)} waypoints, finished at "
            f"t = {self.generator.end_time:.0f} s")

    def publish_path(self, table):
        path = Path()
        path.header.frame_id = self.p["earth_frame"]
        for t, x, y, psi in table:
            pose = PoseStamped()
            pose.header.frame_id = self.p["earth_frame"]
            topics.stamp_from_seconds(pose.header.stamp, float(t))
            pose.pose.position.x, pose.pose.position.y = float(x), float(y)
            pose.pose.orientation.w = math.cos(psi / 2.0)
            pose.pose.orientation.z = math.sin(psi / 2.0)
            path.poses.append(pose)
        self.pub_path.publish(path)

    def on_state(self, state):
        if state.step < self.generator.k:
            return  # a step already served (e.g. a replayed or repeated state)
        if state.step - self.generator.k > self.p["max_step_jump"]:
            self.get_logger().warn(
                f"ignored state of step {state.step}: more than max_step_jump = "
                f"{self.p['max_step_jump']} steps after step {self.generator.k - 1}")
            return
        sample = self.generator.advance_to(state.step)
        m = self.msg
        m.header.stamp = state.header.stamp
        m.step = state.step
        m.eta_d = sample.eta_d.tolist()
        m.eta_d_dot = sample.eta_d_dot.tolist()
        m.eta_target = sample.eta_target.tolist()
        m.waypoint_index = int(sample.index)
        m.finished = bool(sample.finished)
        self.pub_ref.publish(m)
        if sample.finished and not self.finished_logged:
            self.finished_logged = True
            self.get_logger().info(f"path finished at t = {state.step * self.p['dt']:.1f} s "
                                   f"(step {state.step})")

    def close(self):
        """Log what this node published (run() calls this on the way out)."""
        log_published(self, [self.pub_ref, self.pub_path])


def main(args=None):
    raise SystemExit(run(WaypointNode, "waypoint_node", args))


if __name__ == "__main__":
    main()
