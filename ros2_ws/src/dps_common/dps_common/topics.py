"""Topic names (relative, so a namespace can hold several vessels) and QoS of the suite.

Every suite topic is reliable and transient-local with a deep history (10,000), so an endpoint that
matches late (discovery of a recorder or a controller can complete after the first steps)
still gets every sample the lockstep handshake and the recording need; the path is latched
(depth 1). /clock is volatile, as ROS tools expect.
"""
from dps_common import stamps
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

STATE = "state"
TAU = "tau"
REFERENCE = "reference"
PATH = "path"
ODOM = "odom"
WRENCH = "tau_wrench"
STATUS = "controller/status"
ENVIRONMENT = "environment/force"
CLOCK = "/clock"

EARTH_FRAME = "odom_ned"      # REP-156 draft: earth-fixed NED
BODY_FRAME = "base_link_fsd"  # REP-156 draft: body forward-starboard-down


def stream_qos(depth=10000):
    """Reliable, transient-local stream (state, tau, reference, status, environment, odom,
    tau_wrench). The deep history matters: a sample a late-matching reader misses at first
    is repaired on the writer's next heartbeat (about 3 s with Fast DDS), so the writer must
    still hold it then; at lockstep speed (about 1,000 steps/s) that takes thousands."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def latched_qos():
    """Reliable, transient-local, depth 1 (path)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def clock_qos():
    """/clock: reliable, volatile, keep-last 10000 (so a recorder misses no tick)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def stamp_from_seconds(stamp, seconds):
    """Fill a builtin_interfaces/Time in place from float seconds (nanosecond rounding)."""
    stamp.sec, stamp.nanosec = stamps.split(seconds)
    return stamp


def seconds_from_stamp(stamp):
    return stamps.seconds(stamp.sec, stamp.nanosec)


# Every topic of the suite: name -> (ROS type, QoS factory). The recorder records these.
SUITE_TOPICS = {
    STATE: ("dps_msgs/msg/VesselState", stream_qos),
    TAU: ("dps_msgs/msg/ControlForce", stream_qos),
    REFERENCE: ("dps_msgs/msg/Reference", stream_qos),
    STATUS: ("dps_msgs/msg/ControllerStatus", stream_qos),
    ENVIRONMENT: ("dps_msgs/msg/EnvironmentForce", stream_qos),
    ODOM: ("nav_msgs/msg/Odometry", stream_qos),
    WRENCH: ("geometry_msgs/msg/WrenchStamped", stream_qos),
    PATH: ("nav_msgs/msg/Path", latched_qos),
    CLOCK: ("rosgraph_msgs/msg/Clock", clock_qos),
}


def message_class(type_name):
    """Python class of a ROS type name such as 'dps_msgs/msg/VesselState'."""
    import importlib
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)
