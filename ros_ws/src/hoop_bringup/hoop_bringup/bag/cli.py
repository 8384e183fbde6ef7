"""``hoop-bag``: inspect and recover rosbag2 MCAP bags.

    hoop-bag info BAG                       like ``ros2 bag info``, plus per-topic rates
    hoop-bag recover BAG_OR_MCAP [--out DIR] rebuild a cut-off bag (like ``ros2 bag reindex``)

Exit status: 0 on success, 2 on a usage error or a missing, unreadable or corrupt bag.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from datetime import UTC, datetime
from typing import Any

from hoop_bringup.bag.errors import BagError
from hoop_bringup.bag.reader import bag_info
from hoop_bringup.bag.recover import recover

EXIT_ERROR = 2
_NS_PER_S = 1_000_000_000
_LABEL_WIDTH = 19


def format_size(size_bytes: int) -> str:
    """Human-readable binary size (``4.7 KiB``)."""
    if size_bytes < 1024:
        return f"{size_bytes} B"
    value = size_bytes / 1024
    for unit in ("KiB", "MiB"):
        if value < 1024:
            return f"{value:.1f} {unit}"
        value /= 1024
    return f"{value:.1f} GiB"


def format_time(time_ns: int) -> str:
    """``Jan  1 1970 00:00:10.000000000 (10.000000000)``, in UTC."""
    sec, nsec = divmod(time_ns, _NS_PER_S)
    stamp = datetime.fromtimestamp(sec, tz=UTC)
    return f"{stamp:%b} {stamp.day:2d} {stamp:%Y %H:%M:%S}.{nsec:09d} ({sec}.{nsec:09d})"


def format_info(info: dict[str, Any]) -> str:
    """The text of ``hoop-bag info`` for a bag_info() result."""

    def line(label: str, value: object) -> str:
        return f"{label + ':':<{_LABEL_WIDTH}}{value}"

    sec, nsec = divmod(info["duration_ns"], _NS_PER_S)
    lines = [
        line("Files", ", ".join(f["path"] for f in info["files"])),
        line("Bag size", format_size(info["size_bytes"])),
        line("Storage id", info["storage_identifier"]),
        line("ROS Distro", info["ros_distro"] or "unknown"),
        line("Duration", f"{sec}.{nsec:09d}s"),
        line("Start", format_time(info["start_ns"])),
        line("End", format_time(info["end_ns"])),
        line("Messages", info["message_count"]),
    ]
    topics = [
        f"Topic: {t['name']} | Type: {t['type']} | Count: {t['count']} | "
        f"Rate: {t['rate_hz']:.1f} Hz | Serialization Format: {t['serialization_format']}"
        for t in info["topics"]
    ]
    lines.append(line("Topic information", topics[0] if topics else ""))
    lines.extend(" " * _LABEL_WIDTH + text for text in topics[1:])
    return "\n".join(lines)


def _info(args: argparse.Namespace) -> None:
    print(format_info(bag_info(args.bag)))


def _recover(args: argparse.Namespace) -> None:
    result = recover(args.bag, args.out)
    print(f"Recovered {result.message_count} messages into {result.bag_dir}")
    print(
        f"Read {format_size(result.read_bytes)} of {format_size(result.source_bytes)}; "
        + ("the source was complete" if result.complete else f"stopped at: {result.stop_reason}")
    )
    for topic, count in sorted(result.message_counts.items()):
        print(f"  {topic}: {count}")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of hoop-bag."""
    parser = argparse.ArgumentParser(prog="hoop-bag", description=__doc__.split("\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    info = commands.add_parser("info", help="summarize a bag (like ros2 bag info)")
    info.add_argument("bag", help="bag directory or .mcap file")
    info.set_defaults(run=_info)
    rec = commands.add_parser("recover", help="rebuild a cut-off bag with a full summary")
    rec.add_argument("bag", help="bag directory or .mcap file")
    rec.add_argument("--out", help="output bag directory (default: <bag>_recovered beside it)")
    rec.set_defaults(run=_recover)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of hoop-bag; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        args.run(args)
    except BagError as exc:
        print(f"hoop-bag: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    return 0


if __name__ == "__main__":
    sys.exit(main())
