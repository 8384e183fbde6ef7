"""Recovery of a truncated MCAP bag (a killed recorder), like ``ros2 bag reindex``.

The file is read front to back with the mcap stream reader, without its summary; every
complete, CRC-valid chunk (and every top-level record) is kept, and reading stops at the
first record that is cut off or corrupt. What was read is written to a new bag directory
with a full summary and a fresh ``metadata.yaml``; schemas, channel QoS and type hashes,
log/publish times and sequence numbers are carried over unchanged.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

from mcap.exceptions import EndOfFile, McapError
from mcap.records import Channel, Chunk, Footer, McapRecord, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.well_known import SchemaEncoding
from mcap.writer import MCAP0_MAGIC

from hoop_bringup.bag import qos
from hoop_bringup.bag.errors import BagError, describe
from hoop_bringup.bag.reader import resolve_mcap
from hoop_bringup.bag.writer import BagWriter

RECOVERED_SUFFIX = "_recovered"


@dataclass
class RecoveryResult:
    """What recover() wrote: the new bag, its messages per topic, and how the source ended.

    complete: the source had its footer (nothing was cut off); read_bytes / source_bytes:
    how much of the source was usable; stop_reason: why reading stopped early ('' if not).
    """

    bag_dir: Path
    message_counts: dict[str, int] = field(default_factory=dict)
    complete: bool = False
    read_bytes: int = 0
    source_bytes: int = 0
    stop_reason: str = ""

    @property
    def message_count(self) -> int:
        """All recovered messages."""
        return sum(self.message_counts.values())


def default_output(path: str | Path) -> Path:
    """``<dir>_recovered`` beside a bag directory, ``<stem>_recovered`` beside an MCAP file."""
    path = Path(path)
    stem = path.name if path.is_dir() else path.with_suffix("").name
    return path.parent / f"{stem}{RECOVERED_SUFFIX}"


class _Salvage:
    """Reads the usable records of one MCAP stream and tracks where and why it stopped."""

    def __init__(self, stream: BinaryIO) -> None:
        self._stream = stream
        self.complete = False
        self.read_bytes = 0
        self.stop_reason = ""

    def records(self) -> Iterator[McapRecord]:
        """Top-level records, with each CRC-valid chunk broken up into its records."""
        records = StreamReader(self._stream).records
        while True:
            try:
                record = next(records, None)
                if record is None:
                    return
                inner = [record]
                if isinstance(record, Chunk):
                    inner = breakup_chunk(record, validate_crc=True)
            except (McapError, struct.error, ValueError, UnicodeDecodeError) as exc:
                at_end = self.read_bytes == os.fstat(self._stream.fileno()).st_size
                if isinstance(exc, EndOfFile) and at_end:
                    self.stop_reason = "the file ends after its last complete record (no footer)"
                else:
                    self.stop_reason = f"truncated or corrupt record: {describe(exc)}"
                return
            self.read_bytes = self._stream.tell()
            self.complete = self.complete or isinstance(record, Footer)
            yield from inner


def recover(path: str | Path, out_dir: str | Path | None = None) -> RecoveryResult:
    """Rewrite the readable part of a bag directory's or MCAP file's data as a new bag.

    out_dir defaults to default_output(path) and must not exist (or be empty).
    Raises BagError if the source is missing or not an MCAP file at all.
    """
    source = resolve_mcap(path)
    target = Path(out_dir) if out_dir is not None else default_output(path)
    result = RecoveryResult(bag_dir=target, source_bytes=source.stat().st_size)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    with source.open("rb") as stream:
        if stream.read(len(MCAP0_MAGIC)) != MCAP0_MAGIC:
            raise BagError(f"{source}: not an MCAP file (bad magic)")
        stream.seek(0)
        salvage = _Salvage(stream)
        with BagWriter(target) as writer:
            for record in salvage.records():
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    channel = channels.get(record.channel_id)
                    if channel is None:
                        raise BagError(f"{source}: message on unknown channel {record.channel_id}")
                    if not writer.has_topic(channel.topic):
                        _add_topic(writer, channel, schemas)
                    writer.write(
                        channel.topic,
                        schemas[channel.schema_id].name,
                        record.data,
                        record.log_time,
                        record.publish_time,
                        record.sequence,
                    )
            for channel in channels.values():
                if not writer.has_topic(channel.topic):
                    _add_topic(writer, channel, schemas)
            result.message_counts = writer.message_counts
    result.complete = salvage.complete
    result.read_bytes = salvage.read_bytes
    result.stop_reason = "" if salvage.complete else salvage.stop_reason
    return result


def _add_topic(writer: BagWriter, channel: Channel, schemas: dict[int, Schema]) -> None:
    """Register a source channel in the new bag with its own schema text, QoS and type hash."""
    schema = schemas.get(channel.schema_id)
    if schema is None:
        raise BagError(f"channel {channel.topic} refers to missing schema {channel.schema_id}")
    if schema.encoding != SchemaEncoding.ROS2:
        raise BagError(f"channel {channel.topic}: schema encoding {schema.encoding!r} unsupported")
    writer.add_topic(
        channel.topic,
        schema.name,
        qos.load_profiles(channel.metadata.get("offered_qos_profiles", "")),
        msgdef=schema.data.decode("utf-8"),
        type_hash=channel.metadata.get("topic_type_hash", ""),
    )
