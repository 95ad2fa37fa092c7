"""Salvage a cut MCAP file: every complete chunk into a valid file (no rclpy).

A recorder killed mid-split (SIGKILL, a full disk) leaves its open file without summary and
footer; its data section still holds every chunk written before the cut, each with its CRC.
``salvage(path)`` reads the file record by record (the mcap library's stream reader) up to
the cut, keeps the schemas, channels and messages of every complete, CRC-valid chunk (and
any unchunked record before the cut), writes them into a complete MCAP file (zstd chunks,
the rosbag2 metadata record BagWriter writes, with the custom data the recorder stored at
the file's start) and moves the cut file aside as ``<name>.mcap.cut`` (kept, never deleted).
What it returns says what was kept: messages, their first and last log time, chunks, and
the bytes after the last complete record (the cut chunk, lost).
"""
import os
from pathlib import Path

import yaml
from dps_common import yamlio

from dps_bag.metadata import BagError, bag_metadata, file_entry, topic_entry

__all__ = ["CUT_SUFFIX", "RECORDING", "salvage", "describe"]

CUT_SUFFIX = ".cut"
#: name of the MCAP metadata record BagWriter writes at the start of each file
RECORDING = "dps_recording"


def _read(path):
    """(header, schemas, channels, messages, metadata, chunks, kept_bytes) up to the cut."""
    from mcap.records import Channel, Chunk, Header, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader, breakup_chunk
    header, schemas, channels, messages, meta = None, {}, {}, [], {}
    chunks, kept = 0, 8

    def take(records):
        for r in records:
            if isinstance(r, Schema):
                schemas[r.id] = r
            elif isinstance(r, Channel):
                channels[r.id] = r
            elif isinstance(r, Message):
                messages.append(r)

    with open(path, "rb") as handle:
        reader = StreamReader(handle, skip_magic=False, emit_chunks=True,
                              validate_crcs=True)
        try:
            for record in reader.records:
                if isinstance(record, Header):
                    header = record
                elif isinstance(record, Chunk):
                    take(breakup_chunk(record, validate_crc=True))
                    chunks += 1
                elif isinstance(record, Metadata):
                    meta[record.name] = dict(record.metadata)
                else:
                    take([record])
                kept = handle.tell()
        except Exception:  # noqa: BLE001 - the cut (or a corrupt record): stop there
            pass
    return header, schemas, channels, messages, meta, chunks, kept


def _custom_data(meta):
    for name, key in (("rosbag2", "serialized_metadata"), (RECORDING, "custom_data")):
        text = meta.get(name, {}).get(key)
        if text:
            data = yaml.safe_load(text) or {}
            return data.get("custom_data", data) if name == "rosbag2" else data
    return None


def salvage(path):
    """Rewrite the complete chunks of the cut file ``path`` (see the module docstring).

    Returns {"file", "cut_file", "messages", "first_ns", "last_ns", "chunks",
    "lost_bytes"}; BagError (one line) when not even one message can be kept (the file is
    then left as it was).
    """
    from mcap.writer import CompressionType, Writer
    path = Path(path)
    size = path.stat().st_size
    header, schemas, channels, messages, meta, chunks, kept = _read(path)
    if header is None or not messages:
        raise BagError(f"{path}: cut before its first complete chunk; nothing to salvage")
    cut = path.with_name(path.name + CUT_SUFFIX)
    os.replace(path, cut)
    counts = {cid: 0 for cid in channels}
    with open(path, "xb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile=header.profile, library=header.library)
        sid = {old: writer.register_schema(s.name, s.encoding, s.data)
               for old, s in schemas.items()}
        cid = {old: writer.register_channel(c.topic, c.message_encoding,
                                            sid.get(c.schema_id, 0), c.metadata)
               for old, c in channels.items()}
        for m in messages:
            writer.add_message(cid[m.channel_id], m.log_time, m.data, m.publish_time,
                               m.sequence)
            counts[m.channel_id] += 1
        first = min(m.log_time for m in messages)
        last = max(m.log_time for m in messages)
        entry = file_entry(path.name, first, last, len(messages))
        topics = [topic_entry(c.topic, schemas[c.schema_id].name if c.schema_id in schemas
                              else "", yaml.safe_load(c.metadata.get(
                                  "offered_qos_profiles", "")) or [],
                              c.metadata.get("topic_type_hash", ""), counts[old])
                  for old, c in channels.items()]
        info = bag_metadata([entry], topics, _custom_data(meta))
        writer.add_metadata("rosbag2", {"serialized_metadata": yamlio.dump(info)})
        writer.finish()
        stream.flush()
        os.fsync(stream.fileno())
    return {"file": path.name, "cut_file": cut.name, "messages": len(messages),
            "first_ns": first, "last_ns": last, "chunks": chunks,
            "lost_bytes": int(size - kept)}


def describe(report):
    """One line saying what ``salvage`` kept."""
    return (f"salvaged {report['file']}: kept {report['messages']} messages, "
            f"{(report['last_ns'] - report['first_ns']) * 1e-9:.3f} s, from "
            f"{report['chunks']} complete chunk(s); dropped the cut tail "
            f"({report['lost_bytes']} bytes); the cut file is kept as {report['cut_file']}")
