"""recorder_node and dps_tools.bagio: complete rosbag2/MCAP bags on SIGINT and SIGTERM, splits
that survive SIGKILL, zero loss at ten times the nominal rates, refusal of bad parameters, and
one-line BagErrors for bags that cannot be read."""
import json
import os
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

# Child process: publish known counts on suite topics (their SUITE_TOPICS QoS). Message i of a
# topic carries step i / stamp i * 0.1 s (Clock: clock; Odometry: pose x; Wrench: force x), so
# order and completeness can be checked. Waits for a subscriber on every publisher first and
# for all acknowledgements at the end.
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
    pubs[topic] = node.create_publisher(message_class(typ), topic, qos())
waited = [pubs[t] for t in spec.get("wait", list(pubs))]
deadline = time.monotonic() + 20
while time.monotonic() < deadline and not all(p.get_subscription_count() for p in waited):
    time.sleep(0.02)
if not all(p.get_subscription_count() for p in waited):
    sys.exit("test publisher: no subscriber")
time.sleep(0.3)   # the writers matched the reader; let the reader match the writers as well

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
elapsed = time.monotonic() - t0
for p in pubs.values():
    p.wait_for_all_acked(Duration(seconds=10))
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
                time.sleep(0.1)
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


def publish(domain, counts, rate=0, timeout=90, wait=None):
    spec = json.dumps({"counts": counts, "rate": rate, "wait": wait or list(counts)})
    rc, out, err = run_once(python_cmd("-c", PUBLISHER, spec), domain, timeout=timeout)
    assert rc == 0, f"publisher failed: {err[-800:]}"
    line = next(l for l in out.splitlines() if l.startswith("published "))
    return json.loads(line[len("published "):])


def expected(counts):
    return {BAG_NAME.get(t, "/" + t.lstrip("/")): n for t, n in counts.items()}


def mcap_summary(path):
    from mcap.reader import make_reader
    with open(path, "rb") as handle:
        return make_reader(handle).get_summary()


def check_complete_bag(bag, want, compression="zstd"):
    """Every property of a finished bag; returns the metadata."""
    from dps_tools import bagio
    from dps_tools.typestore import typestore
    bag = Path(bag)
    assert bagio.message_counts(bag, "rosbags") == want
    assert bagio.message_counts(bag, "mcap") == want
    assert bagio.message_counts(bag, "metadata") == want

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
                own = bagio._msg_file("dps_msgs", schema.name.split("/")[-1]).read_text()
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
    """Each topic holds messages 0..n-1 in order (step / stamp)."""
    from dps_tools import bagio
    data = bagio.read_bag(bag)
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
    # the publishers' offered QoS as DDS discovery reports it (history unknown, depth 0)
    offered = {t["topic_metadata"]["name"]: {(q["history"], q["depth"], q["reliability"],
                                              q["durability"])
                                             for q in t["topic_metadata"]["offered_qos_profiles"]}
               for t in meta["topics_with_message_count"]}
    from dps_common.topics import SUITE_TOPICS
    for key in counts:
        durability = SUITE_TOPICS[key][1]().durability.name.lower()
        assert ("unknown", 0, "reliable", durability) in offered[BAG_NAME[key]], key
    assert ("unknown", 0, "reliable", "transient_local") in offered["/state"]
    assert ("unknown", 0, "reliable", "volatile") in offered["/clock"]
    # one-line summary naming the counts
    summary = [line for line in err.splitlines() if "recorder closed" in line]
    assert len(summary) == 1 and f"{sum(counts.values())} messages" in summary[0]
    assert "/state=400" in summary[0]
    # columnar access for the scorer
    from dps_tools import bagio
    state = bagio.read_topic_arrays(bag, "state")
    assert state["eta"].shape == (400, 3) and state["tau"].shape == (400, 3)
    assert np.array_equal(state["step"], np.arange(400))
    assert np.allclose(state["t"], np.arange(400) * 0.1)
    assert np.all(np.diff(state["log_time"]) >= 0)
    tau = bagio.read_topic_arrays(bag, "/tau")
    assert tau["saturated"].dtype == bool and tau["tau_cmd"].shape == (400, 3)
    assert np.array_equal(tau["tau"][:, 0], np.arange(400.0))
    clock = bagio.read_topic_arrays(bag, "clock")
    assert np.allclose(clock["t"], np.arange(400) * 0.1)
    summary = bagio.bag_summary(bag)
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


def test_sigkill_keeps_every_closed_split(ros, tmp_path):
    from dps_tools import bagio
    domain = fresh_domain()
    bag = tmp_path / "bag"
    rec = recorder(domain, bag, "split_duration_s:=0.3")
    spec = json.dumps({"counts": {"state": 2000, "tau": 2000, "/clock": 2000}, "rate": 200})
    pub = Child(python_cmd("-c", PUBLISHER, spec), domain)
    try:
        assert pub.wait_for("publishing", 30)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            meta_path = bag / "metadata.yaml"
            if meta_path.exists() and len(yaml.safe_load(meta_path.read_text())
                                          ["rosbag2_bagfile_information"]["files"]) >= 3:
                break
            time.sleep(0.05)
        time.sleep(0.15)   # kill mid-split
        rec.proc.kill()
        rec.stop()
    finally:
        pub.stop(signal.SIGKILL)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    listed = meta["relative_file_paths"]
    assert len(listed) >= 3
    assert listed == [f"bag_{i}.mcap" for i in range(len(listed))]
    # metadata describes exactly the closed files, each readable by rosbags and by mcap
    meta_counts = bagio.message_counts(bag, "metadata")
    assert bagio.message_counts(bag, "rosbags") == meta_counts
    assert bagio.message_counts(bag, "mcap") == meta_counts
    assert meta["message_count"] == sum(meta_counts.values()) > 0
    for f in meta["files"]:
        assert mcap_summary(bag / f["path"]).statistics.message_count == f["message_count"]
    # closed splits are a gap-free prefix of every stream
    check_sequences(bag, meta_counts)
    # the split open at SIGKILL is on disk, unlisted, and reported as truncated
    open_split = bag / f"bag_{len(listed)}.mcap"
    if open_split.exists():
        with pytest.raises(bagio.BagError) as exc:
            bagio.read_bag(open_split)
        assert open_split.name in str(exc.value) and "\n" not in str(exc.value)
        assert bagio.bag_summary(bag)["incomplete_files"] == [open_split.name]
    # the mcap-only reader (no metadata.yaml) reads the same closed files
    shutil.copytree(bag, tmp_path / "copy")
    (tmp_path / "copy" / "metadata.yaml").unlink()
    with pytest.raises(bagio.BagError, match="no metadata.yaml"):
        bagio.read_bag(tmp_path / "copy")
    data, skipped = bagio.read_mcap_files(tmp_path / "copy")
    assert {t: len(v) for t, v in data.items()} == meta_counts
    assert skipped == ([open_split.name] if open_split.exists() else [])
    assert bagio.bag_summary(tmp_path / "copy")["source"] == "mcap"
    bagio.reindex(tmp_path / "copy")
    assert bagio.message_counts(tmp_path / "copy", "rosbags") == meta_counts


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
    from dps_tools import bagio
    assert bagio.message_counts(bag, "rosbags") == want, f"loss at 10x nominal: {result}"
    assert bagio.message_counts(bag, "mcap") == want
    check_sequences(bag, want)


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
# bagio without ROS: a bag written by BagWriter, and every kind of bad input
# --------------------------------------------------------------------------------------------
def _write_bag(path, n=60, **kwargs):
    from dps_tools import bagio
    from dps_tools.typestore import typestore
    store = typestore()
    T = store.types
    writer = bagio.BagWriter(path, **kwargs)
    qos = [bagio.qos_dict(reliability="reliable", durability="transient_local")]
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


def test_bagio_roundtrip_arrays_and_splits(tmp_path):
    from dps_tools import bagio
    bag = _write_bag(tmp_path / "b", split_duration_ns=200_000_000)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert len(meta["files"]) == 3          # 0.6 s of messages in 0.2 s splits
    want = {"/state": 60, "/tau": 60, "/clock": 60}
    for source in ("rosbags", "mcap", "metadata"):
        assert bagio.message_counts(bag, source) == want
    state = bagio.read_topic_arrays(bag, "state")
    assert np.array_equal(state["step"], np.arange(60))
    assert np.array_equal(state["eta"][:, 0], np.arange(60.0))
    assert state["frame_id"][0] == "odom_ned"
    tau = bagio.read_topic_arrays(bag, "/tau")
    assert tau["saturated"].dtype == bool and tau["saturated"][:, 0].tolist() == \
        [k % 2 == 0 for k in range(60)]
    raw = bagio.read_raw(bag, ["clock"])
    assert len(raw["/clock"]) == 60 and isinstance(raw["/clock"][0][1], bytes)
    data, skipped = bagio.read_mcap_files(bag, ["state"], deserialize=False)
    assert skipped == [] and [d for _, d in data["/state"]] == \
        [d for _, d in bagio.read_raw(bag, ["state"])["/state"]]


def test_bagio_missing_path_and_not_a_bag(tmp_path):
    from dps_tools import bagio
    with pytest.raises(bagio.BagError, match="bag not found") as exc:
        bagio.read_bag(tmp_path / "nope")
    assert str(tmp_path / "nope") in str(exc.value)
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "notes.txt").write_text("x")
    for func in (bagio.read_bag, bagio.bag_summary, bagio.message_counts):
        with pytest.raises(bagio.BagError, match="not a bag") as exc:
            func(empty)
        assert "\n" not in str(exc.value)
    with pytest.raises(bagio.BagError, match="not a bag"):
        bagio.read_bag(empty / "notes.txt")
    bad_meta = _write_bag(tmp_path / "m", n=5)
    (bad_meta / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    with pytest.raises(bagio.BagError, match="metadata.yaml"):
        bagio.read_bag(bad_meta)
    assert issubclass(bagio.BagError, ValueError)


def test_bagio_truncated_file_is_named(tmp_path):
    from dps_tools import bagio
    bag = _write_bag(tmp_path / "t", n=200, split_duration_ns=1_000_000_000, chunk_size=2048)
    files = sorted(bag.glob("*.mcap"))
    assert len(files) == 2
    victim = files[1]
    data = victim.read_bytes()
    victim.write_bytes(data[: len(data) // 2])     # a split cut mid-write
    for func in (bagio.read_bag, bagio.read_raw, bagio.bag_summary,
                 lambda p: bagio.message_counts(p, "mcap"), lambda p: bagio.read_topic_arrays(
                     p, "state")):
        with pytest.raises(bagio.BagError) as exc:
            func(bag)
        msg = str(exc.value)
        assert victim.name in msg and "truncated or corrupt" in msg and "\n" not in msg
    # the other file is still good on its own
    assert bagio.message_counts(files[0], "mcap")["/state"] > 0
    # corrupt chunk data (bytes flipped in the middle, length kept) is named as well
    bag2 = _write_bag(tmp_path / "c", n=200, chunk_size=2048)
    f = next(bag2.glob("*.mcap"))
    chunk = mcap_summary(f).chunk_indexes[1]
    data = bytearray(f.read_bytes())
    middle = chunk.chunk_start_offset + chunk.chunk_length // 2
    data[middle: middle + 32] = bytes(b ^ 0xFF for b in data[middle: middle + 32])
    f.write_bytes(bytes(data))
    with pytest.raises(bagio.BagError) as exc:
        bagio.read_bag(bag2)
    assert f.name in str(exc.value) and "\n" not in str(exc.value)


def test_bagio_lacking_topics_are_named(tmp_path):
    from dps_tools import bagio
    bag = _write_bag(tmp_path / "l", n=5)
    with pytest.raises(bagio.BagError) as exc:
        bagio.read_bag(bag, ["state", "reference", "odom"])
    msg = str(exc.value)
    assert "lacks topic(s) reference, odom" in msg and "/state" in msg and "\n" not in msg
    with pytest.raises(bagio.BagError, match="controller/status"):
        bagio.read_topic_arrays(bag, "controller/status")


def test_bagio_refuses_to_overwrite(tmp_path):
    from dps_tools import bagio
    bag = _write_bag(tmp_path / "o", n=2)
    with pytest.raises(bagio.BagError, match="not empty"):
        bagio.BagWriter(bag)


def test_bagio_empty_bag_is_valid(tmp_path):
    from dps_tools import bagio
    writer = bagio.BagWriter(tmp_path / "e")
    meta = writer.close()
    assert meta["message_count"] == 0 and meta["relative_file_paths"] == ["e_0.mcap"]
    assert bagio.message_counts(tmp_path / "e", "rosbags") == {}
    assert bagio.message_counts(tmp_path / "e", "mcap") == {}
