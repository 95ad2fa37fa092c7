"""rosbag2 (Jazzy, version 9) bag directories: metadata.yaml, their MCAP files, reindex.

A bag is a directory <name>/ holding <name>_0.mcap, <name>_1.mcap, ... and metadata.yaml
(key rosbag2_bagfile_information). This module builds, writes, reads and locates that
metadata and checks that the MCAP files it names are complete (dps_bag.reindex rebuilds it
from the files). No rclpy.
"""
import os
import re
from pathlib import Path

import yaml
from dps_common import yamlio

METADATA = "metadata.yaml"
VERSION = 9
ROS_DISTRO = "jazzy"
INFINITE_NS = 2**63 - 1
MCAP_MAGIC = b"\x89MCAP0\r\n"


class BagError(ValueError):
    """A bag that cannot be read or written as asked (message: one line)."""


def one_line(text):
    """`text` (or an exception) as a single line (whitespace runs become one space)."""
    return " ".join(str(text).split())


# --------------------------------------------------------------------------------------------
# QoS in the rosbag2 version 9 form
# --------------------------------------------------------------------------------------------
def qos_dict(history="unknown", depth=0, reliability="reliable", durability="volatile",
             deadline_ns=INFINITE_NS, lifespan_ns=INFINITE_NS, liveliness="automatic",
             liveliness_lease_duration_ns=INFINITE_NS, avoid_ros_namespace_conventions=False):
    """One offered QoS profile as rosbag2 Jazzy (metadata version 9) writes it.

    Policies are lower-case rmw strings, durations {sec, nsec}. The defaults are what DDS
    discovery reports for a publisher (history unknown, depth 0, infinite durations).
    """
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
    """Return the YAML text of a profile list (MCAP channel metadata 'offered_qos_profiles')."""
    return yamlio.dump(list(profiles)) if profiles else ""


# --------------------------------------------------------------------------------------------
# Building and writing metadata.yaml
# --------------------------------------------------------------------------------------------
def topic_entry(name, msgtype, qos, type_hash, count):
    """One 'topics_with_message_count' entry."""
    return {"topic_metadata": {"name": name, "type": msgtype, "serialization_format": "cdr",
                               "offered_qos_profiles": list(qos),
                               "type_description_hash": type_hash},
            "message_count": int(count)}


def file_entry(name, first_ns, last_ns, count, opened_ns=0):
    """Make one 'files' entry: a file's first log time, span and message count.

    An empty file starts at `opened_ns`.
    """
    return {"path": name,
            "starting_time": {"nanoseconds_since_epoch": int(first_ns if count else opened_ns)},
            "duration": {"nanoseconds": int(last_ns - first_ns) if count else 0},
            "message_count": int(count)}


def bag_metadata(files, topics, custom_data=None):
    """Build the rosbag2_bagfile_information dict from file entries and topic entries.

    Key order as rosbag2 Jazzy writes it.
    """
    timed = [f for f in files if f["message_count"]]
    if timed:
        start = min(f["starting_time"]["nanoseconds_since_epoch"] for f in timed)
        end = max(f["starting_time"]["nanoseconds_since_epoch"] + f["duration"]["nanoseconds"]
                  for f in timed)
    else:
        start = files[0]["starting_time"]["nanoseconds_since_epoch"] if files else 0
        end = start
    return {
        "version": VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": end - start},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f["message_count"] for f in files),
        "topics_with_message_count": list(topics),
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f["path"] for f in files],
        "files": list(files),
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": ROS_DISTRO,
    }


def metadata_text(info):
    """metadata.yaml text of a rosbag2_bagfile_information dict (no YAML aliases)."""
    return yamlio.dump({"rosbag2_bagfile_information": info})


def write_metadata(directory, info):
    """Atomically (write, fsync, rename) replace <directory>/metadata.yaml."""
    path = Path(directory) / METADATA
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as handle:
        handle.write(metadata_text(info))
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(tmp, path)


# --------------------------------------------------------------------------------------------
# The MCAP files of a bag
# --------------------------------------------------------------------------------------------
def _split_key(path):
    match = re.search(r"_(\d+)\.mcap$", path.name)
    return (int(match.group(1)) if match else -1, path.name)


def mcap_files(directory):
    """Return the .mcap files of a directory in split order (<name>_0, <name>_1, ...)."""
    return sorted(Path(directory).glob("*.mcap"), key=_split_key)


def check_mcap_file(path, deep=False):
    """Return the MCAP summary of `path`; raise BagError naming the file unless it is complete.

    Complete: header, footer, summary; with deep=True every chunk is decompressed and
    CRC-checked too.
    """
    from mcap.reader import make_reader
    path = Path(path)
    try:
        size = path.stat().st_size
        with open(path, "rb") as handle:
            head = handle.read(8)
            if size >= 16:
                handle.seek(-8, os.SEEK_END)
            tail = handle.read(8)
            if head != MCAP_MAGIC:
                raise BagError(f"{path}: not an MCAP file (bad magic)")
            if size < 16 or tail != MCAP_MAGIC:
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


def complete_mcap_files(directory):
    """(complete files, [(incomplete file, reason)]) of a directory, in split order."""
    good, bad = [], []
    for f in mcap_files(directory):
        try:
            check_mcap_file(f)
            good.append(f)
        except BagError as exc:
            bad.append((f, str(exc)))
    return good, bad


# --------------------------------------------------------------------------------------------
# Reading and locating metadata
# --------------------------------------------------------------------------------------------
def load_metadata(directory):
    """Load the rosbag2_bagfile_information dict of <directory>/metadata.yaml.

    BagError if it is unreadable or not rosbag2 metadata.
    """
    path = Path(directory) / METADATA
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


def locate(path):
    """Classify a bag path: ('dir', directory, metadata) or ('file', mcap file, None).

    BagError for a missing path, a file that is not .mcap, a directory without
    metadata.yaml (the message says to reindex it when it holds .mcap files) or one without
    any bag files.
    """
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
        return "dir", path, load_metadata(path)
    if mcap_files(path):
        raise BagError(f"{path}: no {METADATA} (recorder killed before its first split?); "
                       f"rebuild it from the complete .mcap files with: reindex {path}")
    raise BagError(f"not a bag: {path} has neither {METADATA} nor .mcap files")


def listed_files(directory, meta):
    """Return the files metadata.yaml names, as paths.

    BagError if one is missing or the storage is not mcap.
    """
    if meta.get("storage_identifier") != "mcap":
        raise BagError(f"{directory}: storage {meta.get('storage_identifier')!r} "
                       f"is not supported (mcap only)")
    files = []
    for rel in meta["relative_file_paths"]:
        candidate = Path(directory) / Path(rel).name
        if not candidate.is_file():
            raise BagError(f"{candidate}: listed in {Path(directory) / METADATA} but missing")
        files.append(candidate)
    return files


def storage_files(path):
    """Return the MCAP files to read for a bag path (directory or single file).

    Each is checked for completeness.
    """
    kind, where, meta = locate(path)
    files = listed_files(where, meta) if kind == "dir" else [where]
    for f in files:
        check_mcap_file(f)
    return files
