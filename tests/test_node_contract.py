"""SuiteNode.close(): a node waits for its readers' acknowledgments before its process ends.

Deterministic: the reader is a separate process the test stops with SIGSTOP (its DDS threads
included), so it cannot acknowledge until the test resumes it; nothing depends on how fast the
machine is. The writer is a SuiteNode with a counted publisher; the reader a plain rclpy node
with the default QoS (reliable, volatile, depth 10).
"""
import signal
import subprocess
import sys

import pytest
from rosutil import fresh_domain, require_ros, ros_env

N = 10

READER = """
import sys, time
import rclpy
from std_msgs.msg import UInt32
rclpy.init()
node = rclpy.create_node("ack_reader")
got = []
node.create_subscription(UInt32, "ack_topic", lambda m: got.append(m.data), 10)
print("ready", flush=True)
n = int(sys.argv[1])
deadline = time.monotonic() + 120
while len(got) < n and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.1)
print("received", got, flush=True)
"""

WRITER = """
import sys
import rclpy
from std_msgs.msg import UInt32
from dps_common import node as suite
suite.ACK_WAIT_S = float(sys.argv[2])
rclpy.init()
w = suite.SuiteNode("ack_writer")
pub = w.counted_publisher(UInt32, "ack_topic", 10)
while pub.get_subscription_count() < 1:
    rclpy.spin_once(w, timeout_sec=0.1)
print("matched", flush=True)
sys.stdin.readline()
for i in range(int(sys.argv[1])):
    pub.publish(UInt32(data=i))
print("closing", flush=True)
w.close()
print("closed", flush=True)
"""


def _start(tmp_path, name, text, *args, domain):
    script = tmp_path / f"{name}.py"
    script.write_text(text)
    return subprocess.Popen([sys.executable, str(script), *map(str, args)], env=ros_env(domain),
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _expect(proc, line):
    got = proc.stdout.readline().strip()
    if got != line:
        proc.kill()
        out, err = proc.communicate()
        pytest.fail(f"expected {line!r}, got {got!r}; stderr: {err[-2000:]}")


@pytest.fixture
def stopped_reader(tmp_path):
    """(start_writer(ack_wait_s), reader): a writer matched with a reader that is then stopped."""
    require_ros()
    domain = fresh_domain()
    procs = []

    def start_writer(ack_wait_s):
        reader = _start(tmp_path, "reader", READER, N, domain=domain)
        procs.append(reader)
        _expect(reader, "ready")
        writer = _start(tmp_path, "writer", WRITER, N, ack_wait_s, domain=domain)
        procs.append(writer)
        _expect(writer, "matched")
        reader.send_signal(signal.SIGSTOP)
        writer.stdin.write("go\n")
        writer.stdin.flush()
        _expect(writer, "closing")
        return writer, reader
    yield start_writer
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGCONT)
            p.kill()
        p.communicate()


def test_close_waits_until_the_stopped_reader_acknowledges(stopped_reader):
    writer, reader = stopped_reader(300.0)
    # the reader cannot acknowledge while stopped: a close() that did not wait for the
    # acknowledgments would let the writer end here
    with pytest.raises(subprocess.TimeoutExpired):
        writer.wait(timeout=2.0)
    reader.send_signal(signal.SIGCONT)
    out, err = writer.communicate(timeout=120)
    assert writer.returncode == 0, err[-2000:]
    assert out.strip() == "closed"
    assert "published: {'/ack_topic': 10}" in err
    r_out, r_err = reader.communicate(timeout=120)
    assert r_out.strip().splitlines()[-1] == f"received {list(range(N))}", r_err[-2000:]


def test_close_gives_up_after_ack_wait_and_still_logs_its_counts(stopped_reader):
    writer, reader = stopped_reader(1.0)
    # the reader stays stopped: the writer must end anyway once ACK_WAIT_S has passed
    out, err = writer.communicate(timeout=120)
    assert writer.returncode == 0, err[-2000:]
    assert out.strip() == "closed"
    assert "published: {'/ack_topic': 10}" in err
