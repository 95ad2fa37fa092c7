"""foxglove_node: the live view of a run, a Foxglove WebSocket server on 127.0.0.1.

    foxglove_node --ros-args [-p port:=8765] [-p thrusters_file:=FILE]

Subscribes every suite topic (dps_common.topics.SUITE_TOPICS, in the node's namespace; raw,
reliable, transient local like recorder_node, re-subscribed volatile when a publisher that
does not offer it appears: a user's default-QoS node) and forwards each message's CDR bytes
to the clients with its ros2msg schema, a channel per topic advertised at its first
message, with the 3D scene built from them (dps_tools.live_server, dps_tools.scene;
``thrusters_file``: the layout of the thruster arrows, the plant's). Protocol
foxglove.sdk.v1 (foxglove-sdk; clients that offer only foxglove.websocket.v1 are refused).

- Parameters: every node's ROS parameters through its parameter services
  (dps_tools.live_params): get, set (validated by the node's schema; a refusal reaches the
  clients as an error status), subscribe (from /parameter_events).
- Client publishing: a client channel (encoding cdr or json) of an installed ROS type becomes
  a publisher of that topic (a suite topic with the suite's QoS): e.g. the operator
  ``setpoint`` (geometry_msgs/PoseStamped) that waypoint_node takes. CDR is checked by
  deserializing it; JSON fills the message's fields (an unknown field is refused).

On close it logs what it forwarded per topic, the scene messages and the client messages.
It never ends by itself: a supervisor (run_case) or Ctrl-C stops it. A port it cannot bind
gives one line and exit 2.
"""
import json
from dataclasses import dataclass

from dps_common import topics
from dps_common.node import SuiteNode, run, say
from dps_common.params import ParameterError
from dps_common.schema import setting
from dps_common.thrusters import ThrusterFileSettings, load_layout
from rcl_interfaces.msg import ParameterEvent
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.qos import qos_profile_parameter_events
from rclpy.serialization import deserialize_message

from dps_tools import live_server
from dps_tools.live_params import ParameterBridge
from dps_tools.recorder_node import compatible_request
from dps_tools.scene import SceneBuilder

NAME = "foxglove_node"
TICK_S = 0.2      # how often QoS mismatches reported by events are repaired


@dataclass
class FoxgloveNodeSettings:
    """Settings of foxglove_node (read-only)."""

    port: int = setting(live_server.DEFAULT_PORT, "TCP port of the WebSocket server (bound to "
                        "127.0.0.1 only; 0 = any free port, printed)", min=0, max=65535)


class ClientTopics:
    """Client channels -> ROS publishers of the node (see the module docstring)."""

    def __init__(self, node):
        self.node = node
        self.channels = {}      # (client id, channel id) -> (publisher, class, encoding)
        self.received = 0

    def advertise(self, client_id, channel):
        """Create the publisher of a client channel; a one-line refusal or None."""
        name = channel.schema_name or ""
        parts = name.split("/")
        msgtype = f"{parts[0]}/msg/{parts[-1]}" if len(parts) in (2, 3) else name
        if channel.encoding not in ("cdr", "json"):
            return f"client channel {channel.topic}: encoding {channel.encoding!r} " \
                   f"(use cdr or json)"
        try:
            cls = topics.message_class(msgtype)
        except (ImportError, AttributeError, ValueError):
            return f"client channel {channel.topic}: type {name!r} is not installed here"
        key = next((k for k in topics.SUITE_TOPICS if "/" + k.lstrip("/") ==
                    "/" + channel.topic.lstrip("/")), None)
        qos = topics.SUITE_TOPICS[key][1]() if key else 10
        if key and topics.SUITE_TOPICS[key][0] != msgtype:
            return f"client channel {channel.topic}: type {msgtype}, but the suite's " \
                   f"{key} is {topics.SUITE_TOPICS[key][0]}"
        pub = self.node.counted_publisher(cls, channel.topic, qos)
        self.channels[(client_id, channel.id)] = (pub, cls, channel.encoding)
        self.node.get_logger().info(f"client {client_id} publishes {channel.topic} "
                                    f"({msgtype}, {channel.encoding})")
        return None

    def unadvertise(self, client_id, channel_id):
        """Forget a client channel (its publisher stays until the node closes)."""
        self.channels.pop((client_id, channel_id), None)

    def message(self, client_id, channel_id, data):
        """Publish a client's message; a one-line refusal or None."""
        entry = self.channels.get((client_id, channel_id))
        if entry is None:
            return f"client message on channel {channel_id}: not advertised"
        pub, cls, encoding = entry
        try:
            if encoding == "cdr":
                deserialize_message(bytes(data), cls)      # refuse bytes that are no cls
                msg = bytes(data)
            else:
                msg = fill_message(cls(), json.loads(bytes(data).decode()))
        except Exception as exc:  # noqa: BLE001 - a client's bytes: refuse, never crash
            return f"client message on {pub.publisher.topic_name}: {' '.join(str(exc).split())}"
        pub.publish(msg)
        self.received += 1
        return None


def fill_message(msg, data):
    """Set the fields of ROS message ``msg`` from a JSON object (nested); return msg."""
    if not isinstance(data, dict):
        raise ValueError(f"expected a JSON object for {type(msg).__name__}, got {data!r}")
    fields = msg.get_fields_and_field_types()
    for key, value in data.items():
        if key not in fields:
            raise ValueError(f"{type(msg).__name__} has no field {key!r}")
        current = getattr(msg, key)
        if hasattr(current, "get_fields_and_field_types"):
            fill_message(current, value)
        elif fields[key] in ("double", "float"):
            setattr(msg, key, float(value))
        else:
            setattr(msg, key, value)
    return msg


class FoxgloveNode(SuiteNode):
    """The live view's server node (see the module docstring)."""

    SETTINGS = ((FoxgloveNodeSettings, ""), (ThrusterFileSettings, ""))

    def __init__(self, **node_kwargs):
        super().__init__(NAME, **node_kwargs)
        settings = self.declare_settings(FoxgloveNodeSettings)
        layout_file = self.declare_settings(ThrusterFileSettings).thrusters_file
        try:
            scene = SceneBuilder(layout=load_layout(layout_file or None))
        except (OSError, ValueError) as exc:
            raise ParameterError(f"parameter 'thrusters_file' = {layout_file!r}: "
                                 f"{' '.join(str(exc).split())}") from None
        self.bridge = ParameterBridge(self)
        self.client_topics = ClientTopics(self)
        try:
            self.server = live_server.LiveServer(
                port=settings.port, name=f"DPS suite ({self.get_fully_qualified_name()})",
                params=self.bridge, client_topics=self.client_topics, scene=scene)
        except Exception as exc:  # noqa: BLE001 - the SDK's error for a port in use
            self.bridge.close()
            raise ParameterError(f"parameter 'port' = {settings.port}: cannot serve on "
                                 f"{live_server.HOST}:{settings.port}: "
                                 f"{' '.join(str(exc).split())}") from None
        self._subs, self._pending = {}, set()
        for key in topics.SUITE_TOPICS:
            self._subscribe(key, topics.latched_qos() if key == topics.PATH
                            else topics.publisher_qos())
        self.create_subscription(ParameterEvent, "/parameter_events", self._on_parameters,
                                 qos_profile_parameter_events)
        self.create_timer(TICK_S, self._on_tick)
        url = f"ws://{live_server.HOST}:{self.server.port}"
        self.get_logger().info(f"serving {len(self._subs)} topics on {url} (foxglove.sdk.v1)")
        print(f"foxglove_node ready: {url}", flush=True)

    # -- subscriptions: transient local first (the history of the suite's publishers, so a
    # viewer that matched late misses nothing), volatile once a publisher does not offer it
    def _subscribe(self, key, qos):
        msgtype = topics.SUITE_TOPICS[key][0]
        name, forward = self.resolve_topic_name(key), self.server.forward
        events = SubscriptionEventCallbacks(
            incompatible_qos=lambda _info, k=key: self._pending.add(k))
        self._subs[key] = self.create_subscription(
            topics.message_class(msgtype), key, lambda data: forward(name, msgtype, data), qos,
            raw=True, event_callbacks=events)

    def _on_tick(self):
        """Re-subscribe the topics a publisher's QoS did not match (as recorder_node does)."""
        while self._pending:
            key = self._pending.pop()
            old = self._subs[key]
            offered = [i.qos_profile for i in self.get_publishers_info_by_topic(old.topic_name)]
            qos = compatible_request(old.qos_profile, offered)
            if qos is not None:
                self._subscribe(key, qos)
                self.destroy_subscription(old)
                self.get_logger().info(f"{old.topic_name}: re-subscribed volatile for a "
                                       f"publisher that does not offer transient local")

    def _on_parameters(self, event):
        self.server.publish_parameters(self.bridge.on_event(event))

    def close(self):
        """Log the counts, stop the server and the parameter bridge, then the contract's close."""
        server = getattr(self, "server", None)
        if server is not None:
            counts = {t: n for t, n in server.forwarded.items() if n}
            say(self, f"forwarded: {counts}; scene messages: {server.scene_sent}; client "
                      f"messages published: {self.client_topics.received}")
            for note in server.scene.warnings:
                say(self, f"scene: {note}")
            server.close()
            self.bridge.close()
        super().close()


def main(args=None):
    """Entry point of foxglove_node."""
    raise SystemExit(run(FoxgloveNode, NAME, args))


if __name__ == "__main__":
    main()
