"""dps_msgs: every type builds, imports, round-trips, matches rosbags' CDR, crosses processes.

Every type matches rosbags' CDR bytes and crosses processes over DDS (loopback only, a domain
of its own).
"""
import time

import numpy as np
import pytest
from msg_samples import FRAME, SAMPLES, STAMP, fill_rclpy
from rosutil import fresh_domain, python_cmd, require_ros, start

TYPES = sorted(SAMPLES)


@pytest.fixture(scope="module", autouse=True)
def _ros():
    require_ros()


def _cls(name):
    import dps_msgs.msg
    return getattr(dps_msgs.msg, name)


def _rosbags_msg(store, name, fields):
    types = store.types
    header = types["std_msgs/msg/Header"](
        stamp=types["builtin_interfaces/msg/Time"](sec=STAMP[0], nanosec=STAMP[1]), frame_id=FRAME)
    values = {}
    for key, value in fields.items():
        if isinstance(value, list) and not isinstance(value[0], str):
            value = np.array(value, dtype=bool if isinstance(value[0], bool) else np.float64)
        values[key] = value
    return types[f"dps_msgs/msg/{name}"](header=header, **values)


def _assert_fields(msg, fields):
    assert msg.header.stamp.sec == STAMP[0] and msg.header.stamp.nanosec == STAMP[1]
    assert msg.header.frame_id == FRAME
    for key, value in fields.items():
        got = getattr(msg, key)
        if isinstance(value, list):
            assert list(got) == value, key
        else:
            assert got == value, key


@pytest.mark.parametrize("name", TYPES)
def test_roundtrip_and_rosbags_agree(name):
    from dps_bag.typestore import typestore
    from rclpy.serialization import deserialize_message, serialize_message

    cls = _cls(name)
    fields = SAMPLES[name]
    msg = fill_rclpy(cls, fields)
    data = serialize_message(msg)
    back = deserialize_message(data, cls)
    _assert_fields(back, fields)
    assert back == msg

    store = typestore()
    ours = store.serialize_cdr(_rosbags_msg(store, name, fields), f"dps_msgs/msg/{name}")
    ours, data = bytes(ours), bytes(data)
    assert len(ours) == len(data)
    # Fast CDR leaves alignment padding uninitialised; rosbags writes zeros there. Every other
    # byte must agree, and a differing byte must sit in a run of at most 7 padding bytes.
    diff = [i for i in range(len(data)) if ours[i] != data[i]]
    assert all(ours[i] == 0 for i in diff), "rosbags and rclpy disagree on a data byte"
    runs = np.split(np.array(diff), np.where(np.diff(diff) != 1)[0] + 1) if diff else []
    assert all(len(run) <= 7 for run in runs)
    assert deserialize_message(ours, cls) == msg, "rclpy cannot read rosbags' bytes"
    decoded = store.deserialize_cdr(data, f"dps_msgs/msg/{name}")
    _assert_fields(decoded, fields)


def test_every_type_has_a_sample():
    from dps_bag.typestore import DPS_TYPES
    assert sorted(DPS_TYPES) == TYPES


PUBLISHER = r"""
import sys, time
sys.path.insert(0, sys.argv[1])
import rclpy
from msg_samples import SAMPLES, fill_rclpy
import dps_msgs.msg
from rclpy.qos import QoSProfile, DurabilityPolicy, ReliabilityPolicy
rclpy.init()
node = rclpy.create_node("sample_publisher")
qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
pubs = {n: node.create_publisher(getattr(dps_msgs.msg, n), "sample/" + n, qos) for n in SAMPLES}
deadline = time.monotonic() + float(sys.argv[2])
while time.monotonic() < deadline:
    for n, p in pubs.items():
        p.publish(fill_rclpy(getattr(dps_msgs.msg, n), SAMPLES[n]))
    rclpy.spin_once(node, timeout_sec=0.05)
node.destroy_node()
rclpy.shutdown()
"""


def test_each_type_crosses_processes():
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    domain = fresh_domain()
    tests_dir = str(__import__("pathlib").Path(__file__).parent)
    proc = start(python_cmd("-c", PUBLISHER, tests_dir, "20"), domain)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    received = {}
    try:
        node = rclpy.create_node("sample_listener", context=context)
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        for name in TYPES:
            node.create_subscription(_cls(name), "sample/" + name,
                                     lambda m, n=name: received.setdefault(n, m), qos)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 20
        while len(received) < len(TYPES) and time.monotonic() < deadline and proc.poll() is None:
            executor.spin_once(timeout_sec=0.1)
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
        proc.kill()
        _, err = proc.communicate(timeout=10)
    assert sorted(received) == TYPES, (f"missing {set(TYPES) - set(received)}; "
                                       f"publisher stderr: {err[-500:]}")
    for name in TYPES:
        _assert_fields(received[name], SAMPLES[name])
