"""recorder_node and dps_bag: complete, ordered, lossless rosbag2/MCAP bags.

Complete rosbag2/MCAP bags on SIGINT and SIGTERM, splits that survive SIGKILL (and reindex),
zero loss at ten times the nominal rates, files in log-time order with splits that do not
overlap, default-QoS publishers and transient-local history recorded, refusal of bad
parameters, and one-line BagErrors for bags that cannot be read. No test waits a fixed time:
children wait for matched subscriptions and for every message to be acknowledged, the tests
for lines and files.
"""
import json
import os
import re
import shutil
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosutil import executable, fresh_domain, python_cmd, require_ros, run_once, start

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"   # loopback only, this process too

# Child process: publish known counts on suite topics. Message i of a topic carries step i /
# stamp i * 0.1 s (Clock: clock; Odometry: pose x; Wrench: force x), so order and completeness
# can be checked. QoS: the topic's SUITE_TOPICS QoS, or with "default_qos" rclpy's default
# (reliable, volatile, depth 10; then each 10 messages are acknowledged before the next 10, so
# the shallow history never replaces an unacknowledged one). Waits for a subscriber on every
# publisher ("wait") first, or with "history_first" publishes first and waits afterwards
# (transient-local history for a late subscriber); at the end waits until every message is
# acknowledged. A subscriber whose side of the match completes later than ours gets the
# samples by reliable repair, which the acknowledgement wait covers: no fixed sleep needed.
PUBLISHER = r"""
import json, sys, time
import rclpy
from rclpy.duration import Duration
from dps_common.topics import SUITE_TOPICS, message_class, stamp_from_seconds
spec = json.loads(sys.argv[1])
rclpy.init()
node = rclpy.create_node("test_publisher")
pubs = {}
for topic in spec["counts"]:
    typ, qos = SUITE_TOPICS[topic]
    pubs[topic] = node.create_publisher(message_class(typ), topic,
                                        10 if spec.get("default_qos") else qos())
waited = [pubs[t] for t in spec.get("wait", list(pubs))]

def wait_for_subscribers():
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not all(p.get_subscription_count() for p in waited):
        time.sleep(0.02)
    if not all(p.get_subscription_count() for p in waited):
        sys.exit("test publisher: no subscriber")

def wait_acked(publishers):
    deadline = time.monotonic() + 60
    pending = list(publishers)
    while pending and time.monotonic() < deadline:
        pending = [p for p in pending if not p.wait_for_all_acked(Duration(seconds=0.5))]
    if pending:
        sys.exit("test publisher: not acknowledged: " + ", ".join(p.topic_name for p in pending))

if not spec.get("history_first"):
    wait_for_subscribers()

def make(topic, i):
    typ = SUITE_TOPICS[topic][0]
    m = message_class(typ)()
    if typ == "rosgraph_msgs/msg/Clock":
        stamp_from_seconds(m.clock, i * 0.1)
        return m
    if typ == "std_msgs/msg/String":
        m.data = "msg %d" % i
        return m
    stamp_from_seconds(m.header.stamp, i * 0.1)
    m.header.frame_id = "odom_ned"
    if hasattr(m, "step"):
        m.step = i
    if hasattr(m, "tau"):
        m.tau = [float(i), -1.0, 2.0]
    if typ == "nav_msgs/msg/Odometry":
        m.pose.pose.position.x = float(i)
    if typ == "geometry_msgs/msg/WrenchStamped":
        m.wrench.force.x = float(i)
    return m

counts = spec["counts"]
rate = spec.get("rate", 0)
print("publishing", flush=True)
t0 = time.monotonic()
sent = {t: 0 for t in pubs}
for i in range(max(counts.values())):
    if rate:
        while (d := t0 + i / rate - time.monotonic()) > 0:
            time.sleep(d)
    for topic, p in pubs.items():
        if i < counts[topic]:
            p.publish(make(topic, i))
            sent[topic] += 1
            if spec.get("default_qos") and sent[topic] % 10 == 0:
                wait_acked([p])   # depth 10: let the reader acknowledge before the 11th
elapsed = time.monotonic() - t0
if spec.get("history_first"):
    print("history published", flush=True)
    wait_for_subscribers()
wait_acked(pubs.values())
print("published " + json.dumps({"counts": sent, "elapsed": elapsed}), flush=True)
node.destroy_node()
rclpy.shutdown()
"""

# What the suite topics look like in the bag (node in the root namespace).
BAG_NAME = {"state": "/state", "tau": "/tau", "reference": "/reference",
            "controller/status": "/controller/status", "environment/force": "/environment/force",
            "odom": "/odom", "tau_wrench": "/tau_wrench", "/clock": "/clock"}
NOMINAL = list(BAG_NAME)   # the eight topics of the nominal 10 Hz loop


@pytest.fixture(scope="module")
def ros():
    require_ros()


_CHILDREN = []


@pytest.fixture(autouse=True)
def _reap_children():
    """No child outlives its test, even when the test fails half-way."""
    yield
    while _CHILDREN:
        child = _CHILDREN.pop()
        if child.proc.poll() is None:
            child.proc.kill()
            child.proc.wait(timeout=10)


class Child:
    """A child process whose stdout/stderr lines are collected while it runs."""

    def __init__(self, cmd, domain):
        self.proc = start(cmd, domain)
        _CHILDREN.append(self)
        self.out, self.err = [], []
        self._threads = [threading.Thread(target=self._pump, args=(s, b), daemon=True)
                         for s, b in ((self.proc.stdout, self.out), (self.proc.stderr, self.err))]
        for t in self._threads:
            t.start()

    @staticmethod
    def _pump(stream, buf):
        for line in stream:
            buf.append(line.rstrip("\n"))

    def wait_for(self, text, timeout=30):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(text in line for line in self.out + self.err):
                return True
            if self.proc.poll() is not None:
                for t in self._threads:     # the process ended: read the rest of its output
                    t.join(timeout=10)
                return any(text in line for line in self.out + self.err)
            time.sleep(0.02)
        return False

    def stop(self, sig=None, timeout=30):
        if sig is not None and self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            self.proc.wait(timeout=timeout)
        except Exception:  # noqa: BLE001
            self.proc.kill()
            self.proc.wait()
        for t in self._threads:
            t.join(timeout=5)
        return self.proc.returncode, "\n".join(self.out), "\n".join(self.err)


def recorder(domain, bag, *params):
    cmd = [executable("dps_tools", "recorder_node"), "--ros-args", "-p", f"output:={bag}"]
    for p in params:
        cmd += ["-p", p]
    rec = Child(cmd, domain)
    if not rec.wait_for("recorder ready:", 30):
        rc, out, err = rec.stop(signal.SIGKILL)
        pytest.fail(f"recorder did not get ready (rc {rc}): {err[-800:]}")
    return rec


def publish(domain, counts, rate=0, timeout=180, wait=None, **options):
    spec = json.dumps({"counts": counts, "rate": rate, "wait": wait or list(counts), **options})
    rc, out, err = run_once(python_cmd("-c", PUBLISHER, spec), domain, timeout=timeout)
    assert rc == 0, f"publisher failed: {err[-800:]}"
    line = next(row for row in out.splitlines() if row.startswith("published "))
    return json.loads(line[len("published "):])


def expected(counts):
    return {BAG_NAME.get(t, "/" + t.lstrip("/")): n for t, n in counts.items()}


def mcap_summary(path):
    from mcap.reader import make_reader
    with open(path, "rb") as handle:
        return make_reader(handle).get_summary()


def file_order_log_times(path):
    """Return [(topic, log_time)] of an MCAP file in file order.

    Read with the mcap library's non-seeking reader, as a streaming reader or player sees it;
    not sorted by log time.
    """
    from mcap.reader import NonSeekingReader
    with open(path, "rb") as handle:
        return [(channel.topic, message.log_time) for _, channel, message in
                NonSeekingReader(handle).iter_messages(log_time_order=False)]


def check_order(bag):
    """Check each file of the bag is in log-time order read in file order, and no overlap.

    File i ends no later than file i+1 starts (independent of dps_bag.verify, which
    says the same).
    """
    meta = yaml.safe_load((Path(bag) / "metadata.yaml").read_text())[
        "rosbag2_bagfile_information"]
    spans = []
    for name in meta["relative_file_paths"]:
        times = [t for _, t in file_order_log_times(Path(bag) / name)]
        back = sum(1 for a, b in zip(times, times[1:]) if b < a)
        assert back == 0, f"{name}: {back} of {len(times)} messages out of log-time order"
        if times:
            spans.append((name, times[0], times[-1]))
    for (a, _, a_last), (b, b_first, _) in zip(spans, spans[1:]):
        assert a_last <= b_first, f"{b} starts before {a} ends"
    return spans


def closed_summary(err):
    """Return the recorder's one close line and its late / topic_order counts."""
    lines = [line for line in err.splitlines() if "recorder closed" in line]
    assert len(lines) == 1, err[-800:]
    late = re.search(r"late=(\d+) \(beyond the [0-9.]+ s reorder window", lines[0])
    order = re.search(r"topic_order=(\d+)", lines[0])
    assert late and order, lines[0]
    return lines[0], int(late.group(1)), int(order.group(1))


def check_complete_bag(bag, want, compression="zstd"):
    """Every property of a finished bag; returns the metadata."""
    from dps_bag import message_counts, verify
    from dps_bag.typestore import dps_msg_dir, typestore
    bag = Path(bag)
    report = verify(bag)
    assert report["problems"] == [], report["problems"]
    assert report["counts"] == want
    assert message_counts(bag) == want
    check_order(bag)

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert set(meta) == {"version", "storage_identifier", "duration", "starting_time",
                         "message_count", "topics_with_message_count", "compression_format",
                         "compression_mode", "relative_file_paths", "files", "custom_data",
                         "ros_distro"}
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["ros_distro"] == "jazzy"
    assert meta["compression_format"] == "" and meta["compression_mode"] == ""
    assert meta["message_count"] == sum(want.values())
    names = sorted(p.name for p in bag.glob("*.mcap"))
    assert sorted(meta["relative_file_paths"]) == names
    assert [f["path"] for f in meta["files"]] == meta["relative_file_paths"]
    assert meta["relative_file_paths"][0] == f"{bag.name}_0.mcap"
    assert sum(f["message_count"] for f in meta["files"]) == meta["message_count"]
    assert meta["custom_data"] is None or all(isinstance(v, str)
                                              for v in meta["custom_data"].values())

    store = typestore()
    start, end, total = None, None, 0
    for f in meta["files"]:
        summary = mcap_summary(bag / f["path"])
        stats = summary.statistics
        assert stats.message_count == f["message_count"]
        assert stats.message_start_time == f["starting_time"]["nanoseconds_since_epoch"]
        assert stats.message_end_time - stats.message_start_time == f["duration"]["nanoseconds"]
        start = stats.message_start_time if start is None else min(start,
                                                                   stats.message_start_time)
        end = stats.message_end_time if end is None else max(end, stats.message_end_time)
        total += stats.message_count
        assert summary.chunk_indexes, "messages must sit in chunks"
        assert {c.compression for c in summary.chunk_indexes} == {
            "zstd" if compression == "zstd" else ""}
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
            schema = summary.schemas[channel.schema_id]
            assert schema.encoding == "ros2msg"
            assert channel.metadata["topic_type_hash"] == store.hash_rihs01(schema.name)
            topic_meta = next(t["topic_metadata"] for t in meta["topics_with_message_count"]
                              if t["topic_metadata"]["name"] == channel.topic)
            assert yaml.safe_load(channel.metadata["offered_qos_profiles"]) == \
                topic_meta["offered_qos_profiles"]
        for schema in summary.schemas.values():
            if schema.name.startswith("dps_msgs/"):
                text = schema.data.decode()
                own = (dps_msg_dir() / (schema.name.split("/")[-1] + ".msg")).read_text()
                assert text.startswith(own), "schema must start with the .msg text"
                assert "\n" + "=" * 80 + "\nMSG: std_msgs/Header\n" in text
                assert "\n" + "=" * 80 + "\nMSG: builtin_interfaces/Time\n" in text
    assert meta["starting_time"]["nanoseconds_since_epoch"] == start
    assert meta["duration"]["nanoseconds"] == end - start
    assert total == meta["message_count"]

    by_topic = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert set(by_topic) == set(want)
    for name, entry in by_topic.items():
        tm = entry["topic_metadata"]
        assert entry["message_count"] == want[name]
        assert tm["serialization_format"] == "cdr"
        assert tm["type_description_hash"] == store.hash_rihs01(tm["type"])
        qos = tm["offered_qos_profiles"]
        assert isinstance(qos, list) and qos, f"{name}: offered QoS must be recorded"
        assert set(qos[0]) == {"history", "depth", "reliability", "durability", "deadline",
                               "lifespan", "liveliness", "liveliness_lease_duration",
                               "avoid_ros_namespace_conventions"}
        assert qos[0]["reliability"] == "reliable"
    return meta


def check_sequences(bag, want):
    """Each topic holds messages 0..n-1 in order (step / stamp), read with rosbags."""
    from dps_bag import read_bag
    data = read_bag(bag)
    for topic, n in want.items():
        msgs = [m for _, m in data[topic]]
        assert len(msgs) == n
        if hasattr(msgs[0], "step"):
            assert [m.step for m in msgs] == list(range(n)), topic
        elif hasattr(msgs[0], "clock"):
            assert [m.clock.sec * 10**9 + m.clock.nanosec for m in msgs] == \
                [i * 100_000_000 for i in range(n)], topic
        else:
            assert [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in msgs] == \
                [i * 100_000_000 for i in range(n)], topic


# --------------------------------------------------------------------------------------------
# recorder_node over DDS
# --------------------------------------------------------------------------------------------
def test_sigint_leaves_complete_bag(ros, tmp_path):
    domain = fresh_domain()
    bag = tmp_path / "bag"
    rec = recorder(domain, bag)
    counts = {"state": 400, "tau": 400, "reference": 300, "controller/status": 250,
              "environment/force": 250, "odom": 300, "tau_wrench": 200, "/clock": 400}
    sent = publish(domain, counts)["counts"]
    assert sent == counts
    rc, out, err = rec.stop(signal.SIGINT)
    assert rc == 0, err[-800:]
    want = expected(counts)
    meta = check_complete_bag(bag, want)
    check_sequences(bag, want)
    assert len(meta["files"]) == 1
    # the publishers' offered QoS as DDS discovery reports it: history unknown and depth 0
    # as a rule, the full profile when discovery happens to carry it (seen once in CI)
    offered = {t["topic_metadata"]["name"]: {(q["history"], q["depth"], q["reliability"],
                                              q["durability"])
                                             for q in t["topic_metadata"]["offered_qos_profiles"]}
               for t in meta["topics_with_message_count"]}
    from dps_common.topics import SUITE_TOPICS
    for key in counts:
        qos = SUITE_TOPICS[key][1]()
        durability = qos.durability.name.lower()
        assert offered[BAG_NAME[key]] & {
            ("unknown", 0, "reliable", durability),
            (qos.history.name.lower(), qos.depth, "reliable", durability)}, key
    # one-line summary naming the counts and the late messages
    line, late, _ = closed_summary(err)
    assert f"{sum(counts.values())} messages" in line and "/state=400" in line
    # columnar access for the scorer
    from dps_bag import bag_summary, read_topic_arrays
    state = read_topic_arrays(bag, "state")
    assert state["eta"].shape == (400, 3) and state["tau"].shape == (400, 3)
    assert np.array_equal(state["step"], np.arange(400))
    assert np.allclose(state["t"], np.arange(400) * 0.1)
    assert np.all(np.diff(state["log_time"]) >= 0)
    tau = read_topic_arrays(bag, "/tau")
    assert tau["saturated"].dtype == bool and tau["tau_cmd"].shape == (400, 3)
    assert np.array_equal(tau["tau"][:, 0], np.arange(400.0))
    clock = read_topic_arrays(bag, "clock")
    assert np.allclose(clock["t"], np.arange(400) * 0.1)
    summary = bag_summary(bag)
    assert summary["message_count"] == sum(counts.values())
    assert {t: v["count"] for t, v in summary["topics"].items()} == want


def test_sigterm_leaves_complete_bag_uncompressed_topic_subset(ros, tmp_path):
    domain = fresh_domain()
    bag = tmp_path / "run" / "bag"   # parent directories are created
    rec = recorder(domain, bag, "compression:=none", 'topics:=["state", "/tau", "/clock"]',
                   "custom_data:=[case=2, controller=rafc, seed=7]")
    assert "recorder ready: 3 topics" in "\n".join(rec.out)
    counts = {"state": 150, "tau": 150, "odom": 150, "/clock": 150}
    publish(domain, counts, wait=["state", "tau", "/clock"])
    rc, out, err = rec.stop(signal.SIGTERM)
    assert rc == 0, err[-800:]
    want = expected({"state": 150, "tau": 150, "/clock": 150})   # odom was not asked for
    meta = check_complete_bag(bag, want, compression="none")
    check_sequences(bag, want)
    assert meta["custom_data"] == {"case": "2", "controller": "rafc", "seed": "7"}


def test_size_splits_lose_nothing(ros, tmp_path):
    domain = fresh_domain()
    bag = tmp_path / "bag"
    rec = recorder(domain, bag, "split_size_mb:=0.02", "chunk_size_kb:=4",
                   "split_duration_s:=0.0")
    counts = {"state": 600, "odom": 600, "controller/status": 600}
    publish(domain, counts, rate=1000)
    rc, out, err = rec.stop(signal.SIGINT)
    assert rc == 0, err[-800:]
    want = expected(counts)
    meta = check_complete_bag(bag, want)
    assert len(meta["files"]) >= 3, "a 20 kB split limit must produce several files"
    assert meta["relative_file_paths"] == [f"bag_{i}.mcap" for i in range(len(meta["files"]))]
    check_sequences(bag, want)


def test_sigkill_keeps_every_closed_split_and_reindex_rebuilds_metadata(ros, tmp_path):
    from dps_bag import BagError, bag_summary, message_counts, read_bag, verify
    domain = fresh_domain()
    bag = tmp_path / "bag"
    rec = recorder(domain, bag, "split_duration_s:=0.3", "custom_data:=[case=1, seed=4]")
    spec = json.dumps({"counts": {"state": 2000, "tau": 2000, "/clock": 2000}, "rate": 200})
    pub = Child(python_cmd("-c", PUBLISHER, spec), domain)
    meta_path = bag / "metadata.yaml"

    def closed_files():
        if not meta_path.exists():
            return 0
        return len(yaml.safe_load(meta_path.read_text())["rosbag2_bagfile_information"]
                   ["files"])
    try:
        assert pub.wait_for("publishing", 60)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and closed_files() < 3:
            time.sleep(0.05)
        # kill while a split is open: once the file after the closed ones exists
        while time.monotonic() < deadline and not (bag / f"bag_{closed_files()}.mcap").exists():
            time.sleep(0.01)
        rec.proc.kill()
        rec.stop()
    finally:
        pub.stop(signal.SIGKILL)
    meta = yaml.safe_load(meta_path.read_text())["rosbag2_bagfile_information"]
    listed = meta["relative_file_paths"]
    assert len(listed) >= 3
    assert listed == [f"bag_{i}.mcap" for i in range(len(listed))]
    # metadata describes exactly the closed files, each readable by rosbags and by mcap
    meta_counts = message_counts(bag)
    report = verify(bag)
    assert report["problems"] == [] and report["counts"] == meta_counts
    assert {t: len(v) for t, v in read_bag(bag).items()} == meta_counts
    assert meta["message_count"] == sum(meta_counts.values()) > 0
    for f in meta["files"]:
        assert mcap_summary(bag / f["path"]).statistics.message_count == f["message_count"]
    check_order(bag)
    # closed splits are a gap-free prefix of every stream
    check_sequences(bag, meta_counts)
    # the split open at SIGKILL is on disk, unlisted, and reported as truncated; or, killed
    # between finishing a split and rewriting metadata.yaml, a complete unlisted file
    open_split = bag / f"bag_{len(listed)}.mcap"
    truncated = False
    if open_split.exists():
        try:
            read_bag(open_split)
        except BagError as exc:
            truncated = True
            assert open_split.name in str(exc) and "\n" not in str(exc)
        assert bag_summary(bag)["incomplete_files"] == [open_split.name]   # not in metadata
    # without metadata.yaml the bag is refused with the hint; `reindex` salvages the cut split
    # (every complete chunk) and rebuilds it
    copy = tmp_path / "copy"
    shutil.copytree(bag, copy)
    (copy / "metadata.yaml").unlink()
    with pytest.raises(BagError, match="no metadata.yaml.*reindex") as exc:
        read_bag(copy)
    assert "\n" not in str(exc.value)
    rc, out, err = run_once([executable("dps_bag", "reindex"), str(copy)], domain)
    assert rc == 0, err
    rebuilt = yaml.safe_load((copy / "metadata.yaml").read_text())[
        "rosbag2_bagfile_information"]
    assert rebuilt["files"][:len(listed)] == meta["files"]
    got = message_counts(copy)
    if truncated:
        m = re.search(rf"salvaged {open_split.name}: kept (\d+) messages, ([0-9.]+) s", out)
        assert m, out
        assert (copy / (open_split.name + ".cut")).is_file(), "the cut file is kept"
        assert sum(got.values()) == sum(meta_counts.values()) + int(m.group(1))
    assert f"{sum(got.values())} messages in {len(rebuilt['files'])} file(s)" in out
    assert {t: len(v) for t, v in read_bag(copy).items()} == got
    assert verify(copy)["problems"] == []
    # what was salvaged continues every stream without a gap: a prefix of what was sent
    check_sequences(copy, got)
    assert all(got[t] >= meta_counts.get(t, 0) for t in got)
    assert rebuilt["custom_data"] == {"case": "1", "seed": "4",
                                      "reindexed_by": "dps_tools reindex"}


def test_keeps_up_at_ten_times_nominal_rates(ros, tmp_path):
    """100 Hz on each of the eight loop topics (10 x nominal) for 3 s: nothing lost."""
    domain = fresh_domain()
    bag = tmp_path / "bag"
    rec = recorder(domain, bag)
    counts = {t: 300 for t in NOMINAL}
    result = publish(domain, counts, rate=100)
    rc, out, err = rec.stop(signal.SIGINT)
    assert rc == 0, err[-800:]
    want = expected(counts)
    from dps_bag import verify
    report = verify(bag)
    assert report["counts"] == want, f"loss at 10x nominal: {result}"
    assert report["problems"] == []
    check_sequences(bag, want)


@pytest.mark.parametrize("window", ["1.0", "0.0"])
def test_high_rate_recording_is_in_log_time_order_per_file_without_overlap(ros, tmp_path,
                                                                            window):
    """Eight topics at 500 Hz each (4,000 messages/s) into 0.25 s splits, in log-time order.

    Every file read in file order is in log-time order, file i ends no later than file i+1
    starts, nothing is lost and each topic keeps its order. With the default 1 s window
    arrival disorder is repaired; with a zero window every out-of-order arrival is late,
    written at the edge and counted (how many depends on scheduling, so it is reported, not
    predicted).
    """
    domain = fresh_domain()
    bag = tmp_path / "bag"
    rec = recorder(domain, bag, "split_duration_s:=0.25", f"reorder_window_s:={window}")
    counts = {t: 1000 for t in NOMINAL}
    publish(domain, counts, rate=500)
    rc, out, err = rec.stop(signal.SIGINT)
    assert rc == 0, err[-800:]
    want = expected(counts)
    meta = check_complete_bag(bag, want)
    assert len(meta["files"]) >= 3
    spans = check_order(bag)
    assert len(spans) == len(meta["files"])
    check_sequences(bag, want)
    line, late, topic_order = closed_summary(err)
    assert f"beyond the {float(window):g} s reorder window" in line
    assert 0 <= late <= sum(counts.values()) and topic_order >= 0


def test_default_qos_publisher_is_recorded_completely(ros, tmp_path):
    """A plain rclpy publisher with the default QoS on `tau` is recorded completely.

    The publisher (reliable, volatile, depth 10) does not match the recorder's transient-local
    request; the recorder sees it in the graph, re-subscribes volatile (one log line) and
    records every message published after the match.
    """
    domain = fresh_domain()
    bag = tmp_path / "bag"
    rec = recorder(domain, bag, 'topics:=["tau"]')
    counts = {"tau": 200}
    assert publish(domain, counts, default_qos=True)["counts"] == counts
    rc, out, err = rec.stop(signal.SIGINT)
    assert rc == 0, err[-800:]
    switched = [line for line in err.splitlines() if "re-subscribed" in line]
    assert len(switched) == 1 and "/tau" in switched[0], err[-800:]
    assert "reliable/transient_local" in switched[0] and "reliable/volatile" in switched[0]
    meta = check_complete_bag(bag, expected(counts))
    check_sequences(bag, expected(counts))
    qos = meta["topics_with_message_count"][0]["topic_metadata"]["offered_qos_profiles"]
    assert [q["durability"] for q in qos] == ["volatile"]


def test_transient_local_history_published_before_the_recorder_is_recorded(ros, tmp_path):
    """History published before any recorder existed is recorded, all of it.

    Suite publishers (transient-local, depth 10,000) that published before any recorder
    existed: the recorder, started afterwards, gets their history and records all of it.
    """
    domain = fresh_domain()
    counts = {"state": 300, "tau": 300, "controller/status": 200}
    spec = json.dumps({"counts": counts, "rate": 0, "wait": list(counts),
                       "history_first": True})
    pub = Child(python_cmd("-c", PUBLISHER, spec), domain)
    assert pub.wait_for("history published", 60), "\n".join(pub.err)[-800:]
    bag = tmp_path / "bag"
    rec = recorder(domain, bag, 'topics:=["state", "tau", "controller/status"]')
    assert pub.wait_for("published {", 120), "\n".join(pub.err)[-800:]
    prc, _, perr = pub.stop()
    assert prc == 0, perr[-800:]
    rc, out, err = rec.stop(signal.SIGINT)
    assert rc == 0, err[-800:]
    assert "re-subscribed" not in err
    check_complete_bag(bag, expected(counts))
    check_sequences(bag, expected(counts))


@pytest.mark.parametrize("params, text", [
    ((), "'output'"),                                          # output missing (set below)
    (("topics:=[state, bogus]",), "bogus"),
    (("topics:=[]",), "topics"),
    (("topics:=state",), "string list"),
    (("custom_data:=[case]",), "key=value"),
    (("compression:=lz4",), "compression"),
    (("split_duration_s:=-1.0",), "split_duration_s"),
    (("chunk_size_kb:=0",), "chunk_size_kb"),
])
def test_bad_parameters_one_line_exit_2(ros, tmp_path, params, text):
    cmd = [executable("dps_tools", "recorder_node"), "--ros-args"]
    if params:
        cmd += ["-p", f"output:={tmp_path / 'bag'}"]
    for p in params:
        cmd += ["-p", p]
    rc, out, err = run_once(cmd, fresh_domain(), timeout=30)
    assert rc == 2, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("recorder_node:") and text in lines[0], err
    assert not (tmp_path / "bag").exists()


def test_refuses_existing_non_empty_output(ros, tmp_path):
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "old.txt").write_text("keep me")
    rc, out, err = run_once([executable("dps_tools", "recorder_node"), "--ros-args", "-p",
                             f"output:={bag}"], fresh_domain(), timeout=30)
    assert rc == 2
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "not empty" in lines[0] and str(bag) in lines[0], err
    assert [p.name for p in bag.iterdir()] == ["old.txt"]


# --------------------------------------------------------------------------------------------
# dps_bag without ROS: a bag written by BagWriter, and every kind of bad input
# --------------------------------------------------------------------------------------------
def _write_bag(path, n=60, **kwargs):
    from dps_bag.typestore import typestore
    import dps_bag as bags
    store = typestore()
    T = store.types
    writer = bags.BagWriter(path, **kwargs)
    qos = [bags.qos_dict(reliability="reliable", durability="transient_local")]
    tids = {name: writer.add_topic(name, typ, qos) for name, typ in
            (("/state", "dps_msgs/msg/VesselState"), ("/tau", "dps_msgs/msg/ControlForce"),
             ("/clock", "rosgraph_msgs/msg/Clock"))}
    t0 = 1_700_000_000_000_000_000
    for k in range(n):
        stamp = T["builtin_interfaces/msg/Time"](sec=k // 10, nanosec=(k % 10) * 100_000_000)
        header = T["std_msgs/msg/Header"](stamp=stamp, frame_id="odom_ned")
        state = T["dps_msgs/msg/VesselState"](header=header, step=k, eta=np.array([k, 2.0, 0.1]),
                                              nu=np.zeros(3), tau=np.ones(3))
        tau = T["dps_msgs/msg/ControlForce"](header=header, step=k, tau=np.full(3, float(k)),
                                             tau_cmd=np.zeros(3),
                                             saturated=np.array([k % 2 == 0, False, True]))
        clock = T["rosgraph_msgs/msg/Clock"](clock=stamp)
        for name, msg in (("/state", state), ("/tau", tau), ("/clock", clock)):
            data = bytes(store.serialize_cdr(msg, msg.__msgtype__))
            writer.write(tids[name], t0 + k * 10_000_000 + len(name), data)
    writer.close()
    return path


def test_bag_roundtrip_arrays_and_splits(tmp_path):
    import dps_bag as bags
    bag = _write_bag(tmp_path / "b", split_duration_ns=200_000_000)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert len(meta["files"]) == 3          # 0.6 s of messages in 0.2 s splits
    want = {"/state": 60, "/tau": 60, "/clock": 60}
    assert bags.message_counts(bag) == want
    report = bags.verify(bag)
    assert report["counts"] == want and report["problems"] == []
    assert [f["messages"] for f in report["files"]] == [f["message_count"]
                                                        for f in meta["files"]]
    assert {t: len(v) for t, v in bags.read_raw(bag).items()} == want
    state = bags.read_topic_arrays(bag, "state")
    assert np.array_equal(state["step"], np.arange(60))
    assert np.array_equal(state["eta"][:, 0], np.arange(60.0))
    assert state["frame_id"][0] == "odom_ned"
    tau = bags.read_topic_arrays(bag, "/tau")
    assert tau["saturated"].dtype == bool and tau["saturated"][:, 0].tolist() == \
        [k % 2 == 0 for k in range(60)]
    raw = bags.read_raw(bag, ["clock"])
    assert len(raw["/clock"]) == 60 and isinstance(raw["/clock"][0][1], bytes)
    # the rosbags reader and the mcap library in file order see the same stream
    in_file_order = [t for f in meta["relative_file_paths"]
                     for topic, t in file_order_log_times(bag / f) if topic == "/state"]
    assert in_file_order == [t for t, _ in bags.read_raw(bag, ["state"])["/state"]]


def test_bag_missing_path_and_not_a_bag(tmp_path):
    import dps_bag as bags
    with pytest.raises(bags.BagError, match="bag not found") as exc:
        bags.read_bag(tmp_path / "nope")
    assert str(tmp_path / "nope") in str(exc.value)
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "notes.txt").write_text("x")
    for func in (bags.read_bag, bags.bag_summary, bags.message_counts):
        with pytest.raises(bags.BagError, match="not a bag") as exc:
            func(empty)
        assert "\n" not in str(exc.value)
    with pytest.raises(bags.BagError, match="not a bag"):
        bags.read_bag(empty / "notes.txt")
    bad_meta = _write_bag(tmp_path / "m", n=5)
    (bad_meta / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    with pytest.raises(bags.BagError, match="metadata.yaml"):
        bags.read_bag(bad_meta)
    assert issubclass(bags.BagError, ValueError)


def test_bag_truncated_file_is_named(tmp_path):
    import dps_bag as bags
    bag = _write_bag(tmp_path / "t", n=200, split_duration_ns=1_000_000_000, chunk_size=2048)
    files = sorted(bag.glob("*.mcap"))
    assert len(files) == 2
    victim = files[1]
    data = victim.read_bytes()
    victim.write_bytes(data[: len(data) // 2])     # a split cut mid-write
    for func in (bags.read_bag, bags.read_raw, bags.bag_summary, bags.verify,
                 lambda p: bags.read_topic_arrays(p, "state")):
        with pytest.raises(bags.BagError) as exc:
            func(bag)
        msg = str(exc.value)
        assert victim.name in msg and "truncated or corrupt" in msg and "\n" not in msg
    # the other file is still good on its own
    assert bags.message_counts(files[0])["/state"] > 0
    assert bags.verify(files[0])["problems"] == []
    # corrupt chunk data (bytes flipped in the middle, length kept) is named as well
    bag2 = _write_bag(tmp_path / "c", n=200, chunk_size=2048)
    f = next(bag2.glob("*.mcap"))
    chunk = mcap_summary(f).chunk_indexes[1]
    data = bytearray(f.read_bytes())
    middle = chunk.chunk_start_offset + chunk.chunk_length // 2
    data[middle: middle + 32] = bytes(b ^ 0xFF for b in data[middle: middle + 32])
    f.write_bytes(bytes(data))
    with pytest.raises(bags.BagError) as exc:
        bags.read_bag(bag2)
    assert f.name in str(exc.value) and "\n" not in str(exc.value)


def test_bag_lacking_topics_are_named(tmp_path):
    import dps_bag as bags
    bag = _write_bag(tmp_path / "l", n=5)
    with pytest.raises(bags.BagError) as exc:
        bags.read_bag(bag, ["state", "reference", "odom"])
    msg = str(exc.value)
    assert "lacks topic(s) reference, odom" in msg and "/state" in msg and "\n" not in msg
    with pytest.raises(bags.BagError, match="controller/status"):
        bags.read_topic_arrays(bag, "controller/status")


def test_bag_refuses_to_overwrite(tmp_path):
    import dps_bag as bags
    bag = _write_bag(tmp_path / "o", n=2)
    with pytest.raises(bags.BagError, match="not empty"):
        bags.BagWriter(bag)


def test_bag_empty_bag_is_valid(tmp_path):
    import dps_bag as bags
    writer = bags.BagWriter(tmp_path / "e")
    meta = writer.close()
    assert meta["message_count"] == 0 and meta["relative_file_paths"] == ["e_0.mcap"]
    assert bags.message_counts(tmp_path / "e") == {}
    assert bags.read_bag(tmp_path / "e") == {}
    assert bags.verify(tmp_path / "e") == {"counts": {}, "files": [
        {"name": "e_0.mcap", "messages": 0, "counts": {}, "first_ns": None, "last_ns": None,
         "out_of_order": 0, "max_backstep_ns": 0}], "problems": []}


# --- order, splits and the reorder window (BagWriter with chosen arrival orders) --------------
def _writer(path, **kwargs):
    import dps_bag as bags
    writer = bags.BagWriter(path, **kwargs)
    tids = [writer.add_topic(name, "std_msgs/msg/String") for name in ("/a", "/b")]
    return writer, tids


def _string(i):
    """CDR of a std_msgs/String 'i' (content identifies the message)."""
    from dps_bag.typestore import typestore
    store = typestore()
    return bytes(store.serialize_cdr(store.types["std_msgs/msg/String"](data=str(i)),
                                     "std_msgs/msg/String"))


def _contents(bag):
    """[(topic, log_time, data)] of every file in file order."""
    from mcap.reader import NonSeekingReader
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    out = []
    for name in meta["relative_file_paths"]:
        with open(bag / name, "rb") as handle:
            out += [(c.topic, m.log_time, bytes(m.data)) for _, c, m in
                    NonSeekingReader(handle).iter_messages(log_time_order=False)]
    return out


def test_writer_reorders_within_the_window_and_counts_late_messages(tmp_path):
    ms = 1_000_000
    writer, (a, b) = _writer(tmp_path / "w", reorder_window_ns=100 * ms)
    t0 = 1_700_000_000_000_000_000
    # arrivals: topic a in a batch, then topic b's earlier messages (as when the recorder
    # drains one subscription after the other), later ones interleaved; the last one, b at
    # 150 ms, arrives after a at 400 ms: the window has released everything up to 300 ms,
    # the last log time written is 210 ms, so it is late by 60 ms and written at 210 ms
    arrivals = [(a, 10), (a, 20), (a, 30), (b, 5), (b, 15), (b, 25), (a, 200), (b, 40),
                (a, 210), (b, 50), (a, 400), (b, 150)]
    for i, (tid, t) in enumerate(arrivals):
        writer.write(tid, t0 + t * ms, _string(i))
    writer.close()
    got = _contents(tmp_path / "w")
    times = [t for _, t, _ in got]
    assert times == sorted(times), "file order is log-time order"
    assert len(got) == len(arrivals)
    # each topic keeps its arrival order
    for tid, name in ((a, "/a"), (b, "/b")):
        want = [_string(i) for i, (x, _) in enumerate(arrivals) if x == tid]
        assert [d for topic, _, d in got if topic == name] == want
    # the only late message is (b, 150), written at the edge
    assert writer.stats == {"late": 1, "late_max_ns": 60 * ms, "topic_order": 0}
    late = [t for topic, t, d in got if d == _string(11)]
    assert late == [t0 + 210 * ms]
    # everything else kept its log time
    kept = sorted(t0 + t * ms for i, (_, t) in enumerate(arrivals) if i != 11)
    assert sorted(t for _, t, d in got if d != _string(11)) == kept


def test_writer_keeps_each_topic_in_arrival_order(tmp_path):
    ms = 1_000_000
    writer, (a, _) = _writer(tmp_path / "w", reorder_window_ns=100 * ms)
    t0 = 1_700_000_000_000_000_000
    for i, t in enumerate((10, 30, 20, 40)):          # 20 arrives after 30 on the same topic
        writer.write(a, t0 + t * ms, _string(i))
    writer.close()
    got = _contents(tmp_path / "w")
    assert [d for _, _, d in got] == [_string(i) for i in range(4)]
    assert [t - t0 for _, t, _ in got] == [10 * ms, 30 * ms, 30 * ms, 40 * ms]
    assert writer.stats["topic_order"] == 1 and writer.stats["late"] == 0


def test_writer_with_zero_window_writes_at_once_and_clamps_to_the_edge(tmp_path):
    ms = 1_000_000
    writer, (a, b) = _writer(tmp_path / "w")          # reorder_window_ns=0: no buffer
    t0 = 1_700_000_000_000_000_000
    writer.write(a, t0 + 10 * ms, _string(0))
    assert writer.buffered == 0
    writer.write(b, t0 + 4 * ms, _string(1))          # 6 ms before the edge
    writer.close()
    got = _contents(tmp_path / "w")
    assert [(topic, t - t0) for topic, t, _ in got] == [("/a", 10 * ms), ("/b", 10 * ms)]
    assert writer.stats == {"late": 1, "late_max_ns": 6 * ms, "topic_order": 0}


def test_splits_of_a_jittered_stream_are_ordered_and_do_not_overlap(tmp_path):
    """Splits of a jittered stream are ordered and do not overlap.

    Arrival jitter up to 80 ms against a 100 ms window and 50 ms splits (also closed by tick
    on a quiet stretch): every file sorted, file i ends <= file i+1 starts, every message
    kept once, no late message.
    """
    import dps_bag as bags
    ms = 1_000_000
    rng = np.random.default_rng(7)
    writer, (a, b) = _writer(tmp_path / "j", reorder_window_ns=100 * ms,
                             split_duration_ns=50 * ms)
    t0 = 1_700_000_000_000_000_000
    true = np.sort(rng.uniform(0, 1000, 2000)) * ms
    arrival = true + rng.uniform(0, 80, true.size) * ms
    order = np.argsort(arrival, kind="stable")
    topic_of = rng.integers(0, 2, true.size)
    last = {0: -1.0, 1: -1.0}
    for i in order:
        # the same topic arrives in order (DDS delivery order); across topics any order
        t = max(true[i], last[topic_of[i]])
        last[topic_of[i]] = t
        writer.write((a, b)[topic_of[i]], t0 + int(t), _string(i))
        if i % 97 == 0:
            writer.tick(t0 + int(arrival[i]))
    writer.tick(t0 + 2000 * ms)                       # quiet: the window passes, files close
    assert writer.buffered == 0
    writer.close()
    report = bags.verify(tmp_path / "j")
    assert report["problems"] == []
    assert sum(report["counts"].values()) == true.size
    assert len(report["files"]) >= 15
    got = _contents(tmp_path / "j")
    assert sorted(d for _, _, d in got) == sorted(_string(i) for i in range(true.size))
    assert writer.stats["late"] == 0


def test_bag_yaml_has_no_anchors_or_aliases(tmp_path):
    """A bag's YAML has no anchors or aliases, even for a QoS profile shared by topics.

    The same QoS profile object for several topics makes PyYAML's safe_dump write anchors
    (&id001) and aliases (*id001); metadata.yaml, the MCAP channel metadata and the embedded
    rosbag2 metadata are written without them.
    """
    import dps_bag as bags
    from mcap.reader import make_reader
    profile = bags.qos_dict(reliability="reliable", durability="transient_local")
    sample = {"a": [profile], "b": [profile]}
    assert "&id001" in yaml.safe_dump(sample), "the check below must be able to fail"
    writer = bags.BagWriter(tmp_path / "y", custom_data={"case": "1"})
    for name in ("/a", "/b", "/c"):
        writer.add_topic(name, "std_msgs/msg/String", [profile, profile])
        writer.write(writer.add_topic(name, "std_msgs/msg/String"), 1_700_000_000_000_000_000,
                     _string(0))
    writer.close()

    def assert_plain(text, where):
        events = list(yaml.parse(text))
        assert not any(isinstance(e, yaml.AliasEvent) for e in events), where
        assert not any(getattr(e, "anchor", None) for e in events), where
        assert yaml.safe_load(text)

    assert_plain((tmp_path / "y" / "metadata.yaml").read_text(), "metadata.yaml")
    with open(tmp_path / "y" / "y_0.mcap", "rb") as handle:
        reader = make_reader(handle)
        for channel in reader.get_summary().channels.values():
            assert_plain(channel.metadata["offered_qos_profiles"], channel.topic)
        for record in reader.iter_metadata():
            for text in record.metadata.values():
                assert_plain(text, record.name)


def test_reindex_and_baginfo_commands(tmp_path, capsys):
    """The commands' functions (the installed executables are these).

    reindex rebuilds a lost metadata.yaml; baginfo describes and verifies; bad input is one
    line, exit 2.
    """
    from dps_bag.cli import baginfo_main, reindex_main
    bag = _write_bag(tmp_path / "r", split_duration_ns=200_000_000)
    original = yaml.safe_load((bag / "metadata.yaml").read_text())
    (bag / "metadata.yaml").unlink()
    assert baginfo_main([str(bag)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no metadata.yaml" in err[0] and "reindex" in err[0]
    assert reindex_main([str(bag)]) == 0
    out = capsys.readouterr().out
    assert "180 messages in 3 file(s)" in out
    rebuilt = yaml.safe_load((bag / "metadata.yaml").read_text())
    info, want = rebuilt["rosbag2_bagfile_information"], original[
        "rosbag2_bagfile_information"]
    for key in ("files", "relative_file_paths", "message_count", "duration", "starting_time",
                "topics_with_message_count"):
        assert info[key] == want[key], key
    assert baginfo_main([str(bag), "--verify"]) == 0
    out = capsys.readouterr().out
    assert "Messages:          180" in out and "Verified: 180 messages" in out
    assert "Topic: /state | Type: dps_msgs/msg/VesselState | Count: 60" in out
    # a metadata.yaml whose counts disagree with the files: --verify fails, exit 1
    info["topics_with_message_count"][0]["message_count"] += 1
    (bag / "metadata.yaml").write_text(yaml.safe_dump(rebuilt, sort_keys=False))
    assert baginfo_main([str(bag), "--verify"]) == 1
    assert "Verification FAILED" in capsys.readouterr().out
    # bad input
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "x_0.mcap").write_bytes(b"\x89MCAP0\r\ncut")
    for func, args, text in ((reindex_main, [str(tmp_path / "nope")], "bag not found"),
                             (reindex_main, [str(empty)], "only incomplete"),
                             (reindex_main, [], "required"),
                             (baginfo_main, [str(tmp_path / "nope")], "bag not found"),
                             (baginfo_main, [str(bag), "--bogus"], "--bogus")):
        assert func(args) == 2, (args, text)
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and text in err[0], err
