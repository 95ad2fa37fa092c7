"""Reading rosbag2 bags with MCAP storage (rosbags with the dps typestore), no rclpy.

    open_bag(path)                  -> context manager: .topics, .messages(), .reader
    read_raw(path, topics=None)     -> {topic: [(log_time_ns, bytes), ...]}
    read_bag(path, topics=None)     -> {topic: [(log_time_ns, rosbags message), ...]}
    read_topic_arrays(path, topic)  -> {column: numpy array} (see its docstring)
    arrays_from_messages(stamped)   -> the same columns from read_bag's list of one topic
    bag_summary(path)               -> dict (counts, types, times, files) from metadata.yaml
    message_counts(path)            -> {topic: count} as metadata.yaml states it
    verify(path)                    -> every message read back with the mcap library in file
                                       order: counts against metadata.yaml and the MCAP
                                       statistics, log-time order, split overlap
A path is a bag directory with metadata.yaml or a single .mcap file. Every problem raises
BagError (a ValueError) with a one-line message naming the bag, the file or the missing
topics; a directory without metadata.yaml is refused with a hint to run `reindex`.
"""
from pathlib import Path

import numpy as np
from dps_common import stamps

from dps_bag.metadata import (
    BagError,
    check_mcap_file,
    listed_files,
    locate,
    mcap_files,
    one_line,
    storage_files,
)
from dps_bag.typestore import typestore


def resolve_topic(available, name):
    """Return the bag topic meant by `name`, or None when there is none.

    Exact, with a leading '/', or the unique topic ending in '/name' (namespaced runs).
    """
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
        self.files = storage_files(self.path)
        try:
            self.reader = Reader(self.path)
            self.reader.open()
        except Exception as exc:  # noqa: BLE001
            self._blame(exc)

    def _blame(self, exc):
        for f in self.files:
            check_mcap_file(f, deep=True)
        raise BagError(f"{self.path}: cannot read bag "
                       f"({one_line(type(exc).__name__ + ': ' + str(exc))})") from None

    @property
    def topics(self):
        """The bag's topics and their message types: {topic: msgtype}."""
        return {c.topic: c.msgtype for c in self.reader.connections}

    def messages(self, topics=None, start=None):
        """(topic, msgtype, log_time_ns, bytes) of the selected topics in log-time order."""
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
        """Close the underlying reader (errors ignored)."""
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
    """Open a bag: a context manager over its raw messages.

    .topics {topic: type}; .messages(topics=None, start=None) yields (topic, type,
    log_time_ns, bytes) in log-time order; .reader is the rosbags Reader (connections with
    their offered QoS, start_time, end_time, message_count).
    """
    return _RosbagsSource(path)


def read_raw(path, topics=None):
    """{topic: [(log_time_ns, serialized bytes), ...]} for `topics` (default: all)."""
    with _RosbagsSource(path) as src:
        selected = _resolve_all(path, src.topics, topics)
        out = {t: [] for t in selected}
        for topic, _, stamp, data in src.messages(set(selected)):
            out[topic].append((stamp, bytes(data)))
    return out


def _deserializer(path):
    store = typestore()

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
    """{topic: [(log_time_ns, rosbags message), ...]} for `topics` (default: all).

    Names may omit the leading '/'; the returned keys are the bag's topic names.
    """
    deserialize = _deserializer(path)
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
    """Columns of a list of (log_time_ns, rosbags message) of one type (see read_topic_arrays)."""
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
    """Columns of one topic as numpy arrays, rows in recorded order.

    'log_time' (int64 ns, receive time), for a type with a std_msgs/Header: 't' (float s from
    header.stamp), 'stamp_ns' (int64), 'frame_id' (str); then every field, nested fields
    as 'a.b.c'. Fixed arrays become (N, k) arrays: VesselState -> step (N,), eta, nu, tau
    (N, 3); ControlForce -> step, tau, tau_cmd (N, 3), saturated (N, 3) bool; Reference ->
    step, eta_d, eta_d_dot, eta_target, waypoint_index, finished; ControllerStatus -> step,
    controller (str), s, delta_rc, theta_min, theta_max, theta_norm, projection_active;
    EnvironmentForce -> step, wave, wind, current_velocity; Odometry -> pose.pose.position.x,
    ..., pose.covariance (N, 36); rosgraph_msgs/Clock -> clock (s), clock_ns, and 't' = clock.
    Raises BagError when the bag lacks the topic or it holds no message.
    """
    data = read_bag(path, [topic])
    (name, stamped), = data.items()
    if not stamped:
        raise BagError(f"bag {path}: topic {name} has no messages")
    return arrays_from_messages(stamped)


# --- summary and verification ------------------------------------------------------------------
def bag_summary(path):
    """Summary of a bag from its metadata.yaml (a single .mcap file: from its statistics).

    {'path', 'message_count', 'start_ns', 'end_ns', 'duration_s', 'files': [name],
     'topics': {topic: {'type', 'count'}}, 'incomplete_files': [name]}; incomplete files
    are .mcap files of the directory that metadata.yaml does not list (the split open when
    the recorder was killed).
    """
    kind, where, meta = locate(path)
    if kind == "dir":
        files = listed_files(where, meta)
        for f in files:
            check_mcap_file(f)
        listed = {f.name for f in files}
        start = meta["starting_time"]["nanoseconds_since_epoch"]
        duration = meta["duration"]["nanoseconds"]
        topics = {t["topic_metadata"]["name"]: {"type": t["topic_metadata"]["type"],
                                                "count": t["message_count"]}
                  for t in meta["topics_with_message_count"]}
        return {"path": str(where), "message_count": meta["message_count"], "start_ns": start,
                "end_ns": start + duration, "duration_s": duration * 1e-9,
                "files": [f.name for f in files], "topics": topics,
                "incomplete_files": [f.name for f in mcap_files(where) if f.name not in listed]}
    summary = check_mcap_file(where)
    stats = summary.statistics
    topics = {}
    for cid, count in (stats.channel_message_counts.items() if stats else ()):
        channel = summary.channels[cid]
        schema = summary.schemas.get(channel.schema_id)
        entry = topics.setdefault(channel.topic, {"type": schema.name if schema else "",
                                                  "count": 0})
        entry["count"] += count
    total = stats.message_count if stats else 0
    start = stats.message_start_time if total else 0
    end = stats.message_end_time if total else start
    return {"path": str(where), "message_count": total, "start_ns": start, "end_ns": end,
            "duration_s": (end - start) * 1e-9, "files": [where.name], "topics": topics,
            "incomplete_files": []}


def message_counts(path):
    """Return {topic: number of messages} as the bag's metadata states it.

    The metadata is the bag's metadata.yaml, or a single file's MCAP statistics.
    """
    return {t: v["count"] for t, v in bag_summary(path)["topics"].items()}


def _read_file_in_order(path):
    """Per-file facts from reading every message of an MCAP file in file order."""
    from mcap.reader import NonSeekingReader
    counts, previous, backsteps, worst, first, last, n = {}, None, 0, 0, None, None, 0
    try:
        with open(path, "rb") as handle:
            for _, channel, message in NonSeekingReader(handle, validate_crcs=True) \
                    .iter_messages(log_time_order=False):
                t = message.log_time
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                if previous is not None and t < previous:
                    backsteps += 1
                    worst = max(worst, previous - t)
                previous = t
                first = t if first is None else min(first, t)
                last = t if last is None else max(last, t)
                n += 1
    except Exception as exc:  # noqa: BLE001
        raise BagError(f"{path}: truncated or corrupt MCAP file "
                       f"({one_line(type(exc).__name__ + ': ' + str(exc))})") from None
    return {"name": Path(path).name, "messages": n, "counts": counts, "first_ns": first,
            "last_ns": last, "out_of_order": backsteps, "max_backstep_ns": worst}


def verify(path):
    """Read every message of every file of the bag with the mcap library, in file order.

    Returns {'counts': {topic: n}, 'files': [per file: name, messages, counts, first_ns,
    last_ns, out_of_order (messages with a log time earlier than the message before them),
    max_backstep_ns], 'problems': [one line each]}. Problems: a file's counts differ from
    its MCAP statistics, the bag's from metadata.yaml, a file is not in log-time order, or a
    split starts before the previous one ends. BagError if the bag cannot be read at all.
    """
    files = storage_files(path)
    kind, where, meta = locate(path)
    problems, total, facts = [], {}, []
    for f in files:
        fact = _read_file_in_order(f)
        facts.append(fact)
        summary = check_mcap_file(f)
        stats = summary.statistics
        stated = {}
        if stats is not None:
            for cid, count in stats.channel_message_counts.items():
                topic = summary.channels[cid].topic
                stated[topic] = stated.get(topic, 0) + count
        if {t: c for t, c in stated.items() if c} != fact["counts"]:
            problems.append(f"{f.name}: messages read {fact['counts']} differ from its MCAP "
                            f"statistics {stated}")
        if fact["out_of_order"]:
            problems.append(f"{f.name}: not in log-time order: {fact['out_of_order']} of "
                            f"{fact['messages']} messages earlier than the one before "
                            f"(up to {fact['max_backstep_ns'] * 1e-6:.3f} ms)")
        for topic, count in fact["counts"].items():
            total[topic] = total.get(topic, 0) + count
    timed = [x for x in facts if x["messages"]]
    for a, b in zip(timed, timed[1:]):
        if b["first_ns"] < a["last_ns"]:
            problems.append(f"{b['name']} starts {(a['last_ns'] - b['first_ns']) * 1e-6:.3f} "
                            f"ms before {a['name']} ends (splits overlap)")
    if kind == "dir":
        stated = {t["topic_metadata"]["name"]: t["message_count"]
                  for t in meta["topics_with_message_count"]}
        if {t: c for t, c in stated.items() if c} != total:
            problems.append(f"messages read {total} differ from {where / 'metadata.yaml'} "
                            f"{stated}")
        listed = [f["message_count"] for f in meta.get("files", [])]
        if listed and listed != [x["messages"] for x in facts]:
            problems.append(f"per-file counts read {[x['messages'] for x in facts]} differ "
                            f"from metadata.yaml {listed}")
    return {"counts": total, "files": facts, "problems": problems}
