"""Writing rosbag2 bags with MCAP storage: BagWriter, message definitions, type hashes.

    BagWriter(path, compression="zstd", chunk_size=1 MiB, split_duration_ns=0,
              split_size_bytes=0, reorder_window_ns=0)
        .add_topic(name, msgtype, offered_qos_profiles) -> topic id
        .write(tid, log_time, data, publish_time, sequence)
        .tick(now_ns)       (release buffered messages, duration splits; call periodically)
        .close()            -> final metadata (rosbag2_bagfile_information dict)

Layout: <path>/<name>_0.mcap, <name>_1.mcap, ... (<name> = the directory's base name) and
metadata.yaml (rosbag2 Jazzy, version 9), schemas and channels as rosbag2's MCAP plugin
writes them, MCAP chunk compression. Every file is in log-time order and the splits do not
overlap: a reorder buffer (a heap) holds each message until the newest log time seen (or
the clock given to tick()) is ``reorder_window_ns`` past it; a message earlier than its
topic's previous one gets that one's log time (stats 'topic_order'), one earlier than the
last written gets that edge (stats 'late', 'late_max_ns'). Splits are decided on the sorted
stream (``split_duration_ns``, ``split_size_bytes``); closing one finishes its file (fsync)
and rewrites metadata.yaml atomically. The open chunk is written out once it spans
``chunk_interval_ns`` of log time (or holds ``chunk_size`` bytes) and each file starts with
a metadata record holding custom_data, so a SIGKILL loses about ``reorder_window_ns`` +
``chunk_interval_ns`` of messages: dps_bag.reindex salvages every complete chunk of the cut
file. The full rules: docs/bags.md.
"""
import heapq
import os
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from dps_common import yamlio

from dps_bag.metadata import (
    METADATA,
    BagError,
    bag_metadata,
    file_entry,
    load_metadata,
    qos_yaml,
    topic_entry,
    write_metadata,
)
from dps_bag.salvage import RECORDING
from dps_bag.typestore import dps_msg_dir, typestore

DELIMITER = "=" * 80 + "\n"


# --------------------------------------------------------------------------------------------
# Message definitions (rosbag2 MCAP schema text) and type hashes
# --------------------------------------------------------------------------------------------
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
               "int32", "uint32", "int64", "uint64", "string"}


def msg_file(package, name):
    """Return package/name's installed .msg file (dps_msgs: share dir or source tree), or None."""
    if package == "dps_msgs":
        candidate = dps_msg_dir() / f"{name}.msg"
        return candidate if candidate.is_file() else None
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    for prefix in prefixes:
        candidate = Path(prefix) / "share" / package / "msg" / f"{name}.msg"
        if candidate.is_file():
            return candidate
    return None


def _msg_text(type_name):
    parts = type_name.split("/")
    package, name = parts[0], parts[-1]
    path = msg_file(package, name)
    if path is None:
        raise FileNotFoundError(type_name)
    return package, path.read_text()


def _typestore(store):
    if store is None:
        store = typestore()
    return store


def message_definition(msgtype, store=None):
    r"""Full definition text of `msgtype` the way rosbag2's MCAP plugin stores it.

    The type's .msg file, then '=' * 80 + '\nMSG: pkg/Type\n' + text for every nested type
    (depth first, each once). Falls back to the rosbags typestore's generated text when a
    .msg file is not installed.
    """
    seen = set()

    def append(type_name):
        package, text = _msg_text(type_name)
        result = text
        deps = set()
        for match in _FIELD_TYPE.finditer(text):
            dep = match.group(1)
            if dep in _PRIMITIVES:
                continue
            deps.add(dep if "/" in dep else f"{package}/{dep}")
        for dep in sorted(deps):
            if dep not in seen:
                seen.add(dep)
                result += "\n" + DELIMITER + "MSG: " + dep + "\n" + append(dep)
        return result

    try:
        return append(msgtype)
    except FileNotFoundError:
        return _typestore(store).generate_msgdef(msgtype, ros_version=2)[0]


def type_hash(msgtype, store=None):
    """RIHS01 type description hash of `msgtype` (rosbags typestore; '' when unknown)."""
    try:
        return _typestore(store).hash_rihs01(msgtype)
    except Exception:  # noqa: BLE001 - unknown type: rosbag2 writes '' as well
        return ""


def check_output_dir(path):
    """Raise BagError unless `path` is absent or an empty directory."""
    path = Path(path)
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        kind = "directory" if path.is_dir() else "file"
        raise BagError(f"{path}: {kind} exists and is not empty; refusing to overwrite")


# --------------------------------------------------------------------------------------------
# BagWriter
# --------------------------------------------------------------------------------------------
@dataclass
class _Topic:
    name: str
    msgtype: str
    qos: list
    type_hash: str
    msgdef: str
    count: int = 0          # messages in closed files
    last_in: int = None     # log time of the topic's last accepted message


@dataclass
class _File:
    path: Path
    stream: object
    writer: object
    channels: dict = field(default_factory=dict)   # topic id -> channel id
    schemas: dict = field(default_factory=dict)    # msgtype -> schema id
    counts: dict = field(default_factory=dict)     # topic id -> count
    first: int = None
    last: int = None
    opened_ns: int = 0
    messages: int = 0
    chunk_first: int = None    # log time of the open chunk's first message


class BagWriter:
    """Write a rosbag2 bag directory with MCAP storage (see the module docstring).

    Not thread-safe: call from one thread.
    """

    def __init__(self, path, *, compression="zstd", chunk_size=1 << 20, split_duration_ns=0,
                 split_size_bytes=0, reorder_window_ns=0, custom_data=None,
                 library="dps_bag", store=None, chunk_interval_ns=0):
        from mcap.writer import CompressionType
        if compression not in ("zstd", "none"):
            raise BagError(f"compression {compression!r}: must be zstd or none")
        if reorder_window_ns < 0:
            raise BagError(f"reorder window {reorder_window_ns} ns: must be >= 0")
        self.path = Path(path)
        check_output_dir(self.path)
        self.path.mkdir(parents=True, exist_ok=True)
        self.name = self.path.name
        self.metadata_path = self.path / METADATA
        self._ctype = CompressionType.ZSTD if compression == "zstd" else CompressionType.NONE
        self.chunk_size = int(chunk_size)
        self.split_duration_ns = int(split_duration_ns)
        self.split_size_bytes = int(split_size_bytes)
        self.reorder_window_ns = int(reorder_window_ns)
        self.chunk_interval_ns = int(chunk_interval_ns)
        self.custom_data = dict(custom_data or {})
        self.library = library
        self._store = store
        self.topics = []                 # _Topic, index = topic id
        self._by_name = {}
        self.closed = []                 # 'files' entries of the closed files
        self._file = None
        self._index = 0
        self._closed_bag = False
        self._heap = []                  # (log_time, arrival, tid, data, publish_time, seq)
        self._arrival = 0
        self._watermark = None           # messages up to this log time have been released
        self._edge = None                # log time of the last message written
        self.stats = {"late": 0, "late_max_ns": 0, "topic_order": 0}

    # -- topics ------------------------------------------------------------------------------
    def add_topic(self, name, msgtype, offered_qos_profiles=None, topic_type_hash=None,
                  msgdef=None):
        """Register a topic (once per name); return its id for write()."""
        if name in self._by_name:
            return self._by_name[name]
        topic = _Topic(name=name, msgtype=msgtype, qos=list(offered_qos_profiles or []),
                       type_hash=topic_type_hash or type_hash(msgtype, self._store),
                       msgdef=msgdef if msgdef is not None else
                       message_definition(msgtype, self._store))
        self.topics.append(topic)
        tid = len(self.topics) - 1
        self._by_name[name] = tid
        if self._file is not None:
            self._register(self._file, tid)
        return tid

    def _register(self, f, tid):
        topic = self.topics[tid]
        schema = f.schemas.get(topic.msgtype)
        if schema is None:
            schema = f.writer.register_schema(name=topic.msgtype, encoding="ros2msg",
                                              data=topic.msgdef.encode())
            f.schemas[topic.msgtype] = schema
        f.channels[tid] = f.writer.register_channel(
            topic=topic.name, message_encoding="cdr", schema_id=schema,
            metadata={"offered_qos_profiles": qos_yaml(topic.qos),
                      "topic_type_hash": topic.type_hash})
        f.counts[tid] = 0

    # -- files -------------------------------------------------------------------------------
    def _open(self):
        from mcap.writer import Writer
        path = self.path / f"{self.name}_{self._index}.mcap"
        self._index += 1
        stream = open(path, "xb")
        writer = Writer(stream, chunk_size=self.chunk_size, compression=self._ctype)
        writer.start(profile="ros2", library=self.library)
        writer.add_metadata(RECORDING, {"custom_data": yamlio.dump(self.custom_data)})
        f = _File(path=path, stream=stream, writer=writer, opened_ns=time.time_ns())
        for tid in range(len(self.topics)):
            self._register(f, tid)
        self._file = f
        return f

    def _topic_entries(self, counts):
        return [topic_entry(t.name, t.msgtype, t.qos, t.type_hash, counts[i])
                for i, t in enumerate(self.topics)]

    def split(self):
        """Close the open file (if any) and rewrite metadata.yaml.

        The next message written opens a new file. Buffered messages stay buffered (they
        belong to later files).
        """
        f, self._file = self._file, None
        if f is None:
            return
        entry = file_entry(f.path.name, f.first, f.last, f.messages, f.opened_ns)
        own = [f.counts.get(i, 0) for i in range(len(self.topics))]
        single = bag_metadata([entry], self._topic_entries(own), self.custom_data)
        f.writer.add_metadata("rosbag2", {"serialized_metadata": yamlio.dump(single)})
        f.writer.finish()
        f.stream.flush()
        os.fsync(f.stream.fileno())
        f.stream.close()
        for i, topic in enumerate(self.topics):
            topic.count += own[i]
        self.closed.append(entry)
        write_metadata(self.path, bag_metadata(
            self.closed, self._topic_entries([t.count for t in self.topics]), self.custom_data))

    # -- messages ----------------------------------------------------------------------------
    def write(self, tid, log_time, data, publish_time=None, sequence=0):
        """Accept one serialized message (log_time, publish_time: ns since the epoch).

        It is written once the window has passed it (see the module docstring); a message
        earlier than the previous one of its topic, or than the window edge, has its log
        time raised (counted in stats).
        """
        topic = self.topics[tid]
        log_time = int(log_time)
        if publish_time is None:
            publish_time = log_time
        if topic.last_in is not None and log_time < topic.last_in:
            log_time = topic.last_in
            self.stats["topic_order"] += 1
        if self._edge is not None and log_time < self._edge:
            lateness = self._edge - log_time
            self.stats["late"] += 1
            self.stats["late_max_ns"] = max(self.stats["late_max_ns"], lateness)
            topic.last_in = self._edge
            self._emit(tid, self._edge, data, publish_time, sequence)
            return
        topic.last_in = log_time
        heapq.heappush(self._heap, (log_time, self._arrival, tid, data, publish_time, sequence))
        self._arrival += 1
        self._release(log_time - self.reorder_window_ns)

    def _release(self, watermark):
        """Write every buffered message with log time <= watermark, in log-time order.

        The watermark is never lowered.
        """
        if self._watermark is not None and watermark < self._watermark:
            watermark = self._watermark
        self._watermark = watermark
        heap = self._heap
        while heap and heap[0][0] <= watermark:
            log_time, _, tid, data, publish_time, sequence = heapq.heappop(heap)
            self._emit(tid, log_time, data, publish_time, sequence)

    def _emit(self, tid, log_time, data, publish_time, sequence):
        f = self._file
        if f is not None and f.messages and self._due(f, log_time):
            self.split()
            f = None
        if f is None:
            f = self._open()
        f.writer.add_message(channel_id=f.channels[tid], log_time=log_time, data=data,
                             publish_time=publish_time, sequence=sequence & 0xFFFFFFFF)
        f.counts[tid] += 1
        f.messages += 1
        if f.first is None:
            f.first = log_time
        f.last = log_time
        self._edge = log_time
        if f.chunk_first is None:
            f.chunk_first = log_time
        self._chunk_due(f, log_time)

    def _chunk_due(self, f, now_ns):
        """Write the open chunk out once it spans chunk_interval_ns (see Chunks)."""
        if self.chunk_interval_ns and f.chunk_first is not None and \
                now_ns - f.chunk_first >= self.chunk_interval_ns:
            f.writer.flush()
            f.chunk_first = None

    def _due(self, f, log_time):
        if self.split_duration_ns and log_time - f.first >= self.split_duration_ns:
            return True
        return bool(self.split_size_bytes and f.stream.tell() >= self.split_size_bytes)

    def tick(self, now_ns):
        """Release what the window has passed by the clock `now_ns` (the clock of the log times).

        Also close the open file once its duration is over, even when no message arrives (call
        periodically).
        """
        self._release(int(now_ns) - self.reorder_window_ns)
        watermark = self._watermark
        f = self._file
        if f is not None:
            self._chunk_due(f, int(now_ns))
        if f is not None and f.messages and self.split_duration_ns and \
                watermark - f.first >= self.split_duration_ns:
            self.split()

    @property
    def buffered(self):
        """Number of messages in the reorder buffer."""
        return len(self._heap)

    def close(self):
        """Write the buffer, close the open file and write the final metadata.yaml (idempotent).

        A bag that got no message at all still gets one valid, empty .mcap file. Returns the final
        rosbag2_bagfile_information dict.
        """
        if not self._closed_bag:
            self._closed_bag = True
            self._release(float("inf"))
            if self._file is None and not self.closed:
                self._open()
            self.split()
        return load_metadata(self.path)
