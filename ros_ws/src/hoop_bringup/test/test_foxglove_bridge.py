"""hoop_foxglove without a graph: the log times it reads from CDR bytes, and its errors
(a bad port, a port in use: exit 2 naming it)."""

from __future__ import annotations

import socket
import subprocess
import sys

import pytest
from hoop_graph.node import OBSERVER_NODES
from hoop_graph.testing import fresh_domain_id, graph_env
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from hoop_bringup.foxglove_bridge import MARKER_ARRAY_TYPE, NODE_NAME, log_time_of
from hoop_bringup.launch import Launch, LaunchError, build_parser


def test_the_bridge_is_an_observer_of_the_handshake():
    assert NODE_NAME in OBSERVER_NODES


def test_log_time_is_the_stamp_of_the_cdr_bytes():
    first = Marker()
    first.header.stamp.sec, first.header.stamp.nanosec = 3, 5
    later = Marker()
    later.header.stamp.sec = 9
    data = serialize_message(MarkerArray(markers=[first, later]))
    assert log_time_of(MARKER_ARRAY_TYPE, data) == 3_000_000_005
    assert log_time_of(MARKER_ARRAY_TYPE, serialize_message(MarkerArray())) is None
    state = JointState()
    state.header.stamp.sec, state.header.stamp.nanosec = 2, 7
    assert log_time_of("sensor_msgs/msg/JointState", serialize_message(state)) == 2_000_000_007
    assert log_time_of("std_msgs/msg/String", b"\x00\x01\x00\x00abcdefgh") is None


def bridge(*params: str) -> subprocess.CompletedProcess:
    args = [sys.executable, "-m", "hoop_bringup.foxglove_bridge", "--ros-args"]
    for param in params:
        args += ["-p", param]
    return subprocess.run(args, env=graph_env(fresh_domain_id()), capture_output=True,
                          text=True, timeout=120)


def test_a_bad_port_is_refused():
    result = bridge("port:=70000")
    assert result.returncode == 2 and "port must lie in [0, 65535]" in result.stderr
    with pytest.raises(LaunchError, match="--foxglove: port"):
        Launch(build_parser().parse_args(["--foxglove", "-1"]))


def test_a_port_in_use_is_named():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        result = bridge(f"port:={port}")
    assert result.returncode == 2
    assert f"cannot serve on 127.0.0.1:{port}" in result.stderr
