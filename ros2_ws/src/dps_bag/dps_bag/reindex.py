"""reindex: rebuild a bag's metadata.yaml from its .mcap files, salvaging cut ones (no rclpy).

Like ``ros2 bag reindex`` plus ``mcap recover``: for a bag a SIGKILL or a full disk left
without metadata.yaml, or with one that lags its files. A cut file (the split open at the
crash) is first salvaged (dps_bag.salvage: its complete chunks into a valid file, the cut
one kept beside it as ``.mcap.cut``); a file with not one complete chunk is left out and
left on disk. custom_data comes from the files' embedded rosbag2 metadata.
"""
from pathlib import Path

import yaml
from mcap.reader import make_reader

from dps_bag.metadata import (
    BagError,
    bag_metadata,
    check_mcap_file,
    complete_mcap_files,
    file_entry,
    topic_entry,
    write_metadata,
)
from dps_bag.salvage import salvage

__all__ = ["reindex"]


def _embedded_custom_data(path):
    """custom_data from the 'rosbag2' metadata record BagWriter stores in every file."""
    try:
        with open(path, "rb") as handle:
            records = list(make_reader(handle).iter_metadata())
        for record in records:
            if record.name == "rosbag2":
                info = yaml.safe_load(record.metadata.get("serialized_metadata", "")) or {}
                return info.get("custom_data") or None
    except Exception:  # noqa: BLE001 - a file without it (another writer): none
        return None
    return None


def _summaries(files):
    """(topics, counts, file entries, custom_data) of complete files."""
    topics, counts, entries, custom, index = [], [], [], None, {}
    for f in files:
        summary = check_mcap_file(f)
        stats = summary.statistics if summary else None
        for cid, channel in sorted(summary.channels.items()):
            if channel.topic not in index:
                schema = summary.schemas.get(channel.schema_id)
                qos = yaml.safe_load(channel.metadata.get("offered_qos_profiles", "")) or []
                index[channel.topic] = len(topics)
                topics.append((channel.topic, schema.name if schema else "", qos,
                               channel.metadata.get("topic_type_hash", "")))
                counts.append(0)
            if stats:
                counts[index[channel.topic]] += stats.channel_message_counts.get(cid, 0)
        n = stats.message_count if stats else 0
        entries.append(file_entry(f.name, stats.message_start_time if n else 0,
                                  stats.message_end_time if n else 0, n))
        custom = _embedded_custom_data(f) or custom
    return topics, counts, entries, custom


def reindex(path):
    """Salvage the cut .mcap files of a bag directory, then rewrite its metadata.yaml.

    Returns (rosbag2_bagfile_information dict, [names of files left out], [salvage
    reports: dps_bag.salvage.salvage's dicts]).
    """
    path = Path(path)
    if not path.is_dir():
        raise BagError(f"bag not found: {path}" if not path.exists()
                       else f"not a bag directory: {path}")
    _, bad = complete_mcap_files(path)
    reports, left = [], []
    for f, reason in bad:
        try:
            reports.append(salvage(f))
        except BagError:
            left.append(f.name)
    files, _ = complete_mcap_files(path)
    if not files:
        what = "only incomplete" if bad else "no"
        raise BagError(f"not a bag: {path} has {what} .mcap files (no complete chunk to "
                       f"salvage); nothing to index")
    topics, counts, entries, custom = _summaries(files)
    custom = dict(custom or {})
    custom["reindexed_by"] = "dps_tools reindex"
    info = bag_metadata(entries, [topic_entry(*t, counts[i]) for i, t in enumerate(topics)],
                        custom)
    write_metadata(path, info)
    return info, left, reports
