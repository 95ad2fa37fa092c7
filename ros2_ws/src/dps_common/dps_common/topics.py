"""Topic names (relative, so a namespace can hold several vessels) and QoS of the suite.

Interop with rclpy's default QoS (reliable, volatile, keep-last 10) both ways:

- every suite publisher is reliable and TRANSIENT_LOCAL with a deep history (10,000), so a
  default-QoS subscription receives it, and a transient-local reader that matches late
  (the recorder, a user's late-joining tool) still gets the history;
- every suite subscription is reliable and VOLATILE, so a default-QoS publisher (a user's
  own controller publishing ``tau``, own plant publishing ``state``) is accepted. The
  lockstep loop does not need the history: a step whose message was sent before the
  reader matched is asked for again (plant_node resends the state, the waypoint and
  controller nodes answer a repeated state with their answer again);
- the recorder asks for TRANSIENT_LOCAL where its publishers offer it and falls back to
  volatile for a publisher that does not (dps_tools.recorder_node).

The path is latched (depth 1); /clock is published like the streams (a volatile or
best-effort /clock reader, such as rclpy's time source, matches it).
"""
import importlib

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from dps_common import stamps
from dps_common.faults import PAIR

STATE = "state"
TAU = "tau"
REFERENCE = "reference"
PATH = "path"
ODOM = "odom"
WRENCH = "tau_wrench"
STATUS = "controller/status"
ENVIRONMENT = "environment/force"
CLOCK = "/clock"
THRUSTER_COMMAND = "thrusters/command"
THRUSTER_STATE = "thrusters/state"
THRUST_ALLOCATION = "thrusters/allocation"

EARTH_FRAME = "odom_ned"      # REP-156 draft: earth-fixed NED
BODY_FRAME = "base_link_fsd"  # REP-156 draft: body forward-starboard-down
VIEW_FRAME = "odom"           # REP-105: the ENU counterpart of odom_ned (3D views' root)


#: History depth of the suite's publishers and subscriptions.
DEPTH = 10000


def publisher_qos(depth=DEPTH):
    """Reliable, transient-local, deep: the QoS every suite publisher offers."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def subscription_qos(depth=DEPTH):
    """Return the QoS every suite subscription requests: reliable, volatile, deep.

    It accepts a publisher with rclpy's default QoS as well as the suite's transient-local ones.
    """
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def latched_qos():
    """Reliable, transient-local, depth 1 (path)."""
    return publisher_qos(depth=1)


def stamp_from_seconds(stamp, seconds):
    """Fill a builtin_interfaces/Time in place from float seconds (nanosecond rounding)."""
    stamp.sec, stamp.nanosec = stamps.split(seconds)
    return stamp


def seconds_from_stamp(stamp):
    """Float seconds of a builtin_interfaces/Time."""
    return stamps.seconds(stamp.sec, stamp.nanosec)


# Every topic of the suite: name -> (ROS type, QoS its publisher offers). The recorder
# records these.
SUITE_TOPICS = {
    STATE: ("dps_msgs/msg/VesselState", publisher_qos),
    TAU: ("dps_msgs/msg/ControlForce", publisher_qos),
    REFERENCE: ("dps_msgs/msg/Reference", publisher_qos),
    STATUS: ("dps_msgs/msg/ControllerStatus", publisher_qos),
    ENVIRONMENT: ("dps_msgs/msg/EnvironmentForce", publisher_qos),
    ODOM: ("nav_msgs/msg/Odometry", publisher_qos),
    WRENCH: ("geometry_msgs/msg/WrenchStamped", publisher_qos),
    PATH: ("nav_msgs/msg/Path", latched_qos),
    CLOCK: ("rosgraph_msgs/msg/Clock", publisher_qos),
    THRUSTER_COMMAND: ("dps_msgs/msg/ThrusterCommand", publisher_qos),
    THRUSTER_STATE: ("dps_msgs/msg/ThrusterState", publisher_qos),
    THRUST_ALLOCATION: ("dps_msgs/msg/ThrustAllocation", publisher_qos),
}


def message_class(type_name):
    """Python class of a ROS type name such as 'dps_msgs/msg/VesselState'."""
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


# sensors (dps_sim/sensor_node) and the observer (dps_control/observer_node)
MEASUREMENT = "sensors/measurement"
GNSS = "sensors/gnss"
GYRO = "sensors/gyro"
STATE_ESTIMATE = "state_estimate"
BIAS_ESTIMATE = "state_estimate/bias"
SUITE_TOPICS.update({
    MEASUREMENT: ("dps_msgs/msg/SensorMeasurement", publisher_qos),
    GNSS: ("geometry_msgs/msg/PoseWithCovarianceStamped", publisher_qos),
    GYRO: ("sensor_msgs/msg/Imu", publisher_qos),
    STATE_ESTIMATE: ("dps_msgs/msg/VesselState", publisher_qos),
    BIAS_ESTIMATE: ("geometry_msgs/msg/WrenchStamped", publisher_qos),
})

# the operator setpoint (a live run's new station: dps_control/waypoint_node)
SETPOINT = "setpoint"
SUITE_TOPICS[SETPOINT] = ("geometry_msgs/msg/PoseStamped", publisher_qos)
# a redundant controller pair (dps_control selector_node, redundancy_node): each member in
# its own namespace controller_<name> publishes tau and controller/heartbeat there and
# serves controller/get_state; the selector forwards the online one's tau and status
SELECTOR_STATUS = "selector/status"
HEARTBEAT = "controller/heartbeat"
STATE_SERVICE = "controller/get_state"
PAIR_NAMES = PAIR


def pair_namespace(name):
    """Namespace (relative) of the pair member ``name``: ``controller_a``, ``controller_b``."""
    return f"controller_{name}"


SUITE_TOPICS[SELECTOR_STATUS] = ("dps_msgs/msg/SelectorStatus", publisher_qos)
for _name in PAIR_NAMES:
    SUITE_TOPICS[f"{pair_namespace(_name)}/{TAU}"] = ("dps_msgs/msg/ControlForce",
                                                     publisher_qos)
    SUITE_TOPICS[f"{pair_namespace(_name)}/{HEARTBEAT}"] = ("dps_msgs/msg/ControllerHeartbeat",
                                                           publisher_qos)
