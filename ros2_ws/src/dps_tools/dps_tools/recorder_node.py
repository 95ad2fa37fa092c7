"""recorder_node: record suite topics into a rosbag2 bag directory with MCAP storage.

    recorder_node --ros-args -p output:=runs/<name>/bag [-p topics:="[state, tau]"] ...

Subscribes (raw, never deserialized, history ``queue_depth``) to every topic of ``topics``
(default: all of dps_common.topics.SUITE_TOPICS, in the node's namespace) and writes them
with dps_bag.BagWriter: <output>/<name>_<i>.mcap and metadata.yaml (rosbag2 Jazzy, version
9); log_time is the receive time, publish_time the publisher's source timestamp. Prints
'recorder ready: N topics' once every subscription exists. Parameters (read-only):
RecorderSettings (``output``, ``split_duration_s``, ``split_size_mb``, ``compression``,
``chunk_size_kb``, ``chunk_interval_s``, ``queue_depth``, ``reorder_window_s``,
``drain_timeout_s``) and the string lists ``topics`` and ``custom_data``.

QoS: reliable + transient-local first; when a publisher appears that this cannot match,
the topic is re-subscribed volatile (best-effort if need be). Order: files are in log-time
order (a reorder window of ``reorder_window_s``) and splits do not overlap; metadata.yaml is
rewritten at every split, and the open chunk is written out every ``chunk_interval_s``
(0.25 s), so a SIGKILL loses about the last ``reorder_window_s`` + ``chunk_interval_s`` of
messages and ``reindex`` salvages the rest. Stopping: SIGINT/SIGTERM start a drain (at
most ``drain_timeout_s``), a second signal stops at once. Executors: alone on the
SingleThreadedExecutor (message info); composed (``events_executor=True``) a message is
stamped with its callback's time. Manual: docs/bags.md.
"""
import signal
import sys
import time
from dataclasses import dataclass

from dps_bag import BagError, BagWriter, check_output_dir, one_line, qos_dict
from dps_common.node import SuiteNode, run, say
from dps_common.params import ParameterError
from dps_common.schema import setting
from dps_common.topics import SUITE_TOPICS, message_class
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

NAME = "recorder_node"
QUIET_S = 0.2       # drain ends once no message came for this long
TIMER_S = 0.05
DRAIN_BATCH = 500   # most messages taken from one subscription per executor callback


@dataclass
class RecorderSettings:
    """Settings of recorder_node (read-only: a recording keeps them from start to end)."""

    output: str = setting("", "bag directory to create; must not exist or be an empty "
                          "directory (required)")
    split_duration_s: float = setting(600.0, "start a new .mcap file once the open one spans "
                                      "this much receive time (0 = no duration splits)", "s",
                                      min=0.0, max=1.0e9)
    split_size_mb: float = setting(0.0, "start a new .mcap file once the open one reaches "
                                   "this size on disk (0 = no size splits)", "MB", min=0.0,
                                   max=1.0e7)
    compression: str = setting("zstd", "MCAP chunk compression", choices=("zstd", "none"))
    chunk_size_kb: int = setting(1024, "uncompressed size of an MCAP chunk", "KiB", min=1,
                                 max=1 << 20)
    chunk_interval_s: float = setting(0.25, "write the open MCAP chunk out once it spans "
                                      "this much receive time (0 = by size only): bounds "
                                      "what a SIGKILL loses", "s", min=0.0, max=3600.0)
    queue_depth: int = setting(10000, "history depth of each recording subscription",
                               "messages", min=1, max=10_000_000)
    reorder_window_s: float = setting(1.0, "messages are held this long (receive time) so "
                                      "each file is written in log-time order; a later "
                                      "arrival is written at the window edge and counted as "
                                      "late", "s", min=0.0, max=60.0)
    drain_timeout_s: float = setting(2.0, "after SIGINT/SIGTERM, keep writing queued messages "
                                     "until none came for 0.2 s or this long", "s", min=0.0,
                                     max=3600.0)


def _enum_name(enum_cls, value):
    try:
        return enum_cls(value).name.lower()
    except ValueError:
        return "unknown"


def qos_to_dict(qos):
    """Convert an rclpy QoSProfile to a rosbag2 version 9 profile dict."""
    return qos_dict(
        history=_enum_name(HistoryPolicy, qos.history), depth=qos.depth,
        reliability=_enum_name(ReliabilityPolicy, qos.reliability),
        durability=_enum_name(DurabilityPolicy, qos.durability),
        deadline_ns=qos.deadline.nanoseconds, lifespan_ns=qos.lifespan.nanoseconds,
        liveliness=_enum_name(LivelinessPolicy, qos.liveliness),
        liveliness_lease_duration_ns=qos.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions)


def suite_key(name):
    """SUITE_TOPICS key of a topic name given with or without a leading '/', or None."""
    for candidate in (name, name.lstrip("/"), "/" + name.lstrip("/")):
        if candidate in SUITE_TOPICS:
            return candidate
    return None


def compatible_request(requested, offered):
    """Return a QoS to request instead of `requested` that publishers offering `offered` match.

    `requested` and `offered` are QoSProfiles; the result is None when they all match already.

    Only the two policies that differ between the suite and rclpy's defaults are handled:
    a transient-local request does not match a volatile publisher, a reliable request not a
    best-effort one. A re-created subscription is always volatile: it must not receive the
    transient-local history a second time.
    """
    volatile = any(q.durability == DurabilityPolicy.VOLATILE for q in offered)
    best_effort = any(q.reliability == ReliabilityPolicy.BEST_EFFORT for q in offered)
    need_durability = requested.durability == DurabilityPolicy.TRANSIENT_LOCAL and volatile
    need_reliability = requested.reliability == ReliabilityPolicy.RELIABLE and best_effort
    if not (need_durability or need_reliability):
        return None
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=requested.depth,
                      reliability=ReliabilityPolicy.BEST_EFFORT if need_reliability
                      else requested.reliability,
                      durability=DurabilityPolicy.VOLATILE)


class _Entry:
    """One recorded topic: resolved name, type, current subscription and its QoS, bag id."""

    def __init__(self, key, msgtype, qos):
        self.key = key
        self.msgtype = msgtype
        self.qos = qos
        self.name = None
        self.sub = None
        self.tid = None


class RecorderNode(SuiteNode):
    """Record suite topics into a bag (see the module docstring)."""

    executor_kind = "single"  # its callbacks drain subscriptions with take_message
    SETTINGS = ((RecorderSettings, ""),)
    EXTRA_PARAMETERS = ("topics", "custom_data")

    def __init__(self, events_executor=False, **node_kwargs):
        """Declare the settings, subscribe, open the bag (``events_executor``: see Executors)."""
        super().__init__(NAME, **node_kwargs)
        if events_executor:
            self.executor_kind = "events"
        self._writer = None
        self._closed = False
        settings = self.declare_settings(RecorderSettings)
        values = {k: getattr(settings, k) for k in vars(settings)}
        topics = self._declare_topics()
        custom_data = self._declare_custom_data()
        self.check_overrides()     # before the bag directory is created
        output = values["output"].strip()
        if not output:
            raise ParameterError("parameter 'output' is required (the bag directory to create)")
        try:
            check_output_dir(output)
        except BagError as exc:
            raise ParameterError(f"parameter 'output' = {output!r}: {exc}") from None

        self._entries = []
        self._pending = set()    # entries whose graph is to be checked at the next tick
        self._next_check = 0     # round-robin graph check, one topic per tick
        for key in topics:
            requested = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=values["queue_depth"],
                                   reliability=ReliabilityPolicy.RELIABLE,
                                   durability=DurabilityPolicy.TRANSIENT_LOCAL)
            entry = _Entry(key, SUITE_TOPICS[key][0], requested)
            self._entries.append(entry)
            self._subscribe(len(self._entries) - 1)
            entry.name = entry.sub.topic_name
            change = compatible_request(entry.qos, self._offered(entry))
            if change is not None:   # an incompatible publisher is there already
                self._resubscribe(len(self._entries) - 1, change)

        self._reorder_window_s = values["reorder_window_s"]
        try:
            self._writer = BagWriter(
                output, compression=values["compression"],
                chunk_size=values["chunk_size_kb"] * 1024,
                split_duration_ns=int(values["split_duration_s"] * 1e9),
                split_size_bytes=int(values["split_size_mb"] * 1e6),
                reorder_window_ns=int(values["reorder_window_s"] * 1e9),
                chunk_interval_ns=int(values["chunk_interval_s"] * 1e9),
                custom_data=custom_data,
                library="dps_tools recorder_node")
        except (BagError, OSError) as exc:
            raise ParameterError(f"parameter 'output' = {output!r}: {one_line(exc)}") from None
        self._drain_timeout = values["drain_timeout_s"]
        self._stop_requested = None
        self._last_message = time.monotonic()
        self.create_timer(TIMER_S, self._on_timer)
        signal.signal(signal.SIGINT, self._on_signal)
        signal.signal(signal.SIGTERM, self._on_signal)
        names = ", ".join(e.name for e in self._entries)
        self.get_logger().info(f"recording {len(self._entries)} topics to {output}: {names}")
        print(f"recorder ready: {len(self._entries)} topics", flush=True)

    def _declare_topics(self):
        desc = ParameterDescriptor(
            description="topics to record (names as in dps_common.topics.SUITE_TOPICS, "
                        "resolved in the node namespace); default: all suite topics",
            type=ParameterType.PARAMETER_STRING_ARRAY)
        try:
            value = self.declare_parameter("topics", list(SUITE_TOPICS), desc).value
        except Exception as exc:  # noqa: BLE001 - wrong type on the command line
            raise ParameterError(f"parameter 'topics': {one_line(exc)}; expected a "
                                 f"string list such as \"[state, tau]\"") from None
        value = [str(v) for v in (value or [])]
        if not value:
            raise ParameterError("parameter 'topics' is empty; give at least one topic")
        keys, unknown = [], []
        for name in value:
            key = suite_key(name)
            if key is None:
                unknown.append(name)
            elif key not in keys:
                keys.append(key)
        if unknown:
            raise ParameterError(f"parameter 'topics': unknown topic(s) {', '.join(unknown)}; "
                                 f"known: {', '.join(SUITE_TOPICS)}")
        return keys

    def _declare_custom_data(self):
        desc = ParameterDescriptor(
            description="key=value strings stored in metadata.yaml custom_data, e.g. "
                        "custom_data:=\"[case=1, controller=rafc]\"",
            type=ParameterType.PARAMETER_STRING_ARRAY)
        try:
            value = self.declare_parameter("custom_data", Parameter.Type.STRING_ARRAY,
                                           desc).value
        except Exception as exc:  # noqa: BLE001 - wrong type on the command line
            raise ParameterError(f"parameter 'custom_data': {one_line(exc)}; expected "
                                 f"a list of key=value strings") from None
        data = {}
        for item in value or []:
            key, sep, val = str(item).partition("=")
            if not sep or not key.strip():
                raise ParameterError(f"parameter 'custom_data': item {item!r} is not key=value")
            data[key.strip()] = val.strip()
        return data

    # -- subscriptions and QoS interop -------------------------------------------------------
    def _subscribe(self, index):
        entry = self._entries[index]
        events = SubscriptionEventCallbacks(
            incompatible_qos=lambda _info, i=index: self._pending.add(i))
        entry.sub = self.create_subscription(message_class(entry.msgtype), entry.key,
                                             self._callback(index), entry.qos, raw=True,
                                             event_callbacks=events)

    def _offered(self, entry):
        """Offered QoS profiles of the topic's publishers of the right type (graph query)."""
        try:
            return [info.qos_profile for info in self.get_publishers_info_by_topic(entry.name)
                    if info.topic_type == entry.msgtype]
        except Exception:  # noqa: BLE001 - graph query failed: check again later
            return []

    def _resubscribe(self, index, qos):
        """Replace a topic's subscription by one requesting `qos` (see the docstring)."""
        entry = self._entries[index]
        old, old_qos = entry.sub, entry.qos
        entry.qos = qos
        self._subscribe(index)
        if entry.tid is not None:
            self._take_all(index, old)
        self.destroy_subscription(old)

        def _name(q):
            return (f"{_enum_name(ReliabilityPolicy, q.reliability)}/"
                    f"{_enum_name(DurabilityPolicy, q.durability)}")
        self.get_logger().info(
            f"{entry.name}: a publisher's QoS is incompatible with {_name(old_qos)}; "
            f"re-subscribed {_name(qos)} (messages sent during the switch may be lost)")

    def _watch_graph(self):
        """Re-subscribe topics that have a publisher the subscription cannot match.

        Checked: the topics whose subscription reported incompatible QoS, and one more per
        tick.
        """
        if not self._entries:
            return
        check = set(self._pending)
        self._pending.clear()
        check.add(self._next_check)
        self._next_check = (self._next_check + 1) % len(self._entries)
        for index in sorted(check):
            entry = self._entries[index]
            change = compatible_request(entry.qos, self._offered(entry))
            if change is not None:
                self._resubscribe(index, change)

    # -- recording ---------------------------------------------------------------------------
    def _register(self, index):
        """Add the topic to the bag at its first message, with the publishers' QoS."""
        entry = self._entries[index]
        profiles, digest = [], ""
        try:
            for info in self.get_publishers_info_by_topic(entry.name):
                if info.topic_type != entry.msgtype:
                    continue
                profiles.append(qos_to_dict(info.qos_profile))
                text = str(getattr(info, "topic_type_hash", "") or "")
                if text.startswith("RIHS01_") and set(text[7:]) - {"0"}:
                    digest = digest or text
        except Exception:  # noqa: BLE001 - graph query failed: fall back to the suite QoS
            profiles = []
        if not profiles:
            profiles = [qos_to_dict(SUITE_TOPICS[entry.key][1]())]
        entry.tid = self._writer.add_topic(entry.name, entry.msgtype, profiles, digest or None)
        return entry.tid

    def _record(self, index, data, info):
        entry = self._entries[index]
        if entry.tid is None:
            self._register(index)
        received = info.get("received_timestamp") or time.time_ns()
        self._writer.write(entry.tid, received, data, info.get("source_timestamp") or received,
                           info.get("publication_sequence_number") or 0)

    def _take_all(self, index, sub, limit=None):
        """Take and record what `sub` has queued (at most `limit`); return the number."""
        count = 0
        while limit is None or count < limit:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, True)
            if taken is None:
                break
            self._record(index, *taken)
            count += 1
        return count

    def _callback(self, index):
        def callback(data, info, drain=True):
            try:
                self._record(index, data, info)
                # SingleThreadedExecutor: take what else is queued on this subscription right
                # here (one executor round per message costs ~100 us, a direct take a few us);
                # the EventsExecutor has an event per message, at a few us each
                if drain:
                    self._take_all(index, self._entries[index].sub, DRAIN_BATCH - 1)
                self._last_message = time.monotonic()
            except Exception as exc:  # noqa: BLE001 - one line, exit code 1
                if self.failure is None:
                    self.failure = f"cannot write the bag: {one_line(exc)}"
                self.done = True
        if self.executor_kind != "events":
            return callback

        def event(data):
            now = time.time_ns()   # the message info is not passed (see Executors)
            callback(data, {"received_timestamp": now, "source_timestamp": now}, False)
        return event

    def _on_timer(self):
        now = time.monotonic()
        try:
            if self._stop_requested is not None:
                quiet = now - self._last_message >= QUIET_S
                if quiet or now - self._stop_requested >= self._drain_timeout:
                    # what the subscriptions hold now was received before the end: keep it
                    for index, entry in enumerate(self._entries):
                        self._take_all(index, entry.sub)
                    self.done = True
                return
            self._watch_graph()
            self._writer.tick(time.time_ns())
        except Exception as exc:  # noqa: BLE001
            if self.failure is None:
                self.failure = f"cannot write the bag: {one_line(exc)}"
            self.done = True

    def _on_signal(self, signum, frame):
        self.request_stop()

    def request_stop(self):
        """Start the drain (see Stopping in the module docstring); a second call ends at once."""
        if self._stop_requested is not None:
            self.done = True
            return
        self._stop_requested = time.monotonic()
        self._last_message = min(self._last_message, self._stop_requested)

    def close(self):
        """Write the buffer, close the bag and log the one-line summary (idempotent)."""
        if self._closed or self._writer is None:
            return
        self._closed = True
        try:
            meta = self._writer.close()
        except Exception as exc:  # noqa: BLE001
            print(f"{NAME}: cannot close the bag {self._writer.path}: {one_line(exc)}",
                  file=sys.stderr)
            return
        stats = self._writer.stats
        counts = ", ".join(f"{t['topic_metadata']['name']}={t['message_count']}"
                           for t in meta["topics_with_message_count"])
        say(self,
            f"recorder closed {self._writer.path}: {meta['message_count']} messages in "
            f"{len(meta['files'])} file(s), {meta['duration']['nanoseconds'] * 1e-9:.3f} s; "
            f"late={stats['late']} (beyond the {self._reorder_window_s:g} s reorder window, "
            f"written at its edge, at most {stats['late_max_ns'] * 1e-6:.1f} ms late), "
            f"topic_order={stats['topic_order']} (raised to keep their topic's order)"
            f"{': ' + counts if counts else ''}")


def main(args=None):
    """Entry point of recorder_node."""
    sys.exit(run(RecorderNode, NAME, args=args))


if __name__ == "__main__":
    main()
