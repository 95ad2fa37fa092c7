"""rosbag2 (MCAP storage) bags of the DPS suite: writing and reading, no rclpy.

Writing (used by recorder_node, usable directly by tests and tools):
    BagWriter(path, compression="zstd", chunk_size=1 MiB, split_duration_ns=0,
              split_size_bytes=0)  -> .add_topic(), .write(), .tick(), .close()
  creates a rosbag2 bag directory <path>/ holding <name>_0.mcap, <name>_1.mcap, ...
  (<name> = the directory's base name) and metadata.yaml in the rosbag2 Jazzy format
  (version 9). Schemas are ros2msg with rosbag2's concatenated definition text, channels
  are cdr with {'offered_qos_profiles', 'topic_type_hash'} metadata, as rosbag2's MCAP
  plugin writes them; compression is MCAP chunk compression (so metadata.yaml says
  compression_format '' and compression_mode ''). A split closes the current file
  completely and atomically rewrites metadata.yaml describing every closed file, so a
  SIGKILL loses at most the open split.

Reading (rosbags with the dps typestore, or the mcap library):
    read_raw(path, topics=None)          -> {topic: [(log_time_ns, bytes), ...]}
    read_bag(path, topics=None)          -> {topic: [(log_time_ns, rosbags message), ...]}
    read_topic_arrays(path, topic)       -> {column: numpy array} (see its docstring)
    bag_summary(path)                    -> dict (counts, types, times, files)
    message_counts(path, source=...)     -> {topic: count}; source 'rosbags', 'mcap' or
                                            'metadata'
    read_mcap_files(path, topics=None)   -> like read_bag, from the .mcap files alone
                                            (bag without metadata.yaml, e.g. after SIGKILL)
    reindex(path)                        -> rewrite metadata.yaml from the complete .mcap files
Every reading problem raises BagError (a ValueError) with a one-line message naming the
bag, the file or the missing topics.
"""
import os
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from dps_common import stamps

METADATA = "metadata.yaml"
VERSION = 9
ROS_DISTRO = "jazzy"
DELIMITER = "=" * 80 + "\n"
INFINITE_NS = 2**63 - 1
_MAGIC = b"\x89MCAP0\r\n"


class BagError(ValueError):
    """A bag that cannot be read as asked (message: one line)."""


def one_line(text):
    return " ".join(str(text).split())


# --------------------------------------------------------------------------------------------
# QoS in the rosbag2 version 9 form
# --------------------------------------------------------------------------------------------
def qos_dict(history="unknown", depth=0, reliability="reliable", durability="volatile",
             deadline_ns=INFINITE_NS, lifespan_ns=INFINITE_NS, liveliness="automatic",
             liveliness_lease_duration_ns=INFINITE_NS, avoid_ros_namespace_conventions=False):
    """One offered QoS profile as rosbag2 Jazzy (metadata version 9) writes it: policies as
    lower-case rmw strings, durations as {sec, nsec}. The defaults are what DDS discovery
    reports for a publisher (history unknown, depth 0, infinite durations)."""
    def duration(ns):
        ns = int(ns)
        return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}
    return {
        "history": str(history),
        "depth": int(depth),
        "reliability": str(reliability),
        "durability": str(durability),
        "deadline": duration(deadline_ns),
        "lifespan": duration(lifespan_ns),
        "liveliness": str(liveliness),
        "liveliness_lease_duration": duration(liveliness_lease_duration_ns),
        "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions),
    }


def qos_yaml(profiles):
    """The YAML string of a profile list (MCAP channel metadata 'offered_qos_profiles')."""
    if not profiles:
        return ""
    return yaml.safe_dump(list(profiles), sort_keys=False, default_flow_style=False)


# --------------------------------------------------------------------------------------------
# Message definitions (rosbag2 MCAP schema text)
# --------------------------------------------------------------------------------------------
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
               "int32", "uint32", "int64", "uint64", "string"}


def _msg_file(package, name):
    if package == "dps_msgs":
        from dps_tools.typestore import dps_msg_dir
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
    path = _msg_file(package, name)
    if path is None:
        raise FileNotFoundError(type_name)
    return package, path.read_text()


def message_definition(msgtype, store=None):
    """Full definition text of `msgtype` the way rosbag2's MCAP plugin stores it: the type's
    .msg file, then '=' * 80 + '\\nMSG: pkg/Type\\n' + text for every nested type (depth
    first, each once). Falls back to the rosbags typestore's generated text when a .msg
    file is not installed."""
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
        if store is None:
            from dps_tools.typestore import typestore
            store = typestore()
        return store.generate_msgdef(msgtype, ros_version=2)[0]


def type_hash(msgtype, store=None):
    """RIHS01 type description hash of `msgtype` (rosbags typestore)."""
    if store is None:
        from dps_tools.typestore import typestore
        store = typestore()
    try:
        return store.hash_rihs01(msgtype)
    except Exception:  # noqa: BLE001 - unknown type: rosbag2 writes '' as well
        return ""


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------
@dataclass
class _Topic:
    name: str
    msgtype: str
    qos: list
    type_hash: str
    msgdef: str
    count: int = 0          # messages in closed files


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


def _bag_metadata(files, topics, counts, custom_data):
    """rosbag2_bagfile_information dict (key order as rosbag2 Jazzy writes it)."""
    timed = [f for f in files if f["message_count"]]
    if timed:
        start = min(f["starting_time"]["nanoseconds_since_epoch"] for f in timed)
        end = max(f["starting_time"]["nanoseconds_since_epoch"] + f["duration"]["nanoseconds"]
                  for f in timed)
    else:
        start = files[0]["starting_time"]["nanoseconds_since_epoch"] if files else 0
        end = start
    return {"rosbag2_bagfile_information": {
        "version": VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": end - start},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f["message_count"] for f in files),
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.msgtype,
                                "serialization_format": "cdr",
                                "offered_qos_profiles": t.qos,
                                "type_description_hash": t.type_hash},
             "message_count": counts[i]}
            for i, t in enumerate(topics)],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f["path"] for f in files],
        "files": files,
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": ROS_DISTRO,
    }}


def _dump_yaml(data):
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False)


def _write_atomic(path, text):
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(tmp, path)


def check_output_dir(path):
    """Raise BagError unless `path` is absent or an empty directory."""
    path = Path(path)
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        kind = "directory" if path.is_dir() else "file"
        raise BagError(f"{path}: {kind} exists and is not empty; refusing to overwrite")


class BagWriter:
    """Write a rosbag2 bag directory with MCAP storage, splitting by duration and/or size.

    `split_duration_ns`: a file is closed once a message arrives at least this long (log
    time) after the file's first message, or when tick(now) finds it that old (0 = off).
    `split_size_bytes`: a file is closed once its on-disk size (flushed chunks) reaches this
    (0 = off; granularity is one compressed chunk). The next file opens with the next
    message. Not thread-safe: call from one thread.
    """

    def __init__(self, path, *, compression="zstd", chunk_size=1 << 20, split_duration_ns=0,
                 split_size_bytes=0, custom_data=None, library="dps_tools.bagio", store=None):
        from mcap.writer import CompressionType
        if compression not in ("zstd", "none"):
            raise BagError(f"compression {compression!r}: must be zstd or none")
        self.path = Path(path)
        check_output_dir(self.path)
        self.path.mkdir(parents=True, exist_ok=True)
        self.name = self.path.name
        self.metadata_path = self.path / METADATA
        self.compression = compression
        self._ctype = CompressionType.ZSTD if compression == "zstd" else CompressionType.NONE
        self.chunk_size = int(chunk_size)
        self.split_duration_ns = int(split_duration_ns)
        self.split_size_bytes = int(split_size_bytes)
        self.custom_data = dict(custom_data or {})
        self.library = library
        self._store = store
        self.topics = []                 # _Topic, index = topic id
        self._by_name = {}
        self.closed = []                 # file info dicts (metadata 'files' entries)
        self._file = None
        self._index = 0
        self._closed_bag = False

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
        f = _File(path=path, stream=stream, writer=writer, opened_ns=time.time_ns())
        for tid in range(len(self.topics)):
            self._register(f, tid)
        self._file = f
        return f

    def _file_info(self, f):
        start = f.first if f.messages else f.opened_ns
        return {"path": f.path.name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": (f.last - f.first) if f.messages else 0},
                "message_count": f.messages}

    def split(self):
        """Close the open file (if any) and rewrite metadata.yaml; the next write opens a new
        file."""
        f, self._file = self._file, None
        if f is None:
            return
        info = self._file_info(f)
        counts = [t.count + f.counts.get(i, 0) for i, t in enumerate(self.topics)]
        own = [f.counts.get(i, 0) for i in range(len(self.topics))]
        single = _bag_metadata([info], self.topics, own, self.custom_data)
        f.writer.add_metadata("rosbag2", {
            "serialized_metadata": _dump_yaml(single["rosbag2_bagfile_information"])})
        f.writer.finish()
        f.stream.flush()
        os.fsync(f.stream.fileno())
        f.stream.close()
        for i, topic in enumerate(self.topics):
            topic.count = counts[i]
        self.closed.append(info)
        self._write_metadata()

    def _write_metadata(self):
        meta = _bag_metadata(self.closed, self.topics, [t.count for t in self.topics],
                             self.custom_data)
        _write_atomic(self.metadata_path, _dump_yaml(meta))

    def write(self, tid, log_time, data, publish_time=None, sequence=0):
        """Append one serialized message (log_time, publish_time: ns)."""
        f = self._file
        if f is not None and f.messages and self._due(f, log_time):
            self.split()
            f = None
        if f is None:
            f = self._open()
        f.writer.add_message(channel_id=f.channels[tid], log_time=log_time, data=data,
                             publish_time=log_time if publish_time is None else publish_time,
                             sequence=sequence & 0xFFFFFFFF)
        f.counts[tid] += 1
        f.messages += 1
        if f.first is None or log_time < f.first:
            f.first = log_time
        if f.last is None or log_time > f.last:
            f.last = log_time

    def _due(self, f, now):
        if self.split_duration_ns and now - f.first >= self.split_duration_ns:
            return True
        return bool(self.split_size_bytes and f.stream.tell() >= self.split_size_bytes)

    def tick(self, now_ns):
        """Split by duration even when no message arrives (call periodically)."""
        f = self._file
        if f is not None and f.messages and self.split_duration_ns and \
                now_ns - f.first >= self.split_duration_ns:
            self.split()

    # -- state -------------------------------------------------------------------------------
    def counts(self):
        """{topic: messages written so far} (closed and open files)."""
        f = self._file
        return {t.name: t.count + (f.counts.get(i, 0) if f else 0)
                for i, t in enumerate(self.topics)}

    @property
    def message_count(self):
        return sum(self.counts().values())

    def close(self):
        """Close the open file and write the final metadata.yaml (idempotent). A bag that got
        no message at all still gets one valid, empty .mcap file. Returns the metadata."""
        if not self._closed_bag:
            self._closed_bag = True
            if self._file is None and not self.closed:
                self._open()
            self.split()
        return yaml.safe_load(self.metadata_path.read_text())["rosbag2_bagfile_information"]


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------
def _split_key(path):
    match = re.search(r"_(\d+)\.mcap$", path.name)
    return (int(match.group(1)) if match else -1, path.name)


def _mcap_files(directory):
    return sorted(directory.glob("*.mcap"), key=_split_key)


def _check_mcap_file(path, deep=False):
    """Raise BagError naming `path` unless it is a complete MCAP file (header, footer, summary;
    with deep=True every chunk is decompressed and checked as well)."""
    from mcap.reader import make_reader
    try:
        size = path.stat().st_size
        with open(path, "rb") as handle:
            head = handle.read(8)
            if size >= 16:
                handle.seek(-8, os.SEEK_END)
            tail = handle.read(8)
            if head != _MAGIC:
                raise BagError(f"{path}: not an MCAP file (bad magic)")
            if size < 16 or tail != _MAGIC:
                raise BagError(f"{path}: truncated or corrupt MCAP file "
                               f"(no end magic; file cut mid-write?)")
            handle.seek(0)
            reader = make_reader(handle, validate_crcs=True)
            summary = reader.get_summary()
            if deep:
                for _ in reader.iter_messages(log_time_order=False):
                    pass
            return summary
    except BagError:
        raise
    except OSError as exc:
        raise BagError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except Exception as exc:  # noqa: BLE001 - any decoding failure means a corrupt file
        raise BagError(f"{path}: truncated or corrupt MCAP file "
                       f"({one_line(type(exc).__name__ + ': ' + str(exc))})") from None


def _load_metadata(directory):
    path = directory / METADATA
    try:
        data = yaml.safe_load(path.read_text())
        info = data["rosbag2_bagfile_information"]
        info["relative_file_paths"]  # noqa: B018 - required key
        return info
    except OSError as exc:
        raise BagError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except (yaml.YAMLError, KeyError, TypeError) as exc:
        raise BagError(f"{path}: not a valid rosbag2 metadata file "
                       f"({one_line(type(exc).__name__ + ': ' + str(exc))})") from None


def _locate(path):
    """Classify a bag path: ('dir', dir, metadata) / ('mcaponly', dir, None) / ('file', file,
    None)."""
    if path is None or str(path) == "":
        raise BagError("no bag path given")
    path = Path(path)
    if not path.exists():
        raise BagError(f"bag not found: {path}")
    if path.is_file():
        if path.suffix != ".mcap":
            raise BagError(f"not a bag: {path} (expected a rosbag2 directory or an .mcap file)")
        return "file", path, None
    if (path / METADATA).is_file():
        return "dir", path, _load_metadata(path)
    if _mcap_files(path):
        return "mcaponly", path, None
    raise BagError(f"not a bag: {path} has neither {METADATA} nor .mcap files")


def _listed_files(directory, meta):
    files = []
    for rel in meta["relative_file_paths"]:
        candidate = directory / Path(rel).name
        if not candidate.is_file():
            raise BagError(f"{candidate}: listed in {directory / METADATA} but missing")
        files.append(candidate)
    if meta.get("storage_identifier") != "mcap":
        raise BagError(f"{directory}: storage {meta.get('storage_identifier')!r} "
                       f"is not supported (mcap only)")
    return files


def _storage_files(path):
    """(kind, [mcap files to read]) of a bag; every file checked for completeness."""
    kind, where, meta = _locate(path)
    if kind == "dir":
        files = _listed_files(where, meta)
    elif kind == "file":
        files = [where]
    else:
        raise BagError(f"{where}: no {METADATA} (recorder killed before its first split?); "
                       f"read the closed .mcap files with read_mcap_files() or reindex()")
    for f in files:
        _check_mcap_file(f)
    return kind, files


def resolve_topic(available, name):
    """The bag topic meant by `name`: exact, with a leading '/', or the unique topic ending
    in '/name' (namespaced runs). None when there is none."""
    available = list(available)
    if name in available:
        return name
    absolute = "/" + name.lstrip("/")
    if absolute in available:
        return absolute
    matches = [t for t in available if t.endswith(absolute)]
    return matches[0] if len(matches) == 1 else None


def _resolve_all(path, available, wanted):
    if wanted is None:
        return {t: t for t in available}
    if isinstance(wanted, str):
        wanted = [wanted]
    out, missing = {}, []
    for name in wanted:
        topic = resolve_topic(available, name)
        if topic is None:
            missing.append(name)
        else:
            out[topic] = name
    if missing:
        raise BagError(f"bag {path} lacks topic(s) {', '.join(missing)} "
                       f"(has: {', '.join(sorted(available)) or 'none'})")
    return out


class _RosbagsSource:
    """Raw messages of a bag through rosbags.rosbag2.Reader, errors mapped to BagError."""

    def __init__(self, path):
        from rosbags.rosbag2 import Reader
        self.path = Path(path)
        self.kind, self.files = _storage_files(self.path)
        try:
            self.reader = Reader(self.path)
            self.reader.open()
        except Exception as exc:  # noqa: BLE001
            self._blame(exc)

    def _blame(self, exc):
        for f in self.files:
            _check_mcap_file(f, deep=True)
        raise BagError(f"{self.path}: cannot read bag "
                       f"({one_line(type(exc).__name__ + ': ' + str(exc))})") from None

    @property
    def topics(self):
        """{topic: msgtype}"""
        return {c.topic: c.msgtype for c in self.reader.connections}

    def messages(self, topics=None, start=None):
        conns = [c for c in self.reader.connections if topics is None or c.topic in topics]
        if not conns:
            return
        try:
            for conn, stamp, data in self.reader.messages(connections=conns, start=start):
                yield conn.topic, conn.msgtype, stamp, data
        except BagError:
            raise
        except Exception as exc:  # noqa: BLE001
            self._blame(exc)

    def close(self):
        try:
            self.reader.close()
        except Exception:  # noqa: BLE001
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def open_bag(path):
    """A context manager over the bag's raw messages: .topics {topic: type},
    .messages(topics=None, start=None) yields (topic, type, log_time_ns, bytes) in log time
    order within each file (files in split order)."""
    return _RosbagsSource(path)


def read_raw(path, topics=None):
    """{topic: [(log_time_ns, serialized bytes), ...]} for `topics` (default: all)."""
    with _RosbagsSource(path) as src:
        selected = _resolve_all(path, src.topics, topics)
        out = {t: [] for t in selected}
        for topic, _, stamp, data in src.messages(set(selected)):
            out[topic].append((stamp, bytes(data)))
    return out


def _typestore():
    from dps_tools.typestore import typestore
    return typestore()


def _deserializer(store, path):
    def deserialize(data, msgtype, where):
        try:
            return store.deserialize_cdr(data, msgtype)
        except KeyError:
            raise BagError(f"{path}: type {msgtype} of {where} is unknown to the dps typestore"
                           ) from None
        except Exception as exc:  # noqa: BLE001
            raise BagError(f"{path}: cannot deserialize a {msgtype} message on {where} "
                           f"({one_line(exc)})") from None
    return deserialize


def read_bag(path, topics=None):
    """{topic: [(log_time_ns, rosbags message), ...]} for `topics` (default: all). Names may
    omit the leading '/'; the returned keys are the bag's topic names."""
    store = _typestore()
    deserialize = _deserializer(store, path)
    with _RosbagsSource(path) as src:
        selected = _resolve_all(path, src.topics, topics)
        out = {t: [] for t in selected}
        for topic, msgtype, stamp, data in src.messages(set(selected)):
            out[topic].append((stamp, deserialize(data, msgtype, topic)))
    return out


# --- columnar form ---------------------------------------------------------------------------
def _is_msg(value):
    return hasattr(value, "__msgtype__")


def _flatten(prefix, msg, row):
    for name in msg.__dataclass_fields__:
        if name.startswith("__"):
            continue
        value = getattr(msg, name)
        key = prefix + name
        if _is_msg(value):
            if value.__msgtype__ == "builtin_interfaces/msg/Time":
                row[key + "_ns"] = value.sec * 1_000_000_000 + value.nanosec
                row[key] = stamps.seconds(value.sec, value.nanosec)
            elif value.__msgtype__ == "std_msgs/msg/Header" and not prefix:
                row["stamp_ns"] = value.stamp.sec * 1_000_000_000 + value.stamp.nanosec
                row["t"] = stamps.seconds(value.stamp.sec, value.stamp.nanosec)
                row["frame_id"] = value.frame_id
            else:
                _flatten(key + ".", value, row)
        else:
            row[key] = value


def _stack(values):
    first = values[0]
    if isinstance(first, np.ndarray):
        return np.stack(values)
    if isinstance(first, (bool, np.bool_)):
        return np.array(values, dtype=bool)
    if isinstance(first, (int, np.integer)):
        return np.array(values, dtype=np.int64 if min(values) < 0 or max(values) < 2**63
                        else np.uint64)
    if isinstance(first, (float, np.floating)):
        return np.array(values, dtype=np.float64)
    if isinstance(first, str):
        return np.array(values, dtype=str)
    out = np.empty(len(values), dtype=object)
    out[:] = values
    return out


def arrays_from_messages(stamped):
    """Columns of a list of (log_time_ns, rosbags message) of one type (see
    read_topic_arrays)."""
    rows = []
    for _, msg in stamped:
        row = {}
        _flatten("", msg, row)
        rows.append(row)
    out = {"log_time": np.array([s for s, _ in stamped], dtype=np.int64)}
    if rows:
        for key in rows[0]:
            out[key] = _stack([r[key] for r in rows])
    if "t" not in out and "clock" in out:
        out["t"] = out["clock"]
    return out


def read_topic_arrays(path, topic):
    """Columns of one topic as numpy arrays, rows in recorded order:
    'log_time' (int64 ns, receive time), for a type with a std_msgs/Header: 't' (float s from
    header.stamp), 'stamp_ns' (int64), 'frame_id' (str); then every field, nested fields
    as 'a.b.c'. Fixed arrays become (N, k) arrays: VesselState -> step (N,), eta, nu, tau
    (N, 3); ControlForce -> step, tau, tau_cmd (N, 3), saturated (N, 3) bool; Reference ->
    step, eta_d, eta_d_dot, eta_target, waypoint_index, finished; ControllerStatus -> step,
    controller (str), s, delta_rc, theta_min, theta_max, theta_norm, projection_active;
    EnvironmentForce -> step, wave, wind, current_velocity; Odometry -> pose.pose.position.x,
    ..., pose.covariance (N, 36); rosgraph_msgs/Clock -> clock (s), clock_ns, and 't' = clock.
    Raises BagError when the bag lacks the topic or it holds no message."""
    data = read_bag(path, [topic])
    (name, stamped), = data.items()
    if not stamped:
        raise BagError(f"bag {path}: topic {name} has no messages")
    return arrays_from_messages(stamped)


# --- mcap-library reading ----------------------------------------------------------------------
def _iter_mcap(files, topics=None, log_time_order=True):
    from mcap.reader import make_reader
    for f in files:
        try:
            with open(f, "rb") as handle:
                reader = make_reader(handle)
                for schema, channel, message in reader.iter_messages(
                        topics=topics, log_time_order=log_time_order):
                    yield f, schema, channel, message
        except BagError:
            raise
        except Exception as exc:  # noqa: BLE001
            raise BagError(f"{f}: truncated or corrupt MCAP file "
                           f"({one_line(type(exc).__name__ + ': ' + str(exc))})") from None


def _complete_mcap_files(directory):
    """(complete files, [(incomplete file, reason)]) of a directory, in split order."""
    good, bad = [], []
    for f in _mcap_files(directory):
        try:
            _check_mcap_file(f)
            good.append(f)
        except BagError as exc:
            bad.append((f, str(exc)))
    return good, bad


def read_mcap_files(path, topics=None, deserialize=True, skip_incomplete=True):
    """Read a bag from its .mcap files alone with the mcap library, ignoring metadata.yaml
    (for a bag whose recorder was killed). Incomplete files (the split open at SIGKILL) are
    skipped, or raise BagError with skip_incomplete=False. Returns
    ({topic: [(log_time_ns, message or bytes)]}, [skipped file names])."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"bag not found: {path}")
    if path.is_file():
        _check_mcap_file(path)
        files, bad = [path], []
    else:
        files, bad = _complete_mcap_files(path)
        if not files and not bad:
            raise BagError(f"not a bag: {path} has no .mcap files")
        if bad and not skip_incomplete:
            raise BagError(bad[0][1])
    store = _typestore() if deserialize else None
    des = _deserializer(store, path) if deserialize else None
    raw = {}
    for _, schema, channel, message in _iter_mcap(files):
        raw.setdefault(channel.topic, []).append(
            (message.log_time, schema.name if schema else "", message.data))
    selected = _resolve_all(path, raw, topics)
    out = {}
    for topic in selected:
        items = raw[topic]
        out[topic] = [(t, des(d, typ, topic) if deserialize else bytes(d)) for t, typ, d in items]
    return out, [f.name for f, _ in bad]


def message_counts(path, source="rosbags"):
    """{topic: number of messages} counted by iterating every message with rosbags
    (source='rosbags') or with the mcap library over the bag's files (source='mcap'), or as
    metadata.yaml states it (source='metadata')."""
    if source == "rosbags":
        counts = {}
        with _RosbagsSource(path) as src:
            for topic in src.topics:
                counts[topic] = 0
            for topic, _, _, _ in src.messages():
                counts[topic] += 1
        return counts
    if source == "mcap":
        _, files = _storage_files(path)
        counts = {}
        for _, _, channel, _ in _iter_mcap(files, log_time_order=False):
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
        return counts
    if source == "metadata":
        kind, where, meta = _locate(path)
        if meta is None:
            raise BagError(f"{path}: no {METADATA}")
        return {t["topic_metadata"]["name"]: t["message_count"]
                for t in meta["topics_with_message_count"]}
    raise ValueError(f"source {source!r}: must be rosbags, mcap or metadata")


def bag_summary(path):
    """Summary of a bag from metadata.yaml (or, without one, from the complete .mcap files):
    {'path', 'message_count', 'start_ns', 'end_ns', 'duration_s', 'files': [name],
     'topics': {topic: {'type', 'count'}}, 'source': 'metadata' | 'mcap',
     'incomplete_files': [name]}."""
    kind, where, meta = _locate(path)
    if meta is not None:
        files = _listed_files(where, meta)
        for f in files:
            _check_mcap_file(f)
        listed = {f.name for f in files}
        incomplete = [f.name for f in _mcap_files(where) if f.name not in listed]
        start = meta["starting_time"]["nanoseconds_since_epoch"]
        duration = meta["duration"]["nanoseconds"]
        topics = {t["topic_metadata"]["name"]: {"type": t["topic_metadata"]["type"],
                                                "count": t["message_count"]}
                  for t in meta["topics_with_message_count"]}
        return {"path": str(where), "message_count": meta["message_count"], "start_ns": start,
                "end_ns": start + duration, "duration_s": duration * 1e-9,
                "files": [f.name for f in files], "topics": topics, "source": "metadata",
                "incomplete_files": incomplete}
    if kind == "file":
        files, bad = [where], []
        _check_mcap_file(where)
    else:
        files, bad = _complete_mcap_files(where)
    topics, start, end, total = {}, None, None, 0
    for f in files:
        summary = _check_mcap_file(f)
        if summary is None or summary.statistics is None:
            continue
        stats = summary.statistics
        for cid, count in stats.channel_message_counts.items():
            channel = summary.channels[cid]
            schema = summary.schemas.get(channel.schema_id)
            entry = topics.setdefault(channel.topic, {"type": schema.name if schema else "",
                                                      "count": 0})
            entry["count"] += count
        if stats.message_count:
            total += stats.message_count
            start = stats.message_start_time if start is None else min(start,
                                                                       stats.message_start_time)
            end = stats.message_end_time if end is None else max(end, stats.message_end_time)
    start = start or 0
    end = end or start
    return {"path": str(where), "message_count": total, "start_ns": start, "end_ns": end,
            "duration_s": (end - start) * 1e-9, "files": [f.name for f in files],
            "topics": topics, "source": "mcap", "incomplete_files": [f.name for f, _ in bad]}


def reindex(path):
    """Rewrite <bag>/metadata.yaml from the complete .mcap files of the directory (after a
    SIGKILL), like `ros2 bag reindex`. Incomplete files are left out (and left on disk).
    Returns the new rosbag2_bagfile_information dict."""
    path = Path(path)
    if not path.is_dir():
        raise BagError(f"bag not found: {path}" if not path.exists()
                       else f"not a bag directory: {path}")
    files, _ = _complete_mcap_files(path)
    if not files:
        raise BagError(f"not a bag: {path} has no complete .mcap files")
    topics, counts, infos = [], [], []
    index = {}
    for f in files:
        summary = _check_mcap_file(f)
        stats = summary.statistics if summary else None
        for cid, channel in sorted(summary.channels.items()):
            if channel.topic not in index:
                schema = summary.schemas.get(channel.schema_id)
                qos = yaml.safe_load(channel.metadata.get("offered_qos_profiles", "")) or []
                index[channel.topic] = len(topics)
                topics.append(_Topic(name=channel.topic, msgtype=schema.name if schema else "",
                                     qos=qos, type_hash=channel.metadata.get(
                                         "topic_type_hash", ""), msgdef=""))
                counts.append(0)
            if stats:
                counts[index[channel.topic]] += stats.channel_message_counts.get(cid, 0)
        n = stats.message_count if stats else 0
        infos.append({"path": f.name,
                      "starting_time": {"nanoseconds_since_epoch":
                                        stats.message_start_time if n else 0},
                      "duration": {"nanoseconds": (stats.message_end_time -
                                                   stats.message_start_time) if n else 0},
                      "message_count": n})
    meta = _bag_metadata(infos, topics, counts, {"reindexed_by": "dps_tools.bagio"})
    _write_atomic(path / METADATA, _dump_yaml(meta))
    return meta["rosbag2_bagfile_information"]
