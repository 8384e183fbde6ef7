"""BagWriter output read back by rosbags, by the mcap library, and by hoop_bringup.bag.reader."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message
from rosbags.interfaces import QosReliability
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from sensor_msgs.msg import JointState

from hoop_bringup.bag.errors import BagError
from hoop_bringup.bag.msgdefs import message_definition
from hoop_bringup.bag.reader import bag_info, iter_messages, iter_raw
from hoop_bringup.bag.writer import BagWriter


def test_rosbags_reads_bag_with_its_own_schemas(written_bag: Path, samples) -> None:
    steps, period, types = samples.STEPS, samples.PERIOD_NS, samples.TYPES
    typestore = get_typestore(Stores.EMPTY)  # types come only from the bag's schema text
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    with Reader(written_bag) as reader:
        assert reader.message_count == steps * len(types)
        assert reader.duration == (steps - 1) * period + 1  # rosbags counts the last ns
        assert {c.topic: c.msgtype for c in reader.connections} == types
        for connection in reader.connections:
            assert connection.msgcount == steps
            assert connection.digest == jazzy.hash_rihs01(connection.msgtype)
            (profile,) = connection.ext.offered_qos_profiles
            assert profile.reliability == QosReliability.RELIABLE and profile.depth == 1000
            typestore.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        seen = dict.fromkeys(types, 0)
        for connection, timestamp, raw in reader.messages():
            i = seen[connection.topic]
            msg = typestore.deserialize_cdr(raw, connection.msgtype)
            assert timestamp == i * period
            if connection.topic == "/pole/joint_states":
                assert list(msg.position) == [i, 0.5] and list(msg.effort) == [-i, 0.0]
            elif connection.topic == "/hoop/markers":
                assert msg.markers[0].text == f"marker {i}"
            elif connection.topic == "/diagnostics":
                assert msg.status[0].values[0].value == str(i)
            elif connection.topic == "/clock":
                assert msg.clock.sec * 10**9 + msg.clock.nanosec == i * period
            seen[connection.topic] += 1
        assert seen == dict.fromkeys(types, steps)


def test_mcap_summary_indexes_statistics_and_channel_metadata(written_bag: Path, samples) -> None:
    steps, types = samples.STEPS, samples.TYPES
    with (written_bag / f"{written_bag.name}_0.mcap").open("rb") as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == steps * len(types)
        assert sorted(summary.statistics.channel_message_counts.values()) == [steps] * len(types)
        assert summary.chunk_indexes
        assert all(c.message_index_offsets for c in summary.chunk_indexes)
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            (profile,) = yaml.safe_load(channel.metadata["offered_qos_profiles"])
            assert profile["reliability"] == "reliable" and profile["history"] == "keep_last"
            assert profile["deadline"] == {"sec": 0, "nsec": 0}
            assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
        (record,) = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
        assert yaml.safe_load(record.metadata["serialized_metadata"])["version"] == 9


def test_metadata_yaml_is_rosbag2_version_9(written_bag: Path, samples) -> None:
    steps, period, types = samples.STEPS, samples.PERIOD_NS, samples.TYPES
    document = yaml.safe_load((written_bag / "metadata.yaml").read_text())
    information = document["rosbag2_bagfile_information"]
    assert information["version"] == 9 and information["storage_identifier"] == "mcap"
    file_name = f"{written_bag.name}_0.mcap"
    assert information["relative_file_paths"] == [file_name]
    assert information["files"][0]["path"] == file_name
    assert information["message_count"] == steps * len(types)
    assert information["duration"]["nanoseconds"] == (steps - 1) * period
    assert information["starting_time"]["nanoseconds_since_epoch"] == 0
    assert information["compression_format"] == "" and information["compression_mode"] == ""
    for entry in information["topics_with_message_count"]:
        topic = entry["topic_metadata"]
        assert entry["message_count"] == steps
        assert topic["type"] == types[topic["name"]]
        assert topic["serialization_format"] == "cdr"
        assert topic["offered_qos_profiles"][0]["reliability"] == "reliable"


def test_own_reader_messages_and_info(written_bag: Path, samples) -> None:
    steps, period, types = samples.STEPS, samples.PERIOD_NS, samples.TYPES
    messages = list(iter_messages(written_bag, topics=["/pole/joint_states"]))
    assert len(messages) == steps
    for i, (topic, type_name, msg, log_time_ns) in enumerate(messages):
        assert (topic, type_name) == ("/pole/joint_states", "sensor_msgs/msg/JointState")
        assert log_time_ns == i * period
        assert isinstance(msg, JointState) and msg == samples.message(topic, i)
    raw = [m for m in iter_raw(written_bag) if m.topic == "/diagnostics"]
    # bytes are compared through deserialization: serialize_message leaves padding bytes
    # uninitialized, so two serializations of one message can differ there
    decoded = [deserialize_message(m.data, DiagnosticArray) for m in raw]
    assert decoded == [samples.message("/diagnostics", i) for i in range(steps)]
    assert [m.sequence for m in raw] == list(range(steps))
    info = bag_info(written_bag)
    assert info["message_count"] == steps * len(types)
    assert info["duration_ns"] == (steps - 1) * period
    assert info["ros_distro"] and info["profile"] == "ros2"
    assert {t["name"]: t["count"] for t in info["topics"]} == dict.fromkeys(types, steps)
    for topic in info["topics"]:
        assert topic["rate_hz"] == pytest.approx(200.0)
        assert (topic["first_ns"], topic["last_ns"]) == (0, (steps - 1) * period)
        assert topic["offered_qos_profiles"][0]["depth"] == 1000


def test_schema_text_is_rosbag2_depth_first_sorted() -> None:
    text = message_definition("visualization_msgs/msg/MarkerArray")
    headers = [line[5:] for line in text.splitlines() if line.startswith("MSG: ")]
    assert headers == [
        "visualization_msgs/Marker",
        "builtin_interfaces/Duration",
        "geometry_msgs/Point",
        "geometry_msgs/Pose",
        "geometry_msgs/Quaternion",
        "geometry_msgs/Vector3",
        "sensor_msgs/CompressedImage",
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "std_msgs/ColorRGBA",
        "visualization_msgs/MeshFile",
        "visualization_msgs/UVCoordinate",
    ]
    assert "\n" + "=" * 80 + "\nMSG: visualization_msgs/Marker\n" in text


def test_writer_errors(tmp_path: Path) -> None:
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    with pytest.raises(BagError, match="not empty"):
        BagWriter(tmp_path / "full")
    with BagWriter(tmp_path / "bag") as writer:
        writer.write("/a", "std_msgs/msg/Empty", b"\x00\x01\x00\x00\x00", 1)
        with pytest.raises(BagError, match="has type"):
            writer.write("/a", "std_msgs/msg/String", b"\x00\x01\x00\x00", 2)
        with pytest.raises(BagError, match="no .msg definition"):
            writer.add_topic("/b", "nonexistent_msgs/msg/Thing")
    with pytest.raises(BagError, match="no such bag"):
        bag_info(tmp_path / "missing")
