"""Reading rosbag2 MCAP bags: messages (raw or deserialized) and a summary (bag_info).

A path is a bag directory (``metadata.yaml`` names its file; without it, the one ``.mcap``
file in it) or an ``.mcap`` file. Messages come in log-time order, from the file's summary
(chunk indexes); a file without one (a killed recorder) is refused with a BagError that
points to ``hoop-bag recover``.
"""

from __future__ import annotations

import io
import math
import struct
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NamedTuple

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import MessageIndex
from mcap.summary import Summary
from rclpy.serialization import deserialize_message

from hoop_bringup.bag import metadata, qos
from hoop_bringup.bag.errors import BagError, describe
from hoop_bringup.bag.typesupport import message_class

_RECORD_PREFIX = 1 + 8  # opcode, record length
_NS_PER_S = 1e9


class RawMessage(NamedTuple):
    """One message as stored: CDR bytes and the MCAP times."""

    topic: str
    type_name: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int
    sequence: int


class BagMessage(NamedTuple):
    """One deserialized message."""

    topic: str
    type_name: str
    message: Any
    log_time_ns: int


def resolve_mcap(path: str | Path) -> Path:
    """The MCAP file of a bag directory or file path; raises BagError if there is none."""
    path = Path(path)
    if path.is_file():
        return path
    if not path.is_dir():
        raise BagError(f"{path}: no such bag directory or MCAP file")
    if (path / metadata.METADATA_FILE).is_file():
        files = metadata.read_metadata_yaml(path).get("relative_file_paths") or []
        if len(files) != 1:
            raise BagError(f"{path}: bags of {len(files)} files are not supported (need 1)")
        mcap_path = path / files[0]
        if not mcap_path.is_file():
            raise BagError(f"{path}: metadata.yaml names {files[0]}, which does not exist")
        return mcap_path
    candidates = sorted(path.glob("*.mcap"))
    if len(candidates) != 1:
        raise BagError(f"{path}: expected one .mcap file, found {len(candidates)}")
    return candidates[0]


@contextmanager
def _open(path: str | Path) -> Iterator[tuple[Path, io.BufferedReader, SeekingReader, Summary]]:
    """Open a bag's MCAP file and read its summary, mapping every failure to BagError."""
    mcap_path = resolve_mcap(path)
    with mcap_path.open("rb") as stream:
        try:
            reader = SeekingReader(stream)
            summary = reader.get_summary()
        except (McapError, struct.error, ValueError, OSError) as exc:
            raise BagError(
                f"{mcap_path}: not a complete MCAP file ({describe(exc)}); if it was cut off "
                f"(a killed recorder), run `hoop-bag recover {path}`"
            ) from None
        if summary is None or summary.statistics is None:
            raise BagError(
                f"{mcap_path}: the MCAP file has no summary; run `hoop-bag recover {path}`"
            )
        yield mcap_path, stream, reader, summary


def iter_raw(path: str | Path, topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
    """The stored messages of a bag, in log-time order, optionally only of some topics."""
    with _open(path) as (mcap_path, _, reader, _summary):
        try:
            for schema, channel, message in reader.iter_messages(
                topics=None if topics is None else list(topics)
            ):
                yield RawMessage(
                    channel.topic,
                    schema.name if schema is not None else "",
                    message.data,
                    message.log_time,
                    message.publish_time,
                    message.sequence,
                )
        except (McapError, struct.error, ValueError) as exc:
            raise BagError(f"{mcap_path}: corrupt data ({describe(exc)})") from None


def iter_messages(path: str | Path, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
    """Like iter_raw, with each message deserialized into its rclpy message class."""
    for raw in iter_raw(path, topics):
        message = deserialize_message(raw.data, message_class(raw.type_name))
        yield BagMessage(raw.topic, raw.type_name, message, raw.log_time_ns)


def _index_times(stream: io.BufferedReader, offset: int) -> list[int]:
    """Log times of one MessageIndex record."""
    stream.seek(offset + _RECORD_PREFIX)
    return [log_time for log_time, _ in MessageIndex.read(ReadDataStream(stream)).records]


def _channel_time_range(
    stream: io.BufferedReader, summary: Summary, channel_id: int
) -> tuple[int, int] | None:
    """Exact first and last log time of a channel from its message indexes, if it has any.

    Only the chunks that can hold an extreme are read: in start-time (end-time) order, until
    a chunk starts after (ends before) the best time found.
    """
    chunks = [c for c in summary.chunk_indexes if channel_id in c.message_index_offsets]
    if not chunks:
        return None
    first = math.inf
    for chunk in sorted(chunks, key=lambda c: c.message_start_time):
        if chunk.message_start_time >= first:
            break
        first = min(first, *_index_times(stream, chunk.message_index_offsets[channel_id]))
    last = -math.inf
    for chunk in sorted(chunks, key=lambda c: c.message_end_time, reverse=True):
        if chunk.message_end_time <= last:
            break
        last = max(last, *_index_times(stream, chunk.message_index_offsets[channel_id]))
    return int(first), int(last)


def _rate_hz(count: int, first_ns: int, last_ns: int) -> float:
    """Mean rate over the topic's span: (count - 1) intervals; 0 for fewer than two messages."""
    if count < 2 or last_ns <= first_ns:
        return 0.0
    return (count - 1) * _NS_PER_S / (last_ns - first_ns)


def bag_info(path: str | Path) -> dict[str, Any]:
    """Summary of a bag: files, size, times (ns), message count, and per topic its type,
    serialization format, count, first/last log time, rate (Hz) and offered QoS.
    """
    with _open(path) as (mcap_path, stream, reader, summary):
        statistics = summary.statistics
        assert statistics is not None
        header = reader.get_header()
        records = [r.metadata for r in reader.iter_metadata() if r.name == "rosbag2"]
        distro = metadata.ros_distro_of(records[0]) if records else None
        topics = []
        for channel_id, channel in sorted(summary.channels.items(), key=lambda c: c[1].topic):
            count = statistics.channel_message_counts.get(channel_id, 0)
            span = _channel_time_range(stream, summary, channel_id) if count else None
            first, last = span if span is not None else (None, None)
            schema = summary.schemas.get(channel.schema_id)
            topics.append(
                {
                    "name": channel.topic,
                    "type": schema.name if schema is not None else "",
                    "serialization_format": channel.message_encoding,
                    "count": count,
                    "first_ns": first,
                    "last_ns": last,
                    "rate_hz": _rate_hz(count, first, last) if span is not None else 0.0,
                    "offered_qos_profiles": qos.load_profiles(
                        channel.metadata.get("offered_qos_profiles", "")
                    ),
                }
            )
        size = mcap_path.stat().st_size
        return {
            "path": str(mcap_path),
            "files": [{"path": mcap_path.name, "size_bytes": size}],
            "size_bytes": size,
            "storage_identifier": metadata.STORAGE_ID,
            "profile": header.profile,
            "library": header.library,
            "ros_distro": distro,
            "message_count": statistics.message_count,
            "start_ns": statistics.message_start_time,
            "end_ns": statistics.message_end_time,
            "duration_ns": statistics.message_end_time - statistics.message_start_time,
            "chunk_count": statistics.chunk_count,
            "topics": topics,
        }
