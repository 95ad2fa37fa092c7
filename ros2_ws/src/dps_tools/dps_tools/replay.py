"""replay: republish a recorded bag (rosbag2 directory or .mcap file) with its recorded timing.

    replay BAG [--rate R] [--clock] [--topics T ...] [--loop] [--start-offset S]
               [--wait-subscribers N] [--wait-timeout S] [--live [--port N]]

Messages are published as the recorded serialized bytes (no deserialization), in recorded
order, each due at (log_time - first) / rate after the start on the wall clock, with the
message class of the recorded type (dps_common.topics.message_class) and the recorded
offered QoS (the suite's when none was recorded), history KEEP_ALL: a slow subscriber slows
the replay rather than losing messages. ``--clock`` also publishes /clock with the recorded
log times; ``--wait-subscribers N`` waits (at most ``--wait-timeout`` s) for N subscribers
per publisher; ``--live`` also serves the replay to Foxglove with the 3D scene
(dps_tools.live_server; playback begins once a client has subscribed, the server stays up
after the end). At the end it waits (at most 30 s) until reliable subscribers have
acknowledged every message. Bad input: one line, exit 2; SIGINT/SIGTERM: exit 0. Every
option: docs/bags.md, docs/live.md.
"""
import faulthandler
import math
import signal
import sys
import time

from dps_bag import BagError, one_line, open_bag, resolve_topic
from dps_common.cli import UsageError, interrupt_on_signals
from dps_common.topics import SUITE_TOPICS, message_class, publisher_qos

from dps_tools.live_server import DEFAULT_PORT, LiveServer
from dps_tools.recorder_node import suite_key
from dps_tools.replay_args import build_parser

NAME = "replay"
ACK_TIMEOUT_S = 120.0   # longest wait at the end for subscribers to acknowledge everything


def parse_args(argv):
    """Parse the replay options (UsageError with one line for a bad value)."""
    args = build_parser().parse_args(argv)
    if args.port is not None and not args.live:
        raise UsageError("--port is an option of --live")
    if args.port is not None and not 0 <= args.port <= 65535:
        raise UsageError(f"--port {args.port}: must be in 0..65535")
    if not math.isfinite(args.rate) or args.rate <= 0:
        raise UsageError(f"--rate {args.rate:g}: must be a finite number > 0")
    if not math.isfinite(args.start_offset) or args.start_offset < 0:
        raise UsageError(f"--start-offset {args.start_offset:g}: must be >= 0 seconds")
    if args.wait_subscribers < 0:
        raise UsageError(f"--wait-subscribers {args.wait_subscribers}: must be >= 0")
    if not math.isfinite(args.wait_timeout) or args.wait_timeout < 0:
        raise UsageError(f"--wait-timeout {args.wait_timeout:g}: must be >= 0")
    return args


def _publisher_qos(topic, recorded):
    """QoSProfile for a replay publisher: recorded reliability/durability, suite depth."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosbags.interfaces import QosDurability, QosReliability


    key = suite_key(topic)
    suite = SUITE_TOPICS[key][1]() if key else None
    depth = suite.depth if suite is not None and suite.depth > 0 else 1000
    reliability = suite.reliability if suite else ReliabilityPolicy.RELIABLE
    durability = suite.durability if suite else DurabilityPolicy.VOLATILE
    if recorded:
        first = recorded[0]
        if first.reliability == QosReliability.BEST_EFFORT:
            reliability = ReliabilityPolicy.BEST_EFFORT
        elif first.reliability == QosReliability.RELIABLE:
            reliability = ReliabilityPolicy.RELIABLE
        if first.durability == QosDurability.TRANSIENT_LOCAL:
            durability = DurabilityPolicy.TRANSIENT_LOCAL
        elif first.durability == QosDurability.VOLATILE:
            durability = DurabilityPolicy.VOLATILE
    # KEEP_ALL: a reader that falls behind makes publish() wait (DDS flow control) instead
    # of the writer discarding samples the reader has not acknowledged yet.
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=depth, reliability=reliability,
                      durability=durability)


def _plan(args):
    """Open the bag and check the request.

    Returns (source, selected {topic: (type, qos list)}, first log time ns to replay).
    """
    source = open_bag(args.bag)
    try:
        conns = {}
        for conn in source.reader.connections:
            conns.setdefault(conn.topic, (conn.msgtype, list(conn.ext.offered_qos_profiles)))
        if args.topics:
            selected = {}
            for name in args.topics:
                topic = resolve_topic(conns, name)
                if topic is None:
                    raise UsageError(f"bag {args.bag} has no topic {name!r} "
                                     f"(has: {', '.join(sorted(conns)) or 'none'})")
                selected[topic] = conns[topic]
        else:
            selected = dict(conns)
        if args.clock:
            selected.pop("/clock", None)
        if not selected:
            raise UsageError(f"bag {args.bag}: nothing to replay")
        for topic, (msgtype, _) in selected.items():
            try:
                message_class(msgtype)
            except (ImportError, AttributeError, ValueError):
                raise UsageError(f"topic {topic}: message type {msgtype} is not installed"
                                 ) from None
        start_ns = source.reader.start_time
        end_ns = source.reader.end_time
        if source.reader.message_count == 0:
            raise UsageError(f"bag {args.bag} holds no messages")
        first = start_ns + int(round(args.start_offset * 1e9))
        if first >= end_ns:
            raise UsageError(f"--start-offset {args.start_offset:g} s is beyond the bag's "
                             f"duration ({(end_ns - start_ns) * 1e-9:.3f} s)")
        return source, selected, first
    except BaseException:
        source.close()
        raise


def _stamp(msg_time, ns):
    msg_time.sec, msg_time.nanosec = divmod(int(ns), 1_000_000_000)
    return msg_time


def _replay(args, argv_ros):
    import rclpy
    from rclpy.duration import Duration
    from rclpy.serialization import serialize_message
    from rclpy.signals import SignalHandlerOptions


    source, selected, first = _plan(args)
    rclpy.init(args=argv_ros, signal_handler_options=SignalHandlerOptions.NO)
    published = 0
    viewer = None
    try:
        node = rclpy.create_node("replay")
        pubs = {topic: node.create_publisher(message_class(msgtype), topic,
                                             _publisher_qos(topic, qos))
                for topic, (msgtype, qos) in selected.items()}
        clock_pub = clock_msg = None
        if args.clock:
            from rosgraph_msgs.msg import Clock
            clock_pub = node.create_publisher(Clock, "/clock", publisher_qos())
            clock_msg = Clock()
        waiting = list(pubs.values()) + ([clock_pub] if clock_pub else [])
        if args.wait_subscribers:
            deadline = time.monotonic() + args.wait_timeout
            while time.monotonic() < deadline and any(
                    p.get_subscription_count() < args.wait_subscribers for p in waiting):
                time.sleep(0.02)
            short = [p.topic_name for p in waiting
                     if p.get_subscription_count() < args.wait_subscribers]
            if short:
                print(f"{NAME}: warning: fewer than {args.wait_subscribers} subscriber(s) after "
                      f"{args.wait_timeout:g} s on {', '.join(short)}; publishing anyway",
                      file=sys.stderr, flush=True)
        if args.live:
            viewer = _open_viewer(args, selected, clock_pub is not None)
        print(f"{NAME}: {args.bag}: {len(pubs)} topic(s) from +{args.start_offset:g} s at rate "
              f"{args.rate:g}{' with /clock' if clock_pub else ''}"
              f"{' (loop)' if args.loop else ''}", flush=True)
        wanted = set(selected)
        while True:
            wall0 = time.monotonic()
            last_clock = None
            for topic, _, stamp, data in source.messages(wanted, start=first):
                due = wall0 + (stamp - first) * 1e-9 / args.rate
                while (delay := due - time.monotonic()) > 0:
                    time.sleep(min(delay, 0.1))
                if clock_pub is not None and stamp != last_clock:
                    _stamp(clock_msg.clock, stamp)
                    _publish(clock_pub, clock_msg)
                    last_clock = stamp
                    if viewer is not None:
                        viewer.forward("/clock", CLOCK_TYPE, serialize_message(clock_msg))
                _publish(pubs[topic], bytes(data))
                if viewer is not None:
                    viewer.forward(topic, selected[topic][0], data)
                published += 1
            if not args.loop:
                break
        # Reliable readers acknowledge on the writer's next heartbeat: wait for that (a
        # reader that matched late gets its repair then), in short slices so SIGINT/SIGTERM
        # still end the wait at once.
        deadline = time.monotonic() + ACK_TIMEOUT_S
        pending = list(waiting)
        while pending and time.monotonic() < deadline:
            pending = [p for p in pending if not p.wait_for_all_acked(Duration(seconds=0.05))]
        if viewer is not None:
            print(f"{NAME}: replay done; the live view stays up until Ctrl-C", flush=True)
            while True:
                time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    finally:
        # done: a signal arriving during the teardown must not turn into a traceback
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        print(f"{NAME}: published {published} message(s)", flush=True)
        if viewer is not None:
            forwarded = {t: n for t, n in viewer.forwarded.items() if n}
            print(f"{NAME}: live view forwarded {forwarded}", flush=True)
            viewer.close()
        source.close()
        try:
            rclpy.shutdown()
        except Exception:  # noqa: BLE001
            pass
    return 0


CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
LIVE_SETTLE_S = 1.0   # after a client's first subscription, time for its others (wall s)


def _open_viewer(args, selected, own_clock):
    """Start the live server, advertise the replay's topics, wait for a client's subscription."""
    port = DEFAULT_PORT if args.port is None else args.port
    try:
        viewer = LiveServer(port=port, name=f"DPS replay of {args.bag}", scene_mode="always")
    except Exception as exc:  # noqa: BLE001 - the SDK's error for a port it cannot bind
        raise UsageError(f"--port {port}: cannot serve on 127.0.0.1:{port}: "
                         f"{one_line(exc)}") from None
    for topic, (msgtype, _) in selected.items():
        viewer.advertise(topic, msgtype)
    if own_clock:
        viewer.advertise("/clock", CLOCK_TYPE)
    print(f"{NAME}: live view on ws://{viewer.host}:{viewer.port}: waiting for a client to "
          f"subscribe (Foxglove: Open connection -> Foxglove WebSocket)", flush=True)
    while not any(viewer.subscriptions.values()):
        time.sleep(0.05)
    time.sleep(LIVE_SETTLE_S)
    return viewer


class PublishError(RuntimeError):
    """The middleware kept refusing a message (exit code 1, one line)."""


PUBLISH_RETRY_S = 60.0   # a reliable write refused (slow reader, full history) is retried


def _publish(pub, msg):
    """Publish, retrying a write the middleware refused.

    Under KEEP_ALL flow control a reader that falls behind (a loaded machine) makes the
    write wait and then fail ("cannot publish data"); it is retried every 0.1 s for up to
    PUBLISH_RETRY_S, then the replay stops with one line naming the topic. A SIGINT/SIGTERM
    that interrupts a waiting write also makes it fail: the KeyboardInterrupt the signal
    raises right after ends the replay cleanly (the signals are never held: a write that
    waits for a reader must stay interruptible).
    """
    from rclpy._rclpy_pybind11 import RCLError
    give_up = time.monotonic() + PUBLISH_RETRY_S
    tries = 0
    while True:
        tries += 1
        try:
            pub.publish(msg)
            return
        except RCLError as exc:
            error = exc
        if time.monotonic() > give_up:
            raise PublishError(f"cannot publish on {pub.topic_name} ({tries} tries in "
                               f"{PUBLISH_RETRY_S:g} s): {one_line(error)}")
        time.sleep(0.1)


def main(argv=None):
    """Entry point of replay (exit 0; 2 with one line for bad input; 1 if publishing fails)."""
    argv = list(sys.argv if argv is None else argv)
    try:
        from rclpy.utilities import remove_ros_args
        own = remove_ros_args(argv)[1:]
    except ImportError:  # pragma: no cover
        own = argv[1:]
    interrupt_on_signals()   # also when started with SIGINT ignored (a background job)
    if hasattr(signal, "SIGUSR1"):      # `kill -USR1 PID`: every thread's stack to stderr
        faulthandler.register(signal.SIGUSR1, all_threads=True)
    try:
        args = parse_args(own)
        code = _replay(args, argv)
    except (UsageError, BagError) as exc:
        print(f"{NAME}: {one_line(exc)}", file=sys.stderr)
        code = 2
    except PublishError as exc:
        print(f"{NAME}: {exc}", file=sys.stderr)
        code = 1
    except KeyboardInterrupt:
        code = 0
    sys.exit(code)


if __name__ == "__main__":
    main()
