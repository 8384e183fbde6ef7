"""The recorder's log times: the messages' own stamps where they have one."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from hoop_bringup.recorder import stamp_ns_of


def test_stamp_read_from_the_cdr_bytes() -> None:
    js = JointState()
    js.header.stamp = Time(sec=12, nanosec=345_000_000)
    js.name = ["x"]
    js.position = [1.0]
    assert stamp_ns_of("sensor_msgs/msg/JointState", serialize_message(js)) == 12_345_000_000
    clock = Clock(clock=Time(sec=3, nanosec=5_000_000))
    assert stamp_ns_of("rosgraph_msgs/msg/Clock", serialize_message(clock)) == 3_005_000_000


def test_marker_array_takes_its_first_marker_stamp() -> None:
    markers = MarkerArray(markers=[Marker(), Marker()])
    markers.markers[0].header.stamp = Time(sec=7, nanosec=20_000_000)
    markers.markers[1].header.stamp = Time(sec=9)
    assert stamp_ns_of("visualization_msgs/msg/MarkerArray",
                       serialize_message(markers)) == 7_020_000_000


def test_types_without_a_leading_stamp_use_the_receive_time() -> None:
    assert stamp_ns_of("visualization_msgs/msg/MarkerArray",
                       serialize_message(MarkerArray())) is None
    assert stamp_ns_of("sensor_msgs/msg/JointState", b"\x00\x01") is None
