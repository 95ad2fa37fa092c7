"""The live view's WebSocket server: foxglove-sdk, protocol foxglove.sdk.v1 (no rclpy).

    server = LiveServer(port=8765, name="dps", params=None, client_topics=None)
    server.forward(topic, msgtype, data)   # raw CDR of a message; advertised at its first
    server.close()                         # counts: server.forwarded, server.scene_sent

Binds to 127.0.0.1 only. Every topic is a channel of encoding ``cdr`` with its ros2msg
schema (the full definition text, as our bags store it: dps_bag.message_definition), created
at the topic's first message. Log times are simulated time: the message's own stamp (types
that begin with a Header or a Time) or else the latest ``/clock``; ``/clock`` messages also
set the server's time (the Time capability), so a client's clock follows the simulation.
The scene channels (dps_tools.scene) are advertised from the start and filled from the state,
reference, path and thruster messages while a client is subscribed to them (``scene="always"``:
always, as a replay does).

Capabilities: Time; Parameters (with ``params``, an object with get(names), set(parameters)
-> (values, refusals), subscribe(names), unsubscribe(names): dps_tools.live_params); ClientPublish
(with ``client_topics``: advertise(channel) -> refusal or None, unadvertise(id), message(id,
data) -> refusal or None). A refusal is a one-line text sent to every client as an error
status. Clients offering only foxglove.websocket.v1 (older Foxglove, Lichtblick) are refused
by the SDK at the handshake (HTTP 400).
"""
import struct
import threading

import foxglove
from dps_bag import message_definition
from foxglove import Channel, Context, Schema, StatusLevel
from foxglove.websocket import Capability, ServerListener

from dps_tools import scene as scenelib
from dps_tools.live_args import DEFAULT_PORT, HOST

BACKLOG = 100_000      # outgoing messages buffered per client before the oldest is dropped
CLOCK = "/clock"
_STAMP = struct.Struct("<iI")


def starts_with_stamp(definition):
    """Return True when a ros2msg definition's first field is a Header or a Time."""
    for line in definition.splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            return line.split()[0] in ("std_msgs/Header", "builtin_interfaces/Time")
    return False


def stamp_ns(data):
    """Return the leading stamp (int32 sec, uint32 nanosec) of little-endian CDR, in ns."""
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


class _Listener(ServerListener):
    """foxglove-sdk callbacks (server threads) -> the parameter and client-topic bridges."""

    def __init__(self, server):
        self.server = server

    def on_subscribe(self, client, channel):
        self.server.subscriptions[channel.topic] = \
            self.server.subscriptions.get(channel.topic, 0) + 1

    def on_unsubscribe(self, client, channel):
        self.server.subscriptions[channel.topic] = max(
            0, self.server.subscriptions.get(channel.topic, 0) - 1)

    def on_get_parameters(self, client, param_names, request_id=None):
        values, refusals = self.server.params.get(list(param_names))
        self.server.refuse(refusals)
        return values

    def on_set_parameters(self, client, parameters, request_id=None):
        values, refusals = self.server.params.set(list(parameters))
        self.server.refuse(refusals)
        return values

    def on_parameters_subscribe(self, param_names):
        self.server.params.subscribe(list(param_names))

    def on_parameters_unsubscribe(self, param_names):
        self.server.params.unsubscribe(list(param_names))

    def on_client_advertise(self, client, channel):
        self.server.refuse([self.server.client_topics.advertise(client.id, channel)])

    def on_client_unadvertise(self, client, client_channel_id):
        self.server.client_topics.unadvertise(client.id, client_channel_id)

    def on_message_data(self, client, client_channel_id, data):
        self.server.refuse([self.server.client_topics.message(client.id, client_channel_id,
                                                              data)])


class LiveServer:
    """Forward raw CDR messages to Foxglove clients (see the module docstring)."""

    def __init__(self, port=DEFAULT_PORT, name="dps", params=None, client_topics=None,
                 scene=None, scene_mode="subscribed"):
        self.params, self.client_topics = params, client_topics
        self.context = Context()
        self.channels = {}           # topic -> (Channel, leading stamp?)
        self.forwarded = {}          # topic -> messages logged to the channel
        self.subscriptions = {}      # topic -> clients subscribed (server callbacks)
        self.scene_sent = 0
        self.clock_ns = 0
        self._lock = threading.Lock()
        self.stopped = False
        self.scene = scene if scene is not None else scenelib.SceneBuilder()
        self.scene_mode = scene_mode
        caps = [Capability.Time]
        if params is not None:
            caps.append(Capability.Parameters)
        if client_topics is not None:
            caps.append(Capability.ClientPublish)
        self.server = foxglove.start_server(
            name=name, host=HOST, port=port, capabilities=caps, server_listener=_Listener(self),
            supported_encodings=["cdr", "json"], context=self.context,
            message_backlog_size=BACKLOG)
        self.host, self.port = HOST, self.server.port
        self.scene_channels = {t: self._channel(t, typ, scenelib.definition(typ))[0]
                               for t, typ in scenelib.SCENE_TYPES.items()}

    def _channel(self, topic, msgtype, definition):
        ch = Channel(topic, schema=Schema(name=msgtype, encoding="ros2msg",
                                          data=definition.encode()),
                     message_encoding="cdr", context=self.context)
        entry = (ch, starts_with_stamp(definition))
        self.channels[topic] = entry
        self.forwarded.setdefault(topic, 0)
        return entry

    def advertise(self, topic, msgtype):
        """Create ``topic``'s channel now (before its first message; replay does)."""
        if topic not in self.channels:
            self._channel(topic, msgtype, message_definition(msgtype))

    def forward(self, topic, msgtype, data):
        """Log one message (raw CDR) of ``topic`` (absolute name) to its channel; the scene."""
        entry = self.channels.get(topic)
        if entry is None:
            entry = self._channel(topic, msgtype, message_definition(msgtype))
        channel, stamped = entry
        log_time = stamp_ns(data) if stamped else 0
        if topic == CLOCK:
            self.clock_ns = log_time
            self.server.broadcast_time(log_time)
        if not log_time:
            log_time = self.clock_ns
        channel.log(bytes(data), log_time=log_time)
        self.forwarded[topic] += 1
        if self.scene_mode == "always" or any(self.subscriptions.get(t)
                                              for t in self.scene_channels):
            for scene_topic, payload, t in self.scene.feed(topic, data, log_time):
                self.scene_channels[scene_topic].log(payload, log_time=t)
                self.forwarded[scene_topic] += 1
                self.scene_sent += 1

    def publish_parameters(self, values):
        """Send parameter values (foxglove.Parameter list) to the clients subscribed to them."""
        if values:
            self.server.publish_parameter_values(values)

    def refuse(self, reasons):
        """Send each non-empty one-line reason to every client as an error status."""
        for reason in reasons:
            if reason:
                self.server.publish_status(reason, StatusLevel.Error)

    def status(self, text, level=StatusLevel.Info):
        """Send a one-line status to every client."""
        self.server.publish_status(text, level)

    def close(self):
        """Stop the server (idempotent; logging and status calls then have no effect)."""
        with self._lock:
            if not self.stopped:
                self.stopped = True
                self.server.stop()
