"""QoS profiles in the rosbag2 (metadata version 9, Jazzy) encoding.

rosbag2 records, per topic, the QoS profiles offered by the publishers it saw. Version 9
writes the policies as lower-case names (``keep_last``, ``reliable``, ...) and durations as
``{sec, nsec}``. The MCAP channel metadata key ``offered_qos_profiles`` holds that list as a
YAML string; ``metadata.yaml`` holds the same list as a YAML sequence.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import yaml

if TYPE_CHECKING:
    from rclpy.qos import QoSProfile

QosDict = dict[str, Any]

_NS_PER_S = 1_000_000_000


def _duration(nanoseconds: int) -> dict[str, int]:
    sec, nsec = divmod(nanoseconds, _NS_PER_S)
    return {"sec": sec, "nsec": nsec}


def profile_to_dict(profile: QoSProfile) -> QosDict:
    """rosbag2 v9 mapping of an rclpy QoS profile (e.g. from get_publishers_info_by_topic)."""
    return {
        "history": profile.history.name.lower(),
        "depth": profile.depth,
        "reliability": profile.reliability.name.lower(),
        "durability": profile.durability.name.lower(),
        "deadline": _duration(profile.deadline.nanoseconds),
        "lifespan": _duration(profile.lifespan.nanoseconds),
        "liveliness": profile.liveliness.name.lower(),
        "liveliness_lease_duration": _duration(profile.liveliness_lease_duration.nanoseconds),
        "avoid_ros_namespace_conventions": profile.avoid_ros_namespace_conventions,
    }


def dump_profiles(profiles: Sequence[Mapping[str, Any]]) -> str:
    """The YAML string rosbag2 stores in the channel metadata ``offered_qos_profiles``."""
    return yaml.safe_dump([dict(p) for p in profiles], default_flow_style=False, sort_keys=False)


def load_profiles(text: str) -> list[QosDict]:
    """Inverse of dump_profiles (an empty string is an empty list)."""
    loaded = yaml.safe_load(text) if text else []
    return list(loaded or [])
