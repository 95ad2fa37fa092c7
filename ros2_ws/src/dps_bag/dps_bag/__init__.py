"""rosbag2 (Jazzy, MCAP storage) bags of the DPS suite, no rclpy.

    metadata  metadata.yaml (version 9): QoS dicts, building, reading and locating it, the
              completeness check of MCAP files, reindex
    writer    BagWriter (log-time ordered files, non-overlapping splits), message
              definitions, type hashes
    reader    open_bag, read_raw, read_bag, read_topic_arrays, arrays_from_messages,
              bag_summary, message_counts, verify
    salvage   the complete chunks of a cut MCAP file into a valid file
    reindex   metadata.yaml rebuilt from the files (cut ones salvaged first)
    cli       the reindex and baginfo commands

Every problem raises BagError (a ValueError) with a one-line message.
"""
from dps_bag.metadata import METADATA, BagError, one_line, qos_dict
from dps_bag.reader import (
                                  arrays_from_messages,
                                  bag_summary,
                                  message_counts,
                                  open_bag,
                                  read_bag,
                                  read_raw,
                                  read_topic_arrays,
                                  resolve_topic,
                                  verify,
)
from dps_bag.reindex import reindex
from dps_bag.writer import BagWriter, check_output_dir, message_definition, type_hash

__all__ = ["METADATA", "BagError", "BagWriter", "arrays_from_messages", "bag_summary",
           "check_output_dir", "message_counts", "message_definition", "one_line", "open_bag",
           "qos_dict", "read_bag", "read_raw", "read_topic_arrays", "reindex", "resolve_topic",
           "type_hash", "verify"]
