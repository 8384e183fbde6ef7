"""BagWriter: already-serialized ROS 2 messages into a rosbag2 MCAP bag directory.

Layout, as ``ros2 bag record -s mcap`` makes it::

    <bag_dir>/<bag_dir name>_0.mcap    profile ros2, schemas ros2msg, channels cdr
    <bag_dir>/metadata.yaml            rosbag2 metadata version 9 (written by close())

Each channel carries the metadata ``offered_qos_profiles`` (YAML string) and
``topic_type_hash`` (RIHS01), like rosbag2's MCAP plugin writes. Chunks are uncompressed,
with message indexes; the summary (schemas, channels, statistics, chunk and metadata
indexes) is written by close().

Crash safety: the chunk in progress is closed, flushed and fsynced at least every
``flush_interval_s`` of wall time (checked on every write, and by flush_if_due(), which a
caller with idle periods runs from a timer), so a killed writer leaves a file whose
complete chunks ``hoop-bag recover`` turns back into a bag.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, Self

from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

from hoop_bringup.bag import metadata, msgdefs, qos
from hoop_bringup.bag.errors import BagError

LIBRARY = f"hoop_bringup.bag; {LIBRARY_IDENTIFIER}"
DEFAULT_CHUNK_SIZE = 1 << 20


@dataclass
class _Topic:
    channel_id: int
    record: metadata.TopicRecord


class BagWriter:
    """Writes one rosbag2 MCAP bag directory; use as a context manager or call close().

    bag_dir must not exist or be empty. chunk_size: bytes of messages after which a chunk is
    closed; flush_interval_s: wall-time bound on unflushed data; fsync: also fsync on flush.
    """

    def __init__(
        self,
        bag_dir: str | Path,
        *,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        flush_interval_s: float = 1.0,
        fsync: bool = True,
    ) -> None:
        self.bag_dir = Path(bag_dir)
        if self.bag_dir.exists() and (not self.bag_dir.is_dir() or any(self.bag_dir.iterdir())):
            raise BagError(f"bag directory {self.bag_dir} already exists and is not empty")
        self.bag_dir.mkdir(parents=True, exist_ok=True)
        self.mcap_path = self.bag_dir / f"{self.bag_dir.name}_0.mcap"
        self._file = self.mcap_path.open("xb")
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.NONE)
        self._writer.start(profile=Profile.ROS2, library=LIBRARY)
        self._flush_interval_s = flush_interval_s
        self._fsync = fsync
        self._schema_ids: dict[str, int] = {}
        self._topics: dict[str, _Topic] = {}
        self._start_ns: int | None = None
        self._end_ns = 0
        self._last_flush = time.monotonic()
        self._closed = False

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    @property
    def message_counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        return {name: t.record.message_count for name, t in self._topics.items()}

    def has_topic(self, topic: str) -> bool:
        """Whether the topic has a channel already."""
        return topic in self._topics

    def add_topic(
        self,
        topic: str,
        type_name: str,
        offered_qos_profiles: Sequence[Mapping[str, Any]] = (),
        *,
        msgdef: str | None = None,
        type_hash: str | None = None,
    ) -> None:
        """Register a topic (channel), with the QoS its publishers offered (rosbag2 v9 dicts).

        msgdef / type_hash default to the installed definition of the type (msgdefs).
        """
        type_name = msgdefs.normalize_type(type_name)
        if topic in self._topics:
            raise BagError(f"topic {topic} is already registered")
        if type_name not in self._schema_ids:
            text = msgdefs.message_definition(type_name) if msgdef is None else msgdef
            self._schema_ids[type_name] = self._writer.register_schema(
                name=type_name, encoding=SchemaEncoding.ROS2, data=text.encode("utf-8")
            )
        record = metadata.TopicRecord(
            name=topic,
            type=type_name,
            offered_qos_profiles=[dict(p) for p in offered_qos_profiles],
            type_description_hash=msgdefs.type_hash(type_name) if type_hash is None else type_hash,
        )
        channel_id = self._writer.register_channel(
            topic=topic,
            message_encoding=MessageEncoding.CDR,
            schema_id=self._schema_ids[type_name],
            metadata={
                "offered_qos_profiles": qos.dump_profiles(record.offered_qos_profiles),
                "topic_type_hash": record.type_description_hash,
            },
        )
        self._topics[topic] = _Topic(channel_id, record)

    def write(
        self,
        topic: str,
        type_name: str,
        data: bytes,
        log_time_ns: int,
        publish_time_ns: int | None = None,
        sequence: int = 0,
    ) -> None:
        """Append one CDR-serialized message; an unknown topic is registered on the way.

        publish_time_ns defaults to log_time_ns; sequence is the publisher's counter (u32).
        """
        entry = self._topics.get(topic)
        if entry is None:
            self.add_topic(topic, type_name)
            entry = self._topics[topic]
        elif entry.record.type != msgdefs.normalize_type(type_name):
            raise BagError(f"topic {topic} has type {entry.record.type}, not {type_name}")
        self._writer.add_message(
            channel_id=entry.channel_id,
            log_time=log_time_ns,
            data=data,
            publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
            sequence=sequence & 0xFFFFFFFF,
        )
        entry.record.message_count += 1
        self._start_ns = log_time_ns if self._start_ns is None else min(self._start_ns, log_time_ns)
        self._end_ns = max(self._end_ns, log_time_ns)
        self.flush_if_due()

    def flush(self) -> None:
        """Close the chunk in progress and push everything to the file (and disk)."""
        self._writer.flush()
        if self._fsync:
            os.fsync(self._file.fileno())
        self._last_flush = time.monotonic()

    def flush_if_due(self) -> bool:
        """flush() if the last one is flush_interval_s ago or more; True if it flushed."""
        if self._closed or time.monotonic() - self._last_flush < self._flush_interval_s:
            return False
        self.flush()
        return True

    def information(self) -> dict[str, Any]:
        """The rosbag2 metadata of what was written so far."""
        start = self._start_ns if self._start_ns is not None else 0
        return metadata.bag_information(
            self.mcap_path.name, [t.record for t in self._topics.values()], start, self._end_ns
        )

    def close(self) -> Path:
        """Finish the MCAP file (summary, footer) and write metadata.yaml; idempotent.

        Returns the path of metadata.yaml.
        """
        if not self._closed:
            self._closed = True
            information = self.information()
            self._writer.add_metadata(
                "rosbag2", {"serialized_metadata": metadata.serialized_metadata(information)}
            )
            self._writer.finish()
            self._file.flush()
            if self._fsync:
                os.fsync(self._file.fileno())
            self._file.close()
            metadata.write_metadata_yaml(self.bag_dir, information)
        return self.bag_dir / metadata.METADATA_FILE
