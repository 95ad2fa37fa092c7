"""Recorder throughput: how many messages/s recorder_node writes, and whether it loses any.

    python bench/bench_recorder.py [--seconds 5] [--flood 5000] [--rates 10,100]

Scenarios (each with a fresh recorder_node and bag, own ROS_DOMAIN_ID, loopback only):
  rate x<k>  the eight loop topics (state, tau, reference, controller/status,
             environment/force, odom, tau_wrench, /clock) each at k times the nominal 10 Hz
             for --seconds s, paced on the wall clock;
  flood      --flood messages on each of the eight topics, published as fast as one Python
             publisher can (pre-serialized bytes, round robin), like a lockstep run that is
             limited only by the loop itself.
For each: messages published, recorded (read back from the bag), lost, the publisher's rate
and the recorder's sustained rate (recorded / receive-time span in the bag). Prints a table
and one line 'BENCH_JSON {...}'. Exit 1 when a paced run lost a message or the recorder
failed (flood loss is reported, not failed).
"""
import argparse
import json
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from dps_common.domain import claimed_domains, ros_env

REPO = Path(__file__).resolve().parents[1]
RECORDER = REPO / "ros2_ws" / "install" / "dps_tools" / "lib" / "dps_tools" / "recorder_node"
LOOP_TOPICS = ["state", "tau", "reference", "controller/status", "environment/force", "odom",
               "tau_wrench", "/clock"]

PUBLISHER = r"""
import json, sys, time
import rclpy
from rclpy.duration import Duration
from rclpy.serialization import serialize_message
from dps_common.topics import SUITE_TOPICS, message_class, stamp_from_seconds
spec = json.loads(sys.argv[1])
rclpy.init()
node = rclpy.create_node("bench_publisher")
pubs, data = [], []
for topic in spec["topics"]:
    typ, qos = SUITE_TOPICS[topic]
    cls = message_class(typ)
    pubs.append(node.create_publisher(cls, topic, qos()))
    msg = cls()
    if hasattr(msg, "header"):
        stamp_from_seconds(msg.header.stamp, 12.3)
        msg.header.frame_id = "odom_ned"
    data.append(bytes(serialize_message(msg)))
deadline = time.monotonic() + 30
while time.monotonic() < deadline and not all(p.get_subscription_count() for p in pubs):
    time.sleep(0.02)
time.sleep(0.5)   # the writers matched the reader; let the reader match the writers as well
n, rate = spec["count"], spec["rate"]
pairs = list(zip(pubs, data))
t0 = time.monotonic()
for i in range(n):
    if rate:
        while (d := t0 + i / rate - time.monotonic()) > 0:
            time.sleep(d)
    for p, d in pairs:
        p.publish(d)
elapsed = time.monotonic() - t0
for p in pubs:
    p.wait_for_all_acked(Duration(seconds=10))
print("RESULT " + json.dumps({"published": n * len(pubs), "elapsed": elapsed}), flush=True)
node.destroy_node()
rclpy.shutdown()
"""


def wait_line(proc, text, timeout, sink):
    """Wait up to `timeout` s for a line of `proc` containing `text`; return whether it came.

    Every line of its stdout and stderr is collected into `sink`.
    """
    def pump(stream):
        for line in stream:
            sink.append(line)
    for stream in (proc.stdout, proc.stderr):
        threading.Thread(target=pump, args=(stream,), daemon=True).start()
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if any(text in line for line in sink):
            return True
        time.sleep(0.02)
    return any(text in line for line in sink)


def scenario(name, domain, workdir, count, rate):
    """Record `count` messages per loop topic at `rate` Hz (0: flood) with a fresh recorder.

    Returns the row of the table: messages published, recorded and lost, the publisher's
    and the recorder's rates (msg/s), the span (s), the bag size (MB) and the recorder's
    exit code.
    """
    from dps_bag import bag_summary
    bag = Path(workdir) / name.replace(" ", "_")
    env = ros_env(domain)
    rec = subprocess.Popen([str(RECORDER), "--ros-args", "-p", f"output:={bag}"], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    try:
        if not wait_line(rec, "recorder ready", 30, lines):
            raise SystemExit(f"bench_recorder: recorder did not start: {''.join(lines)[-500:]}")
        spec = json.dumps({"topics": LOOP_TOPICS, "count": count, "rate": rate})
        pub = subprocess.run([sys.executable, "-c", PUBLISHER, spec], env=env,
                             capture_output=True, text=True, timeout=600)
        if pub.returncode != 0:
            raise SystemExit(f"bench_recorder: publisher failed: {pub.stderr[-500:]}")
        result = json.loads(next(line for line in pub.stdout.splitlines()
                                 if line.startswith("RESULT "))[7:])
    finally:
        if rec.poll() is None:
            rec.send_signal(signal.SIGINT)
        try:
            rec.wait(timeout=60)
        except subprocess.TimeoutExpired:
            rec.kill()
            rec.wait()
    summary = bag_summary(bag)
    recorded = summary["message_count"]
    span = summary["duration_s"]
    published = result["published"]
    return {
        "scenario": name, "published": published, "recorded": recorded,
        "lost": published - recorded,
        "publish_rate_msgs_s": published / result["elapsed"] if result["elapsed"] else 0.0,
        "record_rate_msgs_s": recorded / span if span > 0 else 0.0,
        "seconds": span, "bag_mb": sum((bag / f).stat().st_size for f in summary["files"]) / 1e6,
        "recorder_exit": rec.returncode,
    }


def main(argv=None):
    """Run the rate and flood scenarios, print the table; return 1 on a paced loss."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="length of the rate runs")
    parser.add_argument("--flood", type=int, default=5000, help="messages per topic, flood run")
    parser.add_argument("--rates", default="10,100,300", help="multiples of the nominal 10 Hz")
    args = parser.parse_args(argv)
    if not RECORDER.exists():
        raise SystemExit(f"bench_recorder: {RECORDER} not installed (run scripts/setup.sh)")
    results = []
    pick = claimed_domains()
    with tempfile.TemporaryDirectory(prefix="bench_recorder_") as workdir:
        for factor in [float(x) for x in args.rates.split(",") if x.strip()]:
            hz = 10.0 * factor
            results.append(scenario(f"rate x{factor:g} ({hz:g} Hz/topic)", next(pick), workdir,
                                    int(round(hz * args.seconds)), hz))
        if args.flood > 0:
            results.append(scenario("flood", next(pick), workdir, args.flood, 0))
    header = (f"{'scenario':<26}{'published':>10}{'recorded':>10}{'lost':>8}"
              f"{'pub msg/s':>11}{'rec msg/s':>11}{'span s':>8}{'bag MB':>8}")
    print(header)
    print("-" * len(header))
    for r in results:
        print(f"{r['scenario']:<26}{r['published']:>10}{r['recorded']:>10}{r['lost']:>8}"
              f"{r['publish_rate_msgs_s']:>11.0f}{r['record_rate_msgs_s']:>11.0f}"
              f"{r['seconds']:>8.2f}{r['bag_mb']:>8.2f}")
    print("BENCH_JSON " + json.dumps({"bench": "recorder", "topics": len(LOOP_TOPICS),
                                      "results": results}))
    # the flood run measures capacity, so loss there is a result, not a failure
    paced_ok = all(r["lost"] == 0 for r in results if r["scenario"] != "flood")
    return 0 if paced_ok and all(r["recorder_exit"] == 0 for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
