"""The rosbag2 bag metadata (``metadata.yaml``, version 9 as written by ROS 2 Jazzy).

The same document, without the top-level ``rosbag2_bagfile_information`` key, is stored
in the MCAP file itself as the metadata record ``rosbag2`` / ``serialized_metadata``; the
rosbag2 MCAP plugin reads the metadata version from there to decode the QoS strings.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from hoop_bringup.bag.errors import BagError
from hoop_bringup.bag.qos import QosDict

METADATA_FILE = "metadata.yaml"
METADATA_VERSION = 9
STORAGE_ID = "mcap"
ROOT_KEY = "rosbag2_bagfile_information"


@dataclass
class TopicRecord:
    """One topic of a bag, as listed in ``topics_with_message_count``."""

    name: str
    type: str
    offered_qos_profiles: list[QosDict] = field(default_factory=list)
    type_description_hash: str = ""
    serialization_format: str = "cdr"
    message_count: int = 0


class _Rosbag2Dumper(yaml.SafeDumper):
    """Indents sequences inside mappings and writes no aliases, as yaml-cpp (rosbag2) does."""

    def ignore_aliases(self, data: Any) -> bool:
        return True

    def increase_indent(self, flow: bool = False, indentless: bool = False) -> None:
        super().increase_indent(flow, False)


def _dump(document: Any) -> str:
    return yaml.dump(document, Dumper=_Rosbag2Dumper, default_flow_style=False, sort_keys=False)


def bag_information(
    file_name: str, topics: Sequence[TopicRecord], start_ns: int, end_ns: int
) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of a single-file MCAP bag."""
    message_count = sum(t.message_count for t in topics)
    duration = {"nanoseconds": max(0, end_ns - start_ns)}
    starting_time = {"nanoseconds_since_epoch": start_ns}
    return {
        "version": METADATA_VERSION,
        "storage_identifier": STORAGE_ID,
        "duration": duration,
        "starting_time": starting_time,
        "message_count": message_count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type,
                    "serialization_format": t.serialization_format,
                    "offered_qos_profiles": t.offered_qos_profiles,
                    "type_description_hash": t.type_description_hash,
                },
                "message_count": t.message_count,
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [
            {
                "path": file_name,
                "starting_time": starting_time,
                "duration": duration,
                "message_count": message_count,
            }
        ],
        "custom_data": None,
        "ros_distro": os.environ.get("ROS_DISTRO", "jazzy"),
    }


def serialized_metadata(information: dict[str, Any]) -> str:
    """The text of the MCAP ``rosbag2`` metadata record (``serialized_metadata``)."""
    return _dump(information)


def ros_distro_of(record: Mapping[str, str]) -> str | None:
    """The ROS distro named by an MCAP ``rosbag2`` metadata record, if any."""
    try:
        information = yaml.safe_load(record.get("serialized_metadata", "")) or {}
    except yaml.YAMLError:
        information = {}
    return information.get("ros_distro") or record.get("ROS_DISTRO")


def write_metadata_yaml(bag_dir: Path, information: dict[str, Any]) -> Path:
    """Write ``<bag_dir>/metadata.yaml`` atomically (temporary file, then rename)."""
    path = bag_dir / METADATA_FILE
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(_dump({ROOT_KEY: information}), encoding="utf-8")
    tmp.replace(path)
    return path


def read_metadata_yaml(bag_dir: Path) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of a bag directory."""
    path = bag_dir / METADATA_FILE
    try:
        document = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise BagError(f"cannot read {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise BagError(f"{path} is not valid YAML: {exc}") from None
    if not isinstance(document, dict) or not isinstance(document.get(ROOT_KEY), dict):
        raise BagError(f"{path} has no {ROOT_KEY} mapping")
    return document[ROOT_KEY]
