"""Shared test setup: a local-only DDS domain of its own, and sample ROS messages."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import ClassVar

# DDS must stay on this machine (no multicast discovery on real interfaces) and off the
# domains of other graphs that may run at the same time.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

import pytest  # noqa: E402
from builtin_interfaces.msg import Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from hoop_graph.contract import GRAPH_QOS as PUBLISHER_QOS  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

from hoop_bringup import dds  # noqa: E402
from hoop_bringup.bag import qos  # noqa: E402
from hoop_bringup.bag.writer import BagWriter  # noqa: E402


def stamp_of(time_ns: int) -> Time:
    """A builtin_interfaces Time for a time in ns."""
    sec, nanosec = divmod(time_ns, 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


class Samples:
    """The sample data: STEPS messages on each topic of TYPES, one every PERIOD_NS."""

    PERIOD_NS = 5_000_000  # 200 Hz
    STEPS = 300
    TYPES: ClassVar[dict[str, str]] = {
        "/clock": "rosgraph_msgs/msg/Clock",
        "/pole/joint_states": "sensor_msgs/msg/JointState",
        "/hoop/pose_truth": "geometry_msgs/msg/PoseStamped",
        "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
        "/hoop/markers": "visualization_msgs/msg/MarkerArray",
    }

    @classmethod
    def message(cls, topic: str, i: int) -> object:
        """Message number i of a topic; its fields encode i so that a reader can check them.

        JointState has all four arrays filled: for one with an empty float64 array, rclpy's
        serialize_message returns 8 junk bytes more than the CDR data (76 instead of 68),
        which strict CDR readers (rosbags) refuse; messages taken from DDS are exact.
        """
        t = i * cls.PERIOD_NS
        if topic == "/clock":
            return Clock(clock=stamp_of(t))
        if topic == "/pole/joint_states":
            msg = JointState(name=["x", "y"], position=[float(i), 0.5], velocity=[1.0, 2.0])
            msg.effort = [float(-i), 0.0]
            msg.header.stamp = stamp_of(t)
            return msg
        if topic == "/hoop/pose_truth":
            msg = PoseStamped()
            msg.header.stamp, msg.header.frame_id = stamp_of(t), "world"
            msg.pose.position.z = float(i)
            return msg
        if topic == "/diagnostics":
            status = DiagnosticStatus(name="hoop_sim", message=f"step {i}")
            status.values = [KeyValue(key="i", value=str(i))]
            return DiagnosticArray(status=[status])
        marker = Marker(ns="hoop", id=i, text=f"marker {i}")
        marker.header.stamp = stamp_of(t)
        return MarkerArray(markers=[marker])


@pytest.fixture()
def samples() -> type[Samples]:
    """The sample data set (a fixture: test modules are imported in importlib mode)."""
    return Samples


@pytest.fixture(scope="session", autouse=True)
def no_stale_shm():
    """Remove Fast DDS shm files left by earlier killed runs, before and after the tests."""
    dds.clean_shm()
    yield
    dds.clean_shm()


@pytest.fixture()
def written_bag(tmp_path: Path) -> Path:
    """A closed bag of the Samples, log time = i * PERIOD_NS, QoS = PUBLISHER_QOS.

    16 KiB chunks: about ten of them, so that a cut file keeps some.
    """
    bag_dir = tmp_path / "sample_bag"
    with BagWriter(bag_dir, chunk_size=16 * 1024) as writer:
        for topic, type_name in Samples.TYPES.items():
            writer.add_topic(topic, type_name, [qos.profile_to_dict(PUBLISHER_QOS)])
        for i in range(Samples.STEPS):
            for topic, type_name in Samples.TYPES.items():
                data = serialize_message(Samples.message(topic, i))
                writer.write(topic, type_name, data, i * Samples.PERIOD_NS, sequence=i)
    return bag_dir
