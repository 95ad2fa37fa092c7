"""foxglove_bag: a Foxglove-ready copy of a recorded bag, with the 3D scene (no rclpy).

    foxglove_bag BAG [--out DIR] [--thrusters FILE]

Writes DIR (default: ``<BAG>_foxglove`` beside the bag directory) as a rosbag2 bag with MCAP
storage (dps_bag.BagWriter): every message of BAG unchanged (topics, types, offered QoS, type
hashes, log times, custom_data) plus the scene topics of dps_tools.scene (/scene/transforms,
/scene/entities) built from its state, reference, path and thruster messages, each written
at the log time of the message it comes from. Every topic is CDR with its ros2msg schema:
rosbag2 plays a bag only when all its topics share one serialization format, so the scene is
not written as Foxglove's protobuf; `ros2 bag play` plays every topic whose type it has (it
skips the scene topics with a warning where foxglove_msgs is not installed), and Foxglove
draws the scene. ``--thrusters FILE``: the run's thruster layout (for the arrows; default the
Northern Clipper's). Bad input: one line, exit 2.
"""
import sys
from pathlib import Path

from dps_bag import BagError, BagWriter, check_output_dir, one_line, open_bag, qos_dict
from dps_bag.metadata import load_metadata, locate
from dps_common.cli import UsageError
from dps_common.thrusters import load_layout

from dps_tools import scene as scenelib
from dps_tools.live_args import foxglove_bag_parser

NAME = "foxglove_bag"
#: offered QoS recorded for the scene topics: the suite publishers' (reliable, transient local)
SCENE_QOS = [qos_dict(history="keep_last", depth=10000, reliability="reliable",
                      durability="transient_local")]


def parse_args(argv):
    """Parse the options (UsageError, one line)."""
    args = foxglove_bag_parser(NAME).parse_args(argv)
    kind, directory, _ = locate(args.bag)
    if kind != "dir":
        raise UsageError(f"{args.bag}: give the bag directory (with metadata.yaml)")
    args.bag = Path(directory)
    args.out = Path(args.out) if args.out else args.bag.with_name(args.bag.name + "_foxglove")
    check_output_dir(args.out)
    return args


def convert(bag, out, layout=None):
    """Write the copy (see the module docstring); return {topic: messages written}."""
    info = load_metadata(bag)
    builder = scenelib.SceneBuilder(layout=layout)
    writer = BagWriter(out, custom_data=info.get("custom_data") or {},
                       library="dps_tools foxglove_bag", store=scenelib.store())
    tids = {}
    for entry in info["topics_with_message_count"]:
        meta = entry["topic_metadata"]
        tids[meta["name"]] = writer.add_topic(meta["name"], meta["type"],
                                              meta.get("offered_qos_profiles") or [],
                                              meta.get("type_description_hash") or None)
    store = scenelib.store()
    for topic, msgtype in scenelib.SCENE_TYPES.items():
        tids[topic] = writer.add_topic(topic, msgtype, SCENE_QOS, store.hash_rihs01(msgtype),
                                       scenelib.definition(msgtype))
    counts = dict.fromkeys(tids, 0)
    try:
        with open_bag(bag) as source:
            for topic, _, log_time, data in source.messages():
                writer.write(tids[topic], log_time, bytes(data))
                counts[topic] += 1
                for scene_topic, payload, t in builder.feed(topic, data, log_time):
                    writer.write(tids[scene_topic], t, payload)
                    counts[scene_topic] += 1
    finally:
        writer.close()
    return counts, builder.warnings


def main(argv=None):
    """Entry point (scripts/foxglove_bag.sh)."""
    try:
        args = parse_args(sys.argv[1:] if argv is None else argv)
        layout = load_layout(args.thrusters) if args.thrusters else None
        counts, notes = convert(args.bag, args.out, layout)
    except (UsageError, BagError, OSError, ValueError) as exc:
        print(f"{NAME}: {one_line(exc)}", file=sys.stderr)
        return 2
    for note in notes:
        print(f"{NAME}: note: {note}")
    scene = {t: counts[t] for t in scenelib.SCENE_TYPES}
    print(f"{NAME}: wrote {args.out}: {sum(counts.values())} messages, scene {scene}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
