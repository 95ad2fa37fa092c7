"""The bag commands: reindex and baginfo (like `ros2 bag reindex` / `ros2 bag info`).

    reindex BAG              rebuild BAG/metadata.yaml from its .mcap files (a bag that a
                             crash or SIGKILL left without one, or with one that misses the
                             last splits); a cut file is salvaged first (every complete
                             chunk kept, the cut file kept as .mcap.cut)
    baginfo BAG [--verify]   files, duration, start/end, message counts per topic from
                             metadata.yaml; --verify also reads every message of every file
                             in file order and checks the counts against metadata.yaml and
                             the MCAP statistics, that each file is in log-time order and
                             that the splits do not overlap (exit 1 if not)

Bad input (missing path, not a bag, truncated file, unknown option) prints one line and
exits 2.
"""
import sys
from datetime import datetime, timezone
from pathlib import Path

from dps_common.cli import UsageError

from dps_bag.cli_args import baginfo_parser, reindex_parser
from dps_bag.metadata import BagError, locate, one_line
from dps_bag.reader import bag_summary, verify
from dps_bag.reindex import reindex
from dps_bag.salvage import describe


def _run(name, body, argv):
    try:
        return body(argv)
    except (UsageError, BagError, OSError) as exc:
        print(f"{name}: {one_line(exc)}", file=sys.stderr)
        return 2


# --------------------------------------------------------------------------------------------
# reindex
# --------------------------------------------------------------------------------------------
def _reindex(argv):
    args = reindex_parser().parse_args(argv)
    info, skipped, salvaged = reindex(args.bag)
    path = Path(args.bag) / "metadata.yaml"
    for report in salvaged:
        print(f"reindex: {describe(report)}")
    print(f"reindex: wrote {path}: {info['message_count']} messages in "
          f"{len(info['files'])} file(s), {info['duration']['nanoseconds'] * 1e-9:.3f} s")
    if skipped:
        print(f"reindex: left out incomplete file(s) with no complete chunk (kept on "
              f"disk): {', '.join(skipped)}")
    return 0


def reindex_main(argv=None):
    """Entry point of `reindex BAG`."""
    return _run("reindex", _reindex, sys.argv[1:] if argv is None else argv)


# --------------------------------------------------------------------------------------------
# baginfo
# --------------------------------------------------------------------------------------------
def _time(ns):
    stamp = datetime.fromtimestamp(ns // 1_000_000_000, tz=timezone.utc)
    return f"{stamp:%b %d %Y %H:%M:%S}.{ns % 1_000_000_000:09d} UTC ({ns})"


def _size(nbytes):
    if nbytes < 1024:
        return f"{nbytes} B"
    for unit in ("KiB", "MiB", "GiB"):
        nbytes /= 1024.0
        if nbytes < 1024 or unit == "GiB":
            return f"{nbytes:.1f} {unit}"


def info_lines(path):
    """Return the lines `baginfo` prints for a bag (without --verify)."""
    summary = bag_summary(path)
    kind, where, meta = locate(path)
    files = [Path(where) / f for f in summary["files"]] if kind == "dir" else [Path(where)]
    width = 19
    lines = []

    def row(label, values):
        values = list(values) or [""]
        lines.append(f"{label + ':':<{width}}{values[0]}")
        lines.extend(" " * width + v for v in values[1:])

    row("Files", summary["files"])
    row("Bag size", [_size(sum(f.stat().st_size for f in files))])
    row("Storage id", ["mcap"])
    row("ROS Distro", [meta.get("ros_distro", "") if meta else ""])
    row("Duration", [f"{summary['duration_s']:.9f}s"])
    row("Start", [_time(summary["start_ns"])])
    row("End", [_time(summary["end_ns"])])
    row("Messages", [str(summary["message_count"])])
    row("Topic information",
        [f"Topic: {t} | Type: {v['type']} | Count: {v['count']} | Serialization Format: cdr"
         for t, v in summary["topics"].items()])
    if meta and meta.get("custom_data"):
        row("Custom data", [", ".join(f"{k}={v}" for k, v in meta["custom_data"].items())])
    if summary["incomplete_files"]:
        row("Not in metadata", [f"{name} (incomplete split; reindex leaves it out)"
                                for name in summary["incomplete_files"]])
    return lines


def _baginfo(argv):
    args = baginfo_parser().parse_args(argv)
    for line in info_lines(args.bag):
        print(line)
    if not args.verify:
        return 0
    report = verify(args.bag)
    n = sum(report["counts"].values())
    if report["problems"]:
        print(f"Verification FAILED ({n} messages read):")
        for problem in report["problems"]:
            print(f"  {problem}")
        return 1
    print(f"Verified: {n} messages read in file order from {len(report['files'])} file(s); "
          f"counts equal metadata.yaml and the MCAP statistics; every file in log-time "
          f"order; splits do not overlap")
    return 0


def baginfo_main(argv=None):
    """Entry point of `baginfo BAG [--verify]`."""
    return _run("baginfo", _baginfo, sys.argv[1:] if argv is None else argv)
