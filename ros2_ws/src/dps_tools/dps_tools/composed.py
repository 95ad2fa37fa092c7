"""composed: several suite nodes in one process and one executor (ROS 2 composition).

    composed --node plant_node --ros-args -p seed:=3 --node rafc_node --node waypoint_node \
             --ros-args -p path:=case2 --node recorder_node --ros-args -p output:=bag

Each ``--node NAME`` starts a segment: NAME is one of COMPONENTS (the suite's executables),
what follows up to the next ``--node`` is that node's own command line (``--ros-args`` with
``-p``, ``--params-file``, ``-r`` remappings, ``__node:=``...), applied to it alone
(``use_global_arguments=False``), exactly as the node's executable would take it. The nodes
are separate ROS nodes (own names, parameters and parameter services, ``ros2 param set``
works on each) spun by one executor; a lockstep run gives the same trajectories as one
process per node, bit for bit (the lockstep contract, not the process layout, fixes them).

The run ends when the first node ends (the plant at its duration, or any node that fails):
every other node is then asked to stop (the recorder drains and closes its bag) and the process
exits 0, 1 (a node failed: its one-line reason last on stderr, prefixed with its node name)
or 2 (bad arguments or parameters). Ctrl-C/SIGTERM stops every node the same way.
"""
import sys

from dps_common.cli import UsageError
from dps_common.node import run_nodes
from dps_control import laws
from dps_control.allocator_node import ThrustAllocatorNode
from dps_control.control_node import ControlNode
from dps_control.observer_node import ObserverNode
from dps_control.selector_node import SelectorNode
from dps_control.waypoint_node import WaypointNode
from dps_sim.plant_node import PlantNode
from dps_sim.sensor_node import SensorNode
from dps_tools.foxglove_node import FoxgloveNode
from dps_tools.recorder_node import RecorderNode

#: component name (the executable's) -> (node class, fixed keyword arguments)
COMPONENTS = {
    "plant_node": (PlantNode, {}),
    "waypoint_node": (WaypointNode, {}),
    "thrust_allocator": (ThrustAllocatorNode, {}),
    "sensor_node": (SensorNode, {}),
    "observer_node": (ObserverNode, {}),
    "command_selector": (SelectorNode, {}),
    # one EventsExecutor for all (see recorder_node's "Executors")
    "recorder_node": (RecorderNode, {"events_executor": True}),
    "foxglove_node": (FoxgloveNode, {}),
    # shared_process: a crash fault leaves the graph instead of killing the process
    **{laws.node_name(c): (ControlNode, {"default_controller": c, "shared_process": True})
       for c in laws.LAWS},
    "control_node": (ControlNode, {"default_controller": "rafc", "node_name": "control_node",
                                   "shared_process": True}),
}
NAME = "composed"


def parse_segments(argv):
    """``[--node NAME [ARG ...]] ...`` -> [(NAME, [ARG ...])]; UsageError (one line)."""
    if not argv or argv[0] in ("-h", "--help"):
        raise UsageError("usage: composed --node NAME [--ros-args ...] [--node NAME ...] "
                         f"(NAME one of {', '.join(COMPONENTS)})")
    if argv[0] != "--node":
        raise UsageError(f"'{argv[0]}': expected --node NAME first")
    segments = []
    for arg in argv:
        if arg == "--node":
            segments.append(None)
        elif segments[-1] is None:
            if arg not in COMPONENTS:
                raise UsageError(f"--node '{arg}': unknown (expected one of "
                                 f"{', '.join(COMPONENTS)})")
            segments[-1] = (arg, [])
        else:
            segments[-1][1].append(arg)
    if segments[-1] is None:
        raise UsageError("--node needs a name")
    return segments


def factory(component, node_args):
    """Return a callable creating ``component`` with its own command line ``node_args``."""
    node_class, fixed = COMPONENTS[component]

    def make():
        return node_class(cli_args=list(node_args), use_global_arguments=False, **fixed)
    return make


def main(argv=None):
    """Entry point of ``composed``."""
    argv = sys.argv[1:] if argv is None else argv
    try:
        segments = parse_segments(argv)
    except UsageError as exc:
        print(f"{NAME}: {exc}", file=sys.stderr)
        sys.exit(2)
    sys.exit(run_nodes([(c, factory(c, a)) for c, a in segments], NAME, args=[]))
