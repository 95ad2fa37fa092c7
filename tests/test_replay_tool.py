"""scripts/replay.sh: recorded bytes arrive unchanged and in order, the options work.

Recorded bytes arrive unchanged and in order, --topics, --start-offset, --clock and --loop do
what they say, and bad input gives one line and exit 2. Timing is not asserted (only counts
and contents), and nothing waits a fixed time: the listener spins until it has what it
expects (or the replay has ended and what was queued is taken).
"""
import os
import signal
import subprocess

import numpy as np
import pytest
from rosutil import REPO, RosClient, fresh_domain, require_ros, ros_env
from test_recorder import _reap_children, expected, publish, recorder  # noqa: F401 (fixture)

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"   # loopback only, this process too

REPLAY = str(REPO / "scripts" / "replay.sh")
T0 = 1_700_000_000_000_000_000        # log time of the first message, ns
STEP_NS = 10_000_000                   # 10 ms between steps
N = 50
TOPICS = {"/state": "dps_msgs/msg/VesselState", "/tau": "dps_msgs/msg/ControlForce",
          "/odom": "nav_msgs/msg/Odometry", "/clock": "rosgraph_msgs/msg/Clock"}


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    """Write a 0.5 s bag with dps_bag.BagWriter.

    N messages on each of four topics, step k at T0 + k * 10 ms (+ a few ns per topic, so the
    order across topics is fixed).
    """
    require_ros()
    from dps_bag import BagWriter
    from dps_bag.typestore import typestore
    from dps_common.topics import SUITE_TOPICS
    from dps_tools.recorder_node import qos_to_dict, suite_key
    store = typestore()
    T = store.types
    path = tmp_path_factory.mktemp("replay") / "bag"
    writer = BagWriter(path, split_duration_ns=200_000_000)   # three files
    tids = {t: writer.add_topic(t, typ, [qos_to_dict(SUITE_TOPICS[suite_key(t)][1]())])
            for t, typ in TOPICS.items()}
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    for k in range(N):
        stamp = Time(sec=k // 10, nanosec=(k % 10) * 100_000_000)
        header = Header(stamp=stamp, frame_id="odom_ned")
        msgs = {
            "/state": T["dps_msgs/msg/VesselState"](header=header, step=k, eta=np.array(
                [k, -k, 0.5]), nu=np.full(3, 0.25), tau=np.full(3, 1.0e5 * k)),
            "/tau": T["dps_msgs/msg/ControlForce"](header=header, step=k, tau=np.full(3, k * 1.0),
                                                   tau_cmd=np.full(3, 2.0 * k),
                                                   saturated=np.array([True, False, k % 2 == 1])),
            "/clock": T["rosgraph_msgs/msg/Clock"](clock=stamp),
        }
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=float(k), y=0.0, z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
        twist = T["geometry_msgs/msg/Twist"](linear=T["geometry_msgs/msg/Vector3"](x=0.1, y=0.0,
                                                                                  z=0.0),
                                             angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0,
                                                                                   z=0.0))
        msgs["/odom"] = T["nav_msgs/msg/Odometry"](
            header=header, child_frame_id="base_link_fsd",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist,
                                                             covariance=np.zeros(36)))
        for i, (topic, msg) in enumerate(msgs.items()):
            data = bytes(store.serialize_cdr(msg, msg.__msgtype__))
            # DDS delivers a serialized payload padded with zeros to a multiple of 4 bytes
            # (a ControlForce: 87 -> 88), so that is what recorder_node stores
            data += b"\0" * (-len(data) % 4)
            writer.write(tids[topic], T0 + k * STEP_NS + i, data)
    writer.close()
    return path


def recorded(bag, topics=None):
    from dps_bag import read_raw
    return {t: [d for _, d in v] for t, v in read_raw(bag, topics).items()}


def _ignore_sigint():
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def replay(bag, domain, *args, sigint_ignored=False):
    """Start the replay; ``sigint_ignored``: as a non-interactive shell's background job is."""
    return subprocess.Popen([REPLAY, str(bag), *args], env=ros_env(domain),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_ignore_sigint if sigint_ignored else None)


def listen(domain, topics, start_replay, enough=None, expect=None, timeout=120):
    """Raw messages per topic received from the replay process `start_replay()` starts.

    With `enough`: until enough(got), then the replay gets SIGINT (this spares the time it
    would wait for the last acknowledgements). Without: until the replay ends by itself; as
    it ends only once every message is acknowledged, i.e. in our reader's queue, the
    listener then spins until expect(got). Either way, once the replay has ended, whatever
    is still queued is taken (so a message that should not have come is seen).
    """
    from dps_common.topics import message_class
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    got = {t: [] for t in topics}
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
    with RosClient(domain, name="replay_listener") as ros:
        for topic in topics:
            ros.node.create_subscription(message_class(TOPICS[topic]), topic,
                                         lambda data, t=topic: got[t].append(data), qos,
                                         raw=True)
        proc = start_replay()
        try:
            ros.spin_until(lambda: enough is not None and enough(got), timeout, [proc])
            if enough is None and expect is not None:
                ros.spin_until(lambda: expect(got), timeout)
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
            # keep taking messages while the replay ends (a reader that stops spinning must
            # not be what holds it up)
            ros.spin_until(lambda: proc.poll() is not None, 120)
            if proc.poll() is None:         # a hang: its stacks (faulthandler) in the error
                proc.send_signal(signal.SIGUSR1)
                try:
                    proc.communicate(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()
                out, err = proc.communicate(timeout=60)
                raise AssertionError(f"replay did not end after SIGINT: {err[-3000:]}")
            out, err = proc.communicate(timeout=60)
        drain(ros, got)
    return got, proc.returncode, out, err


def drain(ros, got):
    """Spin until a round of spins takes no further message.

    Call once the publisher has ended: then what is queued is taken and nothing new comes.
    """
    while True:
        before = sum(len(v) for v in got.values())
        for _ in range(20):
            ros.executor.spin_once(timeout_sec=0.05)
        if sum(len(v) for v in got.values()) == before:
            return


def test_every_message_arrives_with_identical_bytes_in_order(bag):
    domain = fresh_domain()
    want = recorded(bag)
    got, rc, out, err = listen(domain, list(TOPICS),
                               lambda: replay(bag, domain, "--rate", "5",
                                              "--wait-subscribers", "1"),
                               enough=lambda g: all(len(g[t]) >= N for t in TOPICS))
    assert rc == 0, err
    assert {t: len(v) for t, v in want.items()} == {t: N for t in TOPICS}
    for topic in TOPICS:
        assert got[topic] == want[topic], f"{topic}: bytes or order differ"
    assert f"published {4 * N} message(s)" in out


def test_ends_by_itself_after_the_last_message(bag):
    domain = fresh_domain()
    got, rc, out, err = listen(domain, ["/clock"],
                               lambda: replay(bag, domain, "--topics", "clock", "--rate", "5",
                                              "--wait-subscribers", "1"),
                               expect=lambda g: len(g["/clock"]) >= N)
    assert rc == 0, err
    assert got["/clock"] == recorded(bag, ["clock"])["/clock"]
    assert f"published {N} message(s)" in out


def test_topics_filter(bag):
    domain = fresh_domain()
    got, rc, out, err = listen(domain, list(TOPICS),
                               lambda: replay(bag, domain, "--topics", "state", "/odom",
                                              "--rate", "5", "--wait-subscribers", "1"),
                               enough=lambda g: len(g["/state"]) >= N and len(g["/odom"]) >= N)
    assert rc == 0, err
    want = recorded(bag, ["/state", "/odom"])
    assert got["/state"] == want["/state"] and got["/odom"] == want["/odom"]
    assert got["/tau"] == [] and got["/clock"] == []


def test_start_offset_skips_the_beginning(bag):
    from dps_bag import read_raw
    domain = fresh_domain()
    got, rc, out, err = listen(domain, ["/state", "/tau"],
                               lambda: replay(bag, domain, "--topics", "state", "tau",
                                              "--start-offset", "0.3", "--rate", "5",
                                              "--wait-subscribers", "1"),
                               enough=lambda g: min(len(v) for v in g.values()) >= N - 30)
    assert rc == 0, err
    raw = read_raw(bag, ["state", "tau"])
    for topic in ("/state", "/tau"):
        want = [d for t, d in raw[topic] if t >= T0 + 300_000_000]
        assert len(want) == N - 30
        assert got[topic] == want


def test_clock_carries_recorded_times(bag):
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock
    domain = fresh_domain()
    got, rc, out, err = listen(domain, ["/state", "/clock"],
                               lambda: replay(bag, domain, "--clock", "--rate", "5",
                                              "--topics", "state", "clock",
                                              "--wait-subscribers", "1"),
                               enough=lambda g: min(len(v) for v in g.values()) >= N)
    assert rc == 0, err
    assert got["/state"] == recorded(bag, ["state"])["/state"]
    clocks = [deserialize_message(d, Clock).clock for d in got["/clock"]]
    ns = [c.sec * 1_000_000_000 + c.nanosec for c in clocks]
    # one tick per replayed message at its recorded log time; the recorded /clock topic
    # (simulation time, 0.1 s steps) is not republished
    assert ns == [T0 + k * STEP_NS for k in range(N)]


@pytest.mark.parametrize("sigint_ignored", [False, True], ids=["foreground", "background"])
def test_loop_repeats_until_interrupted(bag, sigint_ignored):
    """--loop runs until SIGINT, also when started with SIGINT ignored (a background job)."""
    domain = fresh_domain()
    want = recorded(bag, ["tau"])["/tau"]
    got, rc, out, err = listen(domain, ["/tau"],
                               lambda: replay(bag, domain, "--loop", "--topics", "tau",
                                              "--rate", "10", "--wait-subscribers", "1",
                                              sigint_ignored=sigint_ignored),
                               enough=lambda g: len(g["/tau"]) >= 2 * N + 5)
    assert rc == 0, err
    assert len(got["/tau"]) >= 2 * N + 5
    assert got["/tau"][:2 * N] == want + want


def _one_line_error(args, domain=None):
    res = subprocess.run([REPLAY, *args], env=ros_env(domain or fresh_domain()),
                         capture_output=True, text=True, timeout=60)
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    return res.returncode, lines


@pytest.mark.parametrize("make_args, text", [
    (lambda bag, tmp: [str(tmp / "no_such_bag")], "bag not found"),
    (lambda bag, tmp: [str(bag), "--topics", "state", "nonexistent"], "no topic 'nonexistent'"),
    (lambda bag, tmp: [str(bag), "--rate", "0"], "--rate 0"),
    (lambda bag, tmp: [str(bag), "--rate", "-2"], "--rate -2"),
    (lambda bag, tmp: [str(bag), "--start-offset", "5"], "beyond"),
    (lambda bag, tmp: [str(tmp)], "not a bag"),
    (lambda bag, tmp: [str(bag), "--no-such-option"], "unrecognized"),
])
def test_bad_input_one_line_exit_2(bag, tmp_path, make_args, text):
    (tmp_path / "junk.txt").write_text("not a bag")
    rc, lines = _one_line_error(make_args(bag, tmp_path))
    assert rc == 2
    assert len(lines) == 1 and lines[0].startswith("replay:") and text in lines[0], lines


def test_truncated_bag_is_refused_naming_the_file(bag, tmp_path):
    import shutil
    copy = tmp_path / "cut"
    shutil.copytree(bag, copy)
    victim = sorted(copy.glob("*.mcap"))[-1]
    data = victim.read_bytes()
    victim.write_bytes(data[: len(data) // 2])
    rc, lines = _one_line_error([str(copy)])
    assert rc == 2 and len(lines) == 1 and victim.name in lines[0], lines


def test_a_recorded_bag_replays_byte_for_byte(tmp_path):
    """A recorded bag replays byte for byte.

    recorder_node -> bag -> replay.sh -> subscriber: the bytes the recorder received are the
    bytes a subscriber of the replay receives, in order.
    """
    require_ros()
    domain = fresh_domain()
    rec_bag = tmp_path / "rec"
    rec = recorder(domain, rec_bag, 'topics:=["state", "tau", "odom", "/clock"]')
    counts = {"state": 80, "tau": 80, "odom": 80, "/clock": 80}
    publish(domain, counts)
    rc, _, err = rec.stop(signal.SIGINT)
    assert rc == 0, err[-500:]
    want = recorded(rec_bag)
    assert {t: len(v) for t, v in want.items()} == expected(counts)
    domain = fresh_domain()
    got, rc, out, err = listen(domain, list(TOPICS),
                               lambda: replay(rec_bag, domain, "--rate", "20",
                                              "--wait-subscribers", "1"),
                               enough=lambda g: all(len(g[t]) >= 80 for t in TOPICS))
    assert rc == 0, err
    for topic in TOPICS:
        assert got[topic] == want[topic], topic
