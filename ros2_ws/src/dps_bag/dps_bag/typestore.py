"""rosbags typestore with the standard ROS 2 Jazzy types plus dps_msgs.

The dps_msgs definitions are read from the installed share directory (found through
AMENT_PREFIX_PATH) or, without a build, from the source tree. No rclpy import.
"""
import os
from functools import lru_cache
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

DPS_TYPES = ("VesselState", "ControlForce", "Reference", "ControllerStatus", "EnvironmentForce",
             "ThrusterCommand", "ThrusterState", "ThrustAllocation")
DPS_TYPES += ("SensorMeasurement",)   # sensor_node
DPS_TYPES += ("SelectorStatus", "ControllerHeartbeat")   # a redundant controller pair


def dps_msg_dir():
    """Directory holding the dps_msgs .msg files."""
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        candidate = Path(prefix) / "share" / "dps_msgs" / "msg"
        if candidate.is_dir():
            return candidate
    source = Path(__file__).resolve().parents[2] / "dps_msgs" / "msg"
    if source.is_dir():
        return source
    raise FileNotFoundError("dps_msgs message definitions not found (build ros2_ws first)")


def dps_msg_definitions():
    """{'dps_msgs/msg/Name': msg text} for every dps_msgs type."""
    folder = dps_msg_dir()
    return {f"dps_msgs/msg/{name}": (folder / f"{name}.msg").read_text() for name in DPS_TYPES}


@lru_cache(maxsize=1)
def typestore():
    """ROS 2 Jazzy typestore with dps_msgs registered."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name, text in dps_msg_definitions().items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store
